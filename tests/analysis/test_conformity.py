"""Decision rules (analysis.conformity) against analytic truth and a Monte Carlo not its own."""

import json
import math

import numpy as np
import pytest
from scipy import signal
from scipy.integrate import quad
from scipy.optimize import brentq
from scipy.stats import chi2, norm

from analysis import conformity
from analysis.cli import main
from analysis.conformity import (
    ALPHA,
    NU_REL_VAR,
    decide,
    decide_values,
    mean_posterior_exceeds,
)
from analysis.errors import AnalysisError
from analysis.spectral import evaluate
from analysis.uncertainty import ReferenceData, uncertainty_budget

FS = 10.0


def _ar2(n, rng, sigma=1.0, f0=0.1, zeta=0.05):
    """A roll-like resonance of process σ exactly `sigma` (AR(2), stationary variance)."""
    w0 = 2 * math.pi * f0
    r = math.exp(-zeta * w0 / FS)
    a1, a2 = 2 * r * math.cos(w0 * math.sqrt(1 - zeta**2) / FS), -(r**2)
    unit = (1 - a2) / ((1 + a2) * ((1 - a2) ** 2 - a1**2))
    burn = int(20 / (zeta * w0) * FS)
    w = sigma / math.sqrt(unit) * rng.standard_normal(n + burn)
    return signal.lfilter([1.0], [1.0, -a1, -a2], w)[burn:]


def _motion(n, rng):
    t = np.arange(n) / FS
    return sum(
        1.5 * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))
        for f in np.linspace(0.06, 0.2, 8)
    )


def _mixture_sf(nu, c, x):
    """P(σ > x), σ = c·√(ν'/χ²_ν'), ν' = ν·e^{r z}, r² = NU_REL_VAR/ν: by adaptive quadrature."""
    r = math.sqrt(NU_REL_VAR / nu)

    def f(z):
        v = max(nu * math.exp(r * z), 0.5)
        return norm.pdf(z) * chi2.cdf(v * c * c / (x * x), v)

    return quad(f, -12, 12, limit=200)[0]


def test_without_a_budget_the_risk_is_chi_square_averaged_over_the_estimated_nu():
    s, nu, lim = 0.4, 25.0, 0.5
    ci = tuple(s * math.sqrt(nu / chi2.ppf(q, nu)) for q in (0.975, 0.025))
    d = decide_values(rule="guarded", k=2.0, sigma=s, dof=nu, sigma_ci=ci, sigma_limit=2 * lim)
    c = d.criterion("sigma")
    assert c.p_exceeds == pytest.approx(_mixture_sf(nu, s, lim), rel=1e-4)
    a = brentq(lambda v: _mixture_sf(nu, v, lim) - ALPHA, 0.01, lim)
    assert c.acceptance_limit == pytest.approx(2 * a, rel=1e-4)
    # the averaging makes the rule stricter than the plain chi-square quantile
    assert a < lim * math.sqrt(chi2.ppf(ALPHA, nu) / nu)
    assert d.verdict == ("pass" if c.p_exceeds <= ALPHA else "fail")


def test_with_a_known_nu_the_guarded_limit_is_the_chi_square_quantile(monkeypatch):
    monkeypatch.setattr(conformity, "NU_REL_VAR", 0.0)
    s, nu, lim = 0.4, 25.0, 0.5
    d = decide_values(rule="guarded", k=1.0, sigma=s, dof=nu, sigma_limit=lim)
    c = d.criterion("sigma")
    assert c.acceptance_limit == pytest.approx(lim * math.sqrt(chi2.ppf(ALPHA, nu) / nu))
    assert c.p_exceeds == pytest.approx(chi2.cdf(nu * s**2 / lim**2, nu), rel=1e-9)


