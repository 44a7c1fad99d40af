"""Uncertainty budget of σ (analysis.uncertainty) against hand computation and Monte Carlo."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.stats

from analysis.errors import AnalysisError
from analysis.spectral import evaluate
from analysis.uncertainty import (
    MotionStatistics,
    ReferenceData,
    budget_from_values,
    monte_carlo_sigma,
    motion_statistics,
    uncertainty_budget,
)


def _pair(seed=0, n=6000, fs=10.0, lag_s=0.05, gain=0.02, noise=0.05):
    """A random-phase motion with an exact rate, a device with lag, gain error and noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fs
    T = n / fs
    f = np.arange(int(0.05 * T), int(0.5 * T) + 1) / T
    c = rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)
    x = (np.exp(2j * np.pi * np.outer(t, f)) @ c).real
    y = (1 + gain) * (
        np.exp(2j * np.pi * np.outer(t, f)) @ (c * np.exp(-2j * np.pi * f * lag_s))
    ).real
    return x, y + noise * rng.standard_normal(n), fs


def test_sampling_alone_is_sigma_over_root_two_nu_with_student_k():
    # Truth: hand computation, u = σ/√(2ν), k = t_0.975(ν), U = k·u.
    b = budget_from_values(sigma=0.2, dof_sigma=50.0, reference=ReferenceData())
    u = 0.2 / math.sqrt(100.0)
    assert b.u_c == pytest.approx(u, rel=1e-12)
    assert b.dof_eff == pytest.approx(50.0, rel=1e-12)
    assert b.k == pytest.approx(scipy.stats.t.ppf(0.975, 50.0), rel=1e-12)
    assert pytest.approx(b.k * u, rel=1e-12) == b.U
    assert b.k_method == "student-t"
    assert b.interval == pytest.approx((0.2 - b.U, 0.2 + b.U), rel=1e-12)


def test_linear_scale_row_is_c_times_u_and_welch_satterthwaite_combines():
    # Truth: hand computation: c = C'/σ, u_κ = a/√3, ν_eff = u_c⁴ / (u_A⁴/ν), κ tiny (U5 ≈ linear).
    sigma, nu = 0.3, 80.0
    motion = MotionStatistics(motion_sigma_deg=5.0, motion_rate_sigma_dps=3.0, cov_error_motion=0.5)
    ref = ReferenceData(scale_error=1e-3)
    b = budget_from_values(sigma=sigma, dof_sigma=nu, reference=ref, motion=motion)
    row = b.row("scale")
    assert row.c == pytest.approx(0.5 / sigma, rel=1e-12)
    assert row.u_x == pytest.approx(1e-3 / math.sqrt(3), rel=1e-12)
    assert row.u_sigma == pytest.approx(abs(row.c) * row.u_x, rel=2e-3)
    u_a = sigma / math.sqrt(2 * nu)
    u_c = math.hypot(u_a, row.u_sigma)
    assert b.u_c == pytest.approx(u_c, rel=2e-3)
    assert b.dof_eff == pytest.approx(u_c**4 / (u_a**4 / nu), rel=5e-3)
    assert math.isinf(row.dof)


def test_uncorrelated_error_keeps_the_second_order_scale_term():
    # Truth: U5 with C' = 0: u = ½·c2·√0.8·u², s = ½·c2·u² (rectangular κ), c2 = S/σ.
    sigma, S = 0.05, 25.0
    motion = MotionStatistics(motion_sigma_deg=5.0, motion_rate_sigma_dps=1.0)
    ref = ReferenceData(scale_error=1e-3)
    b = budget_from_values(sigma=sigma, dof_sigma=1e6, reference=ref, motion=motion)
    row = b.row("scale")
    u = 1e-3 / math.sqrt(3)
    c2 = S / sigma
    assert row.c == 0.0
    assert row.c2 == pytest.approx(c2, rel=1e-12)
    assert row.u_sigma == pytest.approx(0.5 * c2 * math.sqrt(0.8) * u * u, rel=2e-2)
    assert row.shift == pytest.approx(0.5 * c2 * u * u, rel=2e-2)


