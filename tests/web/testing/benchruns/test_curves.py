"""Display-sized curves: a 15-minute 1 kHz run must not send megabytes to the browser."""

from __future__ import annotations

import json

import numpy as np
import pytest

from analysis import simulate
from analysis.profiles import paper_vessel_profile
from analysis.program import BenchLimits, check_motion, synthesize_program
from analysis.spectral import evaluate
from dynerr_web.testing.benchruns.curves import (
    MAX_CORR_POINTS,
    MAX_SERIES_POINTS,
    build_curves,
    motion_curve,
)


@pytest.fixture(scope="module")
def long_run():
    profile = paper_vessel_profile("roll")
    program = synthesize_program(profile, limits=BenchLimits(), seed=5, duration_s=900.0)
    sim = simulate.simulate_run(program, simulate.make_device("inclinometer"), fs=1000.0, seed=2)
    ev = evaluate(sim.x, sim.y, sim.fs, motion_band=profile.band)
    check = check_motion(sim.x, sim.fs, program)
    return sim, ev, check


def test_curves_of_a_15_minute_1khz_run_stay_under_300_kb(long_run):
    sim, ev, check = long_run
    assert sim.t.size == 900_000
    curves = build_curves(ev=ev, t=sim.t, x=sim.x, y=sim.y, motion=motion_curve(check))
    size = len(json.dumps(curves, separators=(",", ":")))
    assert size < 300_000, f"{size} bytes"
    assert len(curves["series"]["t"]) <= MAX_SERIES_POINTS
    assert len(curves["corr"]["lag_s"]) <= MAX_CORR_POINTS
    assert set(curves) == {"psd", "motion_band", "bands", "series", "corr", "response", "motion"}
    assert set(curves["psd"]) == {"f", "G", "cumulative"}
    assert set(curves["response"]) == {"f", "gain", "phase_deg", "coherence"}
    for key in ("f", "achieved", "target", "alarm_db", "abort_db", "bands", "status"):
        assert key in curves["motion"]


def test_decimated_series_keep_the_error_and_motion_peaks(long_run):
    sim, ev, _ = long_run
    s = build_curves(ev=ev, t=sim.t, x=sim.x, y=sim.y)["series"]
    e = sim.y - sim.x
    # Reference: the extremes of the full 900 000-sample arrays (6 significant digits sent).
    assert max(s["e"]) == pytest.approx(e.max(), rel=1e-5)
    assert min(s["e"]) == pytest.approx(e.min(), rel=1e-5)
    assert max(s["x"]) == pytest.approx(sim.x.max(), rel=1e-5)
    assert min(s["x"]) == pytest.approx(sim.x.min(), rel=1e-5)
    assert np.all(np.diff(s["t"]) > 0)


def test_the_binned_psd_keeps_the_error_variance(long_run):
    _, ev, _ = long_run
    psd = build_curves(ev=ev, t=np.arange(10.0), x=np.zeros(10), y=np.zeros(10))["psd"]
    # Reference: the last cumulative value is the area under G over [0, fs/2], i.e. σ².
    assert psd["cumulative"][-1] == pytest.approx(ev.sigma**2, rel=1e-3)
    assert len(psd["f"]) < 400


def test_the_heading_error_curve_wraps_like_the_analysis():
    # ±180° is +180° (analysis.prepare.wrap_deg), also a hair above +180°
    n = 64
    t = np.arange(n) / 10.0
    x = np.full(n, 10.0)
    e_true = np.resize([180.0, -180.0, 190.0, -170.0, 0.5, np.nextafter(180.0, 181.0)], n)
    y = x + e_true
    ev = evaluate(x, y, 10.0, heading=True)
    e = build_curves(ev=ev, t=t, x=x, y=y)["series"]["e"]
    assert e[:6] == [180.0, 180.0, -170.0, -170.0, 0.5, 180.0]
    assert all(-180.0 < v <= 180.0 for v in e)