def test_type_b_rows_move_the_risk_as_the_variance_model_says():
    # A stated-rectangular scale row alone: σ² = σ_A² + 2κC' + κ²S. Monte Carlo by hand.
    s, nu = 0.45, 40.0
    budget = {
        "rows": [
            {"key": "sampling", "source": "A", "u_x": s / math.sqrt(2 * nu)},
            {
                "key": "scale",
                "source": "B",
                "distribution": "rectangular",
                "unit": "1",
                "u_x": 0.02 / math.sqrt(3),
                "c": 0.5 / s,  # C' = 0.5 deg²
                "c2": 9.0 / s - 0.25 / s**3,  # S = 9 deg²
            },
        ]
    }
    rng = np.random.default_rng(1)
    kappa = rng.uniform(-0.02, 0.02, 400_000)
    sig = np.sqrt(
        np.clip(
            s * s * nu / rng.chisquare(nu, kappa.size) + 2 * kappa * 0.5 + kappa**2 * 9.0, 0, None
        )
    )
    expect = float(np.mean(sig > 0.5))
    d = decide_values(rule="simple", k=1.0, sigma=s, dof=nu, sigma_limit=0.5, budget=budget)
    assert d.criterion("sigma").p_exceeds == pytest.approx(expect, abs=0.004)
    plain = decide_values(rule="simple", k=1.0, sigma=s, dof=nu, sigma_limit=0.5)
    assert d.criterion("sigma").p_exceeds > plain.criterion("sigma").p_exceeds + 0.01


def test_an_unknown_reference_noise_is_not_credited_and_a_stated_one_is():
    # (C2'): a one-sided row (variance somewhere in [0, u²]) may be absent, so the guarded
    # limit is the one without it; a stated noise s (C2) is subtracted: σ² = σ_A² − s².
    s, nu, u2 = 0.45, 40.0, 0.01
    unknown = {
        "rows": [
            {"key": "sampling", "source": "A", "u_x": s / math.sqrt(2 * nu)},
            {
                "key": "reference",
                "source": "B",
                "distribution": "one-sided rectangular",
                "unit": "deg²",
                "u_x": u2 / math.sqrt(12),
                "c": -1.0,
            },
        ]
    }
    stated = {
        "rows": [
            {"key": "sampling", "source": "A", "u_x": s / math.sqrt(2 * nu)},
            {"key": "reference", "source": "B", "distribution": "stated", "x": u2, "u_x": 0.0},
        ]
    }
    kw = {"rule": "guarded", "k": 1.0, "sigma": s, "dof": nu, "sigma_limit": 0.5}
    plain = decide_values(**kw).criterion("sigma")
    got = decide_values(**kw, budget=unknown).criterion("sigma")
    # the budget's side by 10⁵ Monte Carlo draws, the plain one by quadrature
    assert got.acceptance_limit == pytest.approx(plain.acceptance_limit, rel=6e-3)
    assert got.p_exceeds == pytest.approx(plain.p_exceeds, abs=0.003)
    # the stated noise, by hand: P(s²·g − u² > 0.25) with g = ν'/χ²_ν' (ν' as (C1'))
    rng = np.random.default_rng(2)
    nus = np.maximum(nu * np.exp(math.sqrt(20.0 / nu) * rng.standard_normal(400_000)), 0.5)
    expect = float(np.mean(s * s * nus / rng.chisquare(nus) - u2 > 0.25))
    less = decide_values(**kw, budget=stated).criterion("sigma")
    assert less.p_exceeds == pytest.approx(expect, abs=0.004)
    assert less.p_exceeds < plain.p_exceeds - 0.01


def test_the_mean_risk_is_the_two_sided_t_tail():
    p = mean_posterior_exceeds(0.05, 0.02, 10.0, 0.08)
    from scipy.stats import t

    assert p == pytest.approx(t.sf(1.5, 10) + t.cdf(-6.5, 10), rel=1e-9)


