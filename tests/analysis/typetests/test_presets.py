"""Presets name their clause and edition, drafts say so, results serialise without NaN."""

import json
import math

import numpy as np
import pytest

from analysis.simulate_typetests import latency_device, turntable_ramps
from analysis.typetests import TypeTestError, follow_up, settling
from analysis.typetests.presets import PRESETS, TESTS, limits, preset_names


def test_every_limit_cites_standard_edition_and_clause():
    for (test, preset), lims in PRESETS.items():
        assert test in TESTS and preset in preset_names(test)
        for lim in lims:
            assert lim.standard and lim.edition and lim.clause, (test, preset, lim)
            if "DIS" in lim.standard:
                assert lim.draft, (test, preset, lim.quantity)
            assert lim.sense in ("max", "min")


def test_alert_and_25862_limits_are_drafts():
    assert limits("output", "msc116")["power_fail_alert"].draft
    assert limits("swirl")["swirl_error"].draft
    assert not limits("follow_up", "iso22090-1")["follow_up_error@0-10"].draft


def test_unknown_preset_lists_the_known_ones():
    with pytest.raises(TypeTestError) as err:
        limits("static", "iso9999")
    assert err.value.code == "unknown_preset"
    assert "msc116" in str(err.value)


def test_sec_latitude_and_per_field_limits():
    lim = limits("settling")["settle_point_error"]
    assert lim.value_at(latitude_deg=60.0) == pytest.approx(1.5)
    assert limits("swirl")["swirl_error"].value_at(field_ut=12.0) == pytest.approx(9.0)
    with pytest.raises(TypeTestError) as err:
        limits("card_settling")["card_settling_time"].value_at()
    assert err.value.code == "limit_unknown"


def test_results_serialise_without_nan():
    _, x, y = latency_device(turntable_ramps([10.0]), 20.0, latency_s=0.02)
    d = follow_up(x, y, 20.0, rate_dps=10.0).to_dict()
    json.dumps(d, allow_nan=False)
    assert d["check"]["limit"] == 0.5
    h = 90 + 50 * np.exp(-np.arange(5 * 3600) / 2400.0)
    s = settling(h, 1.0, latitude_deg=10.0).to_dict()  # settle point not tested: NaN values
    text = json.dumps(s, allow_nan=False)
    assert "NaN" not in text and s["checks"][1]["value"] is None
    assert not any(isinstance(v, float) and not math.isfinite(v) for v in s.values())


def test_the_docs_page_lists_every_preset():
    from pathlib import Path

    page = Path(__file__).resolve().parents[3] / "docs" / "architecture" / "typetests.md"
    text = page.read_text(encoding="utf-8")
    for test, preset in PRESETS:
        assert f"`{preset}`" in text, (test, preset)