def test_reference_noise_is_one_sided_and_moves_the_interval_down():
    # Truth: U3 small-u limit: width u²/(2σ), u_i = width/√12, shift = −width/2.
    sigma, u_ref = 0.2, 0.02
    b = budget_from_values(
        sigma=sigma, dof_sigma=1e4, reference=ReferenceData(ref_uncertainty_deg=2 * u_ref, ref_k=2)
    )
    row = b.row("reference")
    width = u_ref**2 / (2 * sigma)
    assert row.u_sigma == pytest.approx(width / math.sqrt(12), rel=2e-2)
    assert row.shift == pytest.approx(-width / 2, rel=2e-2)
    assert b.shift == pytest.approx(row.shift, rel=1e-12)
    centre = 0.5 * (b.interval[0] + b.interval[1])
    assert centre == pytest.approx(sigma + row.shift, rel=1e-3)


def test_dominant_rectangular_gives_k_165():
    # Truth: a rectangular alone has its 95 % interval at ±0.95·a = ±1.645·u (EA-4/02, GUM G.2.3).
    motion = MotionStatistics(
        motion_sigma_deg=10.0, motion_rate_sigma_dps=1.0, cov_error_motion=5.0
    )
    b = budget_from_values(
        sigma=1.0, dof_sigma=1e7, reference=ReferenceData(scale_error=0.01), motion=motion
    )
    assert b.k_method == "convolution"
    assert b.k == pytest.approx(0.95 * math.sqrt(3), rel=1e-2)
    assert any(f["code"] == "budget_non_normal" for f in b.findings)


def test_motion_moments_from_the_spectra_equal_the_time_domain_ones():
    # Truth: time-domain covariances of the series (motion_statistics), exact rate of the sines.
    x, y, fs = _pair()
    ev = evaluate(x, y, fs)
    b = uncertainty_budget(ev, reference=ReferenceData(scale_error=0.002, timing_s=0.01))
    series = motion_statistics(x, y, fs)
    m = b.motion
    assert m.source == "response"
    assert m.motion_sigma_deg == pytest.approx(series.motion_sigma_deg, rel=1e-3)
    assert m.motion_rate_sigma_dps == pytest.approx(series.motion_rate_sigma_dps, rel=2e-2)
    assert m.cov_error_motion == pytest.approx(series.cov_error_motion, rel=2e-2)
    assert m.cov_error_rate == pytest.approx(series.cov_error_rate, rel=2e-2)
    # the lag makes the error follow the rate: D' = −τ(1+g)·σ_ẋ² to first order
    assert m.cov_error_rate == pytest.approx(
        -0.05 * 1.02 * series.motion_rate_sigma_dps**2, rel=0.05
    )


def test_corrections_reported_by_the_evaluation_become_rectangular_rows():
    # Truth: a rectangular of half-width a has u = a/√3.
    x, y, fs = _pair()
    ev = evaluate(x, y, fs)
    detail = {"code": "resampled", "text": "…", "sigma_change_deg": 0.006}
    ev = type(ev)(**{**ev.__dict__, "finding_details": (*ev.finding_details, detail)})
    b = uncertainty_budget(ev, reference=ReferenceData())
    assert b.row("resampled").u_sigma == pytest.approx(0.006 / math.sqrt(3), rel=1e-3)


def test_budget_to_dict_is_json():
    x, y, fs = _pair()
    ref = ReferenceData(
        ref_uncertainty_deg=0.01, scale_error=0.002, timing_s=0.005, resolution_deg=0.01
    )
    d = uncertainty_budget(evaluate(x, y, fs), reference=ref).to_dict()
    json.dumps(d, allow_nan=False)
    assert [r["key"] for r in d["rows"]] == [
        "sampling",
        "reference",
        "scale",
        "timing",
        "resolution",
    ]
    assert d["U_deg"] == pytest.approx(d["k"] * d["u_c_deg"])