def test_non_binary_verdicts_and_the_summed_risk():
    nu = 30.0

    def ci(s):
        return tuple(s * math.sqrt(nu / chi2.ppf(q, nu)) for q in (0.975, 0.025))

    got = {}
    for s in (0.3, 0.47, 0.55, 0.9):
        d = decide_values(rule="non_binary", k=1, sigma=s, dof=nu, sigma_ci=ci(s), sigma_limit=0.5)
        got[s] = d.verdict
    assert got == {
        0.3: "pass",
        0.47: "conditional pass",
        0.55: "conditional fail",
        0.9: "fail",
    }
    d = decide_values(
        rule="non_binary",
        k=1,
        sigma=0.47,
        dof=nu,
        sigma_limit=0.5,
        mean=0.01,
        mean_u=0.01,
        mean_dof=20.0,
        mean_limit=0.1,
    )
    risks = d.risk_by_criterion
    assert d.risk_false_accept == pytest.approx(risks["sigma"] + risks["mean"])


def test_refuses_an_unknown_rule():
    with pytest.raises(AnalysisError, match="unknown decision rule"):
        decide_values(rule="lenient", k=1, sigma=0.4, dof=10, sigma_limit=0.5)


@pytest.mark.slow
def test_devices_at_the_limit_pass_rarely_and_the_old_symmetric_t_rule_did_not():
    # 200 narrow-band records, 2 min, true σ exactly σ_L, guarded rule with a sampling-only
    # budget. ILAC-G8 promises ≤ 2.5 %; the old rule (σ̂ + t·σ̂/√(2ν) ≤ σ_L) passed 11 %.
    rng = np.random.default_rng(18)
    lim, n, records = 0.5, 1200, 200
    new = old = 0
    for _ in range(records):
        x = _motion(n, rng)
        ev = evaluate(x, x + _ar2(n, rng, lim), FS)
        b = uncertainty_budget(ev, reference=ReferenceData())
        new += (
            decide(rule="guarded", k=1, evaluation=ev, sigma_limit=lim, budget=b).verdict == "pass"
        )
        old += ev.sigma + b.U <= lim
    assert new / records <= 0.05
    assert old / records > 0.08


@pytest.mark.slow
def test_the_mean_interval_covers_on_white_and_narrow_band_errors():
    rng = np.random.default_rng(7)
    n, records, hits = 3000, 200, 0
    for i in range(records):
        x = _motion(n, rng)
        e = 0.3 * rng.standard_normal(n) if i % 2 else _ar2(n, rng, 0.3)
        ev = evaluate(x, x + e, FS)
        lo, hi = ev.mean_ci95
        hits += lo <= 0.0 <= hi
    # 95 % ± 3 binomial SE (1.5 %) of 200 records
    assert 0.905 <= hits / records <= 0.995


