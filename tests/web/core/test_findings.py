"""Findings are worded in the user's language from the codes the analysis gives."""

import re

import numpy as np
import pytest
from django.utils import translation

from analysis.spectral import evaluate
from dynerr_web.core.findings import finding_texts


@pytest.fixture(scope="module")
def summary():
    # A device with drift and noise so that several kinds of finding appear.
    fs, n = 10.0, 9000
    rng = np.random.default_rng(4)
    t = np.arange(n) / fs
    x = 5 * np.sin(2 * np.pi * 0.2 * t) + 3 * np.sin(2 * np.pi * 0.31 * t + 1)
    y = x + 0.8 * np.sin(2 * np.pi * 0.004 * t) + rng.normal(0, 0.3, n) + 2.0
    return evaluate(x, y, fs, motion_band=(0.1, 0.6), band=(0.1, 0.6)).to_dict()


def test_english_wording_is_the_analysis_own_text(summary):
    with translation.override("en"):
        assert finding_texts(summary["findings"], summary["finding_details"]) == summary["findings"]
    assert {d["code"] for d in summary["finding_details"]} >= {
        "band_split",
        "user_band",
        "mean_dominates",
    }


def test_russian_wording_has_no_english_sentence(summary):
    with translation.override("ru"):
        texts = finding_texts(summary["findings"], summary["finding_details"])
    assert len(texts) == len(summary["findings"])
    for text in texts:
        assert re.search("[а-яА-Я]", text), text
        assert "variance" not in text and "holds" not in text


def test_a_result_stored_before_the_codes_keeps_its_sentences():
    assert finding_texts(["Old sentence."]) == ["Old sentence."]


@pytest.fixture(scope="module")
def interval_summaries():
    # A 5-minute record with a slow random-walk-like drift (AR(1), 200 s) under Welch: the
    # drift is unresolved and Welch loses part of it, so both interval findings appear; the
    # given motion band is widened.
    fs, n = 10.0, 3000
    rng = np.random.default_rng(8)
    t = np.arange(n) / fs
    x = 5 * np.sin(2 * np.pi * 0.12 * t)
    phi = np.exp(-1 / (fs * 200.0))
    w = 0.05 * rng.standard_normal(n)
    drift = np.zeros(n)
    for i in range(1, n):
        drift[i] = phi * drift[i - 1] + w[i]
    y = x + drift + 0.05 * rng.standard_normal(n)
    # interval_unreliable (issue 18): a 120 s drift holding ~8 % of the variance under a
    # white error, whose ν (≈ N) does not count the drift
    rng2 = np.random.default_rng(9)
    phi2 = np.exp(-1 / (fs * 120.0))
    w2 = 0.3 * np.sqrt(1 - phi2**2) * rng2.standard_normal(n)
    w2[0] = 0.3 * rng2.standard_normal()
    slow = np.zeros(n)
    slow[0] = w2[0]
    for i in range(1, n):
        slow[i] = phi2 * slow[i - 1] + w2[i]
    y2 = x + slow + rng2.standard_normal(n)
    return [
        *(
            evaluate(x, y, fs, method=m, motion_band=(0.1, 0.15)).to_dict()
            for m in ("welch", "blackman-tukey")
        ),
        evaluate(x, y2, fs).to_dict(),
    ]


def test_interval_and_band_findings_are_worded_in_both_languages(interval_summaries):
    codes = {d["code"] for s in interval_summaries for d in s["finding_details"]}
    assert codes >= {"interval_unreliable", "interval_widened", "motion_band_widened"}
    for s in interval_summaries:
        with translation.override("en"):
            assert finding_texts(s["findings"], s["finding_details"]) == s["findings"]
        with translation.override("ru"):
            texts = finding_texts(s["findings"], s["finding_details"])
        for text in texts:
            assert re.search("[а-яА-Я]", text), text
            assert "interval" not in text and "widened" not in text, text


def test_motion_repeats_is_worded_in_both_languages():
    # a device rounded to 0.1° on a 50 s program, 15 minutes: its error repeats with the motion
    fs, n = 10.0, 9000
    rng = np.random.default_rng(18)
    t = np.arange(n) / fs
    f = np.linspace(0.06, 0.2, 8)
    x = 1.5 * np.sin(2 * np.pi * np.outer(t, f) + rng.uniform(0, 6.3, f.size)).sum(axis=1)
    y = 0.1 * np.round((x + 0.01 * rng.standard_normal(n)) / 0.1)
    s = evaluate(x, y, fs).to_dict()
    assert "motion_repeats" in {d["code"] for d in s["finding_details"]}
    with translation.override("en"):
        assert finding_texts(s["findings"], s["finding_details"]) == s["findings"]
    with translation.override("ru"):
        texts = finding_texts(s["findings"], s["finding_details"])
    for text in texts:
        assert re.search("[а-яА-Я]", text), text
        assert "repeats" not in text, text


def test_an_unresolved_drift_band_is_worded_in_both_languages(interval_summaries):
    found = [
        s
        for s in interval_summaries
        if any(d["code"] == "drift_band_unresolved" for d in s["finding_details"])
    ]
    assert found
    for s in found:
        with translation.override("en"):
            assert finding_texts(s["findings"], s["finding_details"]) == s["findings"]
        with translation.override("ru"):
            texts = finding_texts(s["findings"], s["finding_details"])
        assert any("ячейку Фурье" in t for t in texts), texts
