"""The findings of a Pair (time base, holes, instants, headings) are worded in both languages.

Truth: the analysis' own English sentence (the wording must say the same with the same
numbers) and, in Russian, no English sentence left.
"""

import re
from datetime import UTC, datetime

import numpy as np
import pytest
from django.utils import translation

from analysis.prepare import align, load_pair
from analysis.readers import Channel
from analysis.spectral import evaluate
from dynerr_web.core.findings import _WORDING, finding_texts


def _motion(t):
    return 2.0 * np.sin(2 * np.pi * t / 3.1 + 0.3) + 3.0 * np.sin(2 * np.pi * t / 7.3 + 1.1)


def _ch(t, v, source="x.csv", name="x", t0=None):
    return Channel(name, np.asarray(t, float), np.asarray(v, float), "deg", t0, source)


def _spin(t):
    return np.mod(10.0 + 150.0 * t, 360.0)


@pytest.fixture(scope="module")
def details(tmp_path_factory):
    rng = np.random.default_rng(2)
    out = []
    tb = np.arange(0.0, 300.0, 0.1)
    # rezeroed + latency_start_share: a 2 s start difference re-zeroed
    td = np.arange(2.0, 300.0, 0.1)
    out += align(_ch(tb, _motion(tb), "b.csv"), _ch(td, _motion(td), "d.csv"), rezero=True).findings
    # gap_split + interpolated_across_missing (the reference misses samples) + resampled
    tr = np.arange(0.0, 300.0, 0.05)
    tr = tr[rng.random(tr.size) > 0.05]
    td = np.arange(0.0, 300.0, 0.1)
    td = td[((td < 100) | (td >= 130)) & (rng.random(td.size) > 0.05)]
    out += align(
        _ch(tr, _motion(tr), "b.csv"), _ch(td, _motion(td), "d.csv"), on_gap="split"
    ).findings
    # device_interpolated (10 Hz device half-way between 1 Hz reference instants)
    tr, td = np.arange(0.0, 120.0, 1.0), np.arange(0.05, 120.0, 0.1)
    out += align(_ch(tr, _motion(tr)), _ch(td, _motion(td))).findings
    # low_device_rate and heading_steps_on_clock: a 1 Hz heading turning 150° per sample
    tb, td = np.arange(0.0, 120.0, 0.05), np.arange(0.0, 120.0, 1.0)
    out += align(
        _ch(tb, _spin(tb) + _motion(tb)), _ch(td, _spin(td) + _motion(td)), heading=True
    ).findings
    # heading_detected from column names, and from an explicit channel name
    path = tmp_path_factory.mktemp("f")
    t = np.arange(0.0, 60.0, 0.5)
    (path / "b.csv").write_text("t,hdg\n" + "".join(f"{a},{a % 360}\n" for a in t))
    (path / "d.csv").write_text("t,hdg\n" + "".join(f"{a},{(a + 0.1) % 360}\n" for a in t))
    out += load_pair(path / "d.csv", path / "b.csv").findings
    t0 = datetime(2024, 1, 1, tzinfo=UTC)
    ref = _ch(t, _motion(t), name="heading", t0=t0)
    pair = align(ref, _ch(t, _motion(t), name="heading", t0=t0), heading=True)
    assert pair.heading
    # clock_drift: a device clock 100 ppm fast over 15 min
    t = np.arange(0.0, 900.0, 0.1)
    noise = 0.05 * rng.standard_normal(t.size)
    out += align(_ch(t, _motion(t)), _ch(t * (1 + 1e-4), _motion(t) + noise)).findings
    # error_constant and device_constant (the evaluation's own degenerate findings)
    x = _motion(t[:3000])
    out += evaluate(x, x + 0.1, 10.0).finding_details
    out += evaluate(x, np.full_like(x, 1.0), 10.0).finding_details[:1]
    # non_gaussian: white noise with 0.3 % spikes of 10 σ (more spikes than the five times shown)
    e = 0.05 * rng.standard_normal(6000)
    e[rng.random(6000) < 0.003] += 0.5
    x = _motion(np.arange(6000) / 10.0)
    out += [d for d in evaluate(x, x + e, 10.0).finding_details if d["code"] == "non_gaussian"]
    return out


def test_every_pair_finding_code_appears_and_has_a_wording(details):
    codes = {d["code"] for d in details}
    assert codes == {
        "rezeroed",
        "latency_start_share",
        "gap_split",
        "interpolated_across_missing",
        "resampled_median_rate",
        "device_interpolated",
        "low_device_rate",
        "heading_steps_on_clock",
        "heading_detected",
        "clock_drift",
        "error_constant",
        "device_constant",
        "non_gaussian",
    }
    assert codes <= set(_WORDING)


def test_english_wording_is_the_analysis_text(details):
    summary = {"findings": [d["text"] for d in details], "finding_details": details}
    with translation.override("en"):
        assert finding_texts(summary["findings"], summary["finding_details"]) == summary["findings"]


def test_russian_wording_has_no_english_sentence(details):
    summary = {"findings": [d["text"] for d in details], "finding_details": details}
    with translation.override("ru"):
        texts = finding_texts(summary["findings"], summary["finding_details"])
    for text in texts:
        assert re.search("[а-яА-Я]", text), text
        assert " the " not in text, text