def test_refuses_scale_without_motion_and_bad_figures():
    with pytest.raises(AnalysisError, match="motion"):
        budget_from_values(sigma=0.1, dof_sigma=10, reference=ReferenceData(scale_error=0.01))
    with pytest.raises(AnalysisError, match="timing_s"):
        ReferenceData(timing_s=-1.0)
    with pytest.raises(AnalysisError, match="scale_distribution"):
        ReferenceData(scale_distribution="u-shaped")
    with pytest.raises(AnalysisError, match="σ > 0"):
        budget_from_values(sigma=0.0, dof_sigma=10, reference=ReferenceData())


#: Monte Carlo cases: the bench's figures and the simulated device (gain error, lag, noise).
MC_CASES = {
    "sampling": {
        "reference": ReferenceData(
            ref_uncertainty_deg=0.005, scale_error=0.001, timing_s=0.002, resolution_deg=0.01
        ),
        "lag_s": 0.02,
        "noise_deg": 0.05,
    },
    "scale": {"reference": ReferenceData(scale_error=0.01), "gain_error": 0.02, "noise_deg": 0.05},
    "timing": {"reference": ReferenceData(timing_s=0.02), "lag_s": 0.05, "noise_deg": 0.03},
    "mixed": {
        "reference": ReferenceData(
            ref_uncertainty_deg=0.02, ref_k=2, scale_error=0.005, timing_s=0.01, resolution_deg=0.01
        ),
        "gain_error": 0.01,
        "lag_s": 0.02,
        "noise_deg": 0.05,
    },
    "mixed-welch": {
        "reference": ReferenceData(
            ref_uncertainty_deg=0.02, ref_k=2, scale_error=0.005, timing_s=0.01, resolution_deg=0.01
        ),
        "gain_error": 0.01,
        "lag_s": 0.02,
        "noise_deg": 0.05,
        "method": "welch",
    },
}


@pytest.mark.slow  # > 10 s (--durations)
@pytest.mark.parametrize("name", sorted(MC_CASES))
def test_expanded_uncertainty_matches_monte_carlo_within_10_percent(name):
    # Truth: JCGM 101 propagation: 200 simulated runs with the reference's errors drawn
    # from their distributions, each evaluated by analysis.spectral.evaluate.
    mc = monte_carlo_sigma(
        fs=5.0, duration_s=300.0, motion_sigma_deg=5.0, runs=200, seed=1, **MC_CASES[name]
    )
    U = float(np.median(mc.budgets_U))
    assert pytest.approx(mc.half_width, rel=0.10) == U, name
    assert mc.covered >= 0.90, name


def test_cli_evaluate_budget_adds_the_budget_to_json_and_the_table(tmp_path, capsys):
    # Truth: the library's budget on the same pair (load_pair + evaluate_pair + series moments).
    from analysis.cli import main
    from analysis.prepare import load_pair
    from analysis.spectral import evaluate_pair

    x, y, fs = _pair(n=3000)
    log = tmp_path / "run.csv"
    t = np.arange(x.size) / fs
    np.savetxt(
        log,
        np.column_stack([t, x, y]),
        delimiter=",",
        fmt="%.6f",
        header="time_s,reference_deg,device_deg",
        comments="",
    )
    opts = ["--ref-u", "0.02", "--ref-k", "2", "--ref-scale", "0.002", "--timing-u", "0.005"]
    assert main(["evaluate", str(log), "--json", *opts, "--device-resolution", "0.01"]) == 0
    d = json.loads(capsys.readouterr().out)["budget"]
    pair = load_pair(str(log))
    ref = ReferenceData(
        ref_uncertainty_deg=0.02, ref_k=2, scale_error=0.002, timing_s=0.005, resolution_deg=0.01
    )
    lib = uncertainty_budget(
        evaluate_pair(pair), reference=ref, motion=motion_statistics(pair.x, pair.y, pair.fs)
    )
    assert d["U_deg"] == pytest.approx(lib.U, rel=1e-9)
    assert d["reference"]["u_ref_deg"] == pytest.approx(0.01)
    assert main(["evaluate", str(log), "--budget"]) == 0
    out = capsys.readouterr().out
    assert "uncertainty budget of σ" in out and "U = " in out
    assert main(["evaluate", str(log), "--json"]) == 0
    assert "budget" not in json.loads(capsys.readouterr().out)