def test_cli_prints_the_verdict_acceptance_limit_and_risk(tmp_path, capsys):
    rng = np.random.default_rng(3)
    t = np.arange(6000) / FS
    x = 5 * np.sin(2 * np.pi * 0.1 * t)
    y = x + 0.3 * rng.standard_normal(t.size)
    log = tmp_path / "run.csv"
    with open(log, "w", encoding="utf-8") as fh:
        fh.write("time_s,reference_deg,device_deg\n")
        for row in zip(t, x, y, strict=True):
            fh.write("{:.4f},{:.6f},{:.6f}\n".format(*row))
    assert main(["evaluate", str(log), "--limit", "1", "--k", "2", "--rule", "guarded"]) == 0
    out = capsys.readouterr().out
    assert "statement of conformity" in out and "verdict       pass" in out
    assert main(["evaluate", str(log), "--limit", "0.62", "--k", "2", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)["decision"]
    sig = d["criteria"][0]
    ev = evaluate(x, y, FS)
    # (C1): c and ν' reproduce the stated interval (shifted and widened by the centring loss)
    lo, hi = ev.sigma_ci95

    def ratio(v):
        return math.sqrt(chi2.ppf(0.975, v) / chi2.ppf(0.025, v))

    nu = ev.dof_sigma
    if hi / lo > ratio(nu) * (1 + 1e-6):
        nu = brentq(lambda v: ratio(v) - hi / lo, 0.2, 1e7, xtol=1e-9)
    c = hi * math.sqrt(chi2.ppf(0.025, nu) / nu)
    assert c >= ev.sigma
    r = c / ev.sigma
    assert sig["p_exceeds"] == pytest.approx(_mixture_sf(nu, c, 0.31), rel=1e-2)
    a = brentq(lambda v: _mixture_sf(nu, r * v, 0.31) - ALPHA, 0.01, 0.31)
    assert sig["acceptance_limit"] == pytest.approx(2 * a, rel=1e-3)


def _noise_coverage(reference, records=100, seed=11):
    """Device white error 0.05°, reference white noise 0.04°: share of budget intervals
    holding the device's σ (0.05°)."""
    rng = np.random.default_rng(seed)
    n, hits = 3000, 0
    for _ in range(records):
        theta = _motion(n, rng)
        x = theta + 0.04 * rng.standard_normal(n)
        y = theta + 0.05 * rng.standard_normal(n)
        b = uncertainty_budget(evaluate(x, y, FS), reference=reference)
        hits += b.interval[0] <= 0.05 <= b.interval[1]
    return hits / records


def test_a_stated_reference_noise_is_removed_from_sigma_and_the_interval_covers():
    stated = ReferenceData(ref_noise_deg=0.04)
    assert _noise_coverage(stated) >= 0.90  # ≥ 93 % target; 100 records, 3 SE of slack
    # the rectangular [0, u²] treatment of an unknown noise of the same size does not cover
    assert _noise_coverage(ReferenceData(ref_uncertainty_deg=0.04)) < 0.8
    rng = np.random.default_rng(2)
    theta = _motion(3000, rng)
    ev = evaluate(
        theta + 0.04 * rng.standard_normal(3000), theta + 0.05 * rng.standard_normal(3000), FS
    )
    b = uncertainty_budget(ev, reference=stated)
    assert b.sigma_corrected == pytest.approx(math.sqrt(ev.sigma**2 - 0.04**2))
    assert b.to_dict()["reference_noise"] == "stated"
    assert (
        uncertainty_budget(ev, reference=ReferenceData(ref_uncertainty_deg=0.04)).to_dict()[
            "reference_noise"
        ]
        == "unknown"
    )
    assert any(f["code"] == "reference_noise_corrected" for f in b.findings)


def test_sigma_is_the_error_as_read_so_the_resolution_is_not_subtracted():
    # Device readings rounded to q = 0.1° over white noise 0.02° (quantisation dominates).
    # Truth: σ of the error as read, √(σ_n² + q²/12) (θ mod q uniform under the motion). The
    # budget that subtracted [0, q²/12] covered it in 30 % of 5-min records; now the row only
    # states q (c = 0) and the interval is the sampling one.
    rng = np.random.default_rng(4)
    n, q, sn, records, hits = 3000, 0.1, 0.02, 60, 0
    truth = math.sqrt(sn**2 + q * q / 12.0)
    ref = ReferenceData(resolution_deg=q)
    for _ in range(records):
        theta = _motion(n, rng)
        y = q * np.round((theta + sn * rng.standard_normal(n)) / q)
        ev = evaluate(theta, y, FS)
        b = uncertainty_budget(ev, reference=ref)
        assert b.row("resolution").u_sigma == 0.0 and b.row("resolution").shift == 0.0
        assert b.interval == pytest.approx(ev.sigma_ci95, rel=5e-3)  # t vs χ² ends
        hits += b.interval[0] <= truth <= b.interval[1]
    # 86 % in benchmarks/bench_decision.py --coverage (200 records); the old budget: 30 %
    assert hits / records >= 0.7
    d = decide_values(
        rule="guarded", k=1, sigma=ev.sigma, dof=ev.dof_sigma, sigma_limit=1.0, budget=b
    )
    plain = decide_values(rule="guarded", k=1, sigma=ev.sigma, dof=ev.dof_sigma, sigma_limit=1.0)
    assert d.criterion("sigma").acceptance_limit == pytest.approx(
        plain.criterion("sigma").acceptance_limit, rel=1e-2
    )
