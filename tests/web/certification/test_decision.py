"""ILAC-G8 decision rules against hand-computed cases (no database)."""

import math

import pytest
from scipy.stats import chi2

from analysis import conformity
from dynerr_web.certification import decision as d


@pytest.fixture(autouse=True)
def _known_nu(monkeypatch):
    """These hand computations take ν as known (no averaging over an estimated ν, C1' of
    :mod:`analysis.conformity`, which ``tests/analysis/test_conformity.py`` checks)."""
    monkeypatch.setattr(conformity, "NU_REL_VAR", 0.0)


# Chi-square CDF in closed form (Abramowitz & Stegun 26.4.21, even ν):
# ν = 2: F(x) = 1 − e^{−x/2};  ν = 4: F(x) = 1 − e^{−x/2}·(1 + x/2).


def _cdf2(x):
    return 1.0 - math.exp(-x / 2.0)


def _cdf4(x):
    return 1.0 - math.exp(-x / 2.0) * (1.0 + x / 2.0)


def test_the_false_accept_risk_is_the_chi_square_probability_of_exceeding_the_limit():
    # ν = 2, σ̂ = σ_L: x = ν·σ̂²/σ_L² = 2 → 1 − e^{−1} = 0.6321205588.
    assert d.false_accept_risk(1.0, 1.0, 2) == pytest.approx(_cdf2(2.0), abs=1e-12)
    assert d.false_accept_risk(1.0, 1.0, 2) == pytest.approx(0.6321205588, abs=1e-9)
    # ν = 4, σ̂ = 0.5, σ_L = 1: x = 1 → 1 − 1.5·e^{−0.5} = 0.0902040104.
    assert d.false_accept_risk(0.5, 1.0, 4) == pytest.approx(0.0902040104, abs=1e-9)
    assert d.false_accept_risk(0.5, 1.0, 4) == pytest.approx(_cdf4(1.0), abs=1e-12)


def test_the_risk_at_the_guarded_acceptance_limit_is_two_and_a_half_percent():
    # ν = 2: χ²_{0.025,2} = −2·ln(0.975) = 0.0506356, so the analysis's σ_hi = σ·√(2/0.0506356).
    sigma = 0.3
    hi = sigma * math.sqrt(2.0 / (-2.0 * math.log(0.975)))
    assert d.false_accept_risk(sigma, hi, 2) == pytest.approx(0.025, abs=1e-12)


def test_the_normal_approximation_agrees_with_chi_square_for_many_degrees_of_freedom():
    # For ν = 5000 σ̂ is near-normal with sd σ/√(2ν); the two risks differ by < 0.005.
    for s_hat, s_lim in ((1.0, 1.01), (1.0, 1.02), (0.99, 1.0)):
        chi = d.false_accept_risk(s_hat, s_lim, 5000)
        norm = d.false_accept_risk_normal(s_hat, s_lim, 5000)
        assert abs(chi - norm) < 5e-3, (s_hat, s_lim, chi, norm)
    # At σ̂ = σ_L the normal approximation gives exactly one half.
    assert d.false_accept_risk_normal(1.0, 1.0, 50) == pytest.approx(0.5, abs=1e-12)


def test_the_uncertainty_is_the_upper_side_of_the_interval():
    u_plus, u_minus = d.sigma_uncertainty(0.5, 0.4, 0.7)
    assert u_plus == pytest.approx(0.2, abs=1e-12)
    assert u_minus == pytest.approx(0.1, abs=1e-12)


@pytest.mark.parametrize(
    ("sigma", "lo", "hi", "simple", "guarded", "non_binary"),
    [
        # k = 2, L = 1.5 (hand-computed): 2σ, 2σ_lo, 2σ_hi against 1.5.
        (0.5, 0.4, 0.7, "pass", "pass", "pass"),  # 1.0, 0.8, 1.4
        (0.7, 0.6, 0.8, "pass", "fail", "conditional_pass"),  # 1.4, 1.2, 1.6
        (0.8, 0.7, 0.95, "fail", "fail", "conditional_fail"),  # 1.6, 1.4, 1.9
        (1.0, 0.9, 1.2, "fail", "fail", "fail"),  # 2.0, 1.8, 2.4
    ],
)
def test_each_rule_gives_the_verdict_of_ilac_g8(sigma, lo, hi, simple, guarded, non_binary):
    got = {
        rule: d.decide_limit(
            name="sigma", rule=rule, sigma=sigma, ci_low=lo, ci_high=hi, dof=20, limit=1.5, k=2.0
        ).verdict
        for rule in d.RULES
    }
    assert got == {"simple": simple, "guarded": guarded, "non_binary": non_binary}


def test_the_acceptance_limit_is_where_the_intervals_upper_end_reaches_the_limit():
    c = d.decide_limit(
        name="sigma", rule="guarded", sigma=0.5, ci_low=0.4, ci_high=0.7, dof=20, limit=1.5, k=2.0
    )
    # [0.4, 0.7] is narrower than the χ²₂₀ interval of 0.5, so ν = 20 states σ: a measured
    # k·σ̂ = A has k·σ_hi = A·√(ν/χ²_{0.025,ν}), which reaches L = 1.5 at A = L·√(χ²_{0.025,ν}/ν)
    # (not L − k·U: a σ̂ there would have its σ_hi above L/k).
    a = 1.5 * math.sqrt(chi2.ppf(0.025, 20) / 20)
    assert c.acceptance_limit == pytest.approx(a, rel=1e-9)
    assert c.guard_band == pytest.approx(1.5 - a, rel=1e-9)
    assert c.quantity == pytest.approx(1.0, abs=1e-12)
    nb = d.decide_limit(
        name="sigma",
        rule="non_binary",
        sigma=0.5,
        ci_low=0.4,
        ci_high=0.7,
        dof=20,
        limit=1.5,
        k=2.0,
    )
    # Rejection limit: where k·σ_lo reaches L.
    assert nb.rejection_limit == pytest.approx(1.5 * math.sqrt(chi2.ppf(0.975, 20) / 20), rel=1e-9)


def test_an_accepted_criterion_states_its_false_accept_risk_and_a_rejected_one_the_other():
    ok = d.decide_limit(
        name="sigma", rule="simple", sigma=0.5, ci_low=0.4, ci_high=0.7, dof=4, limit=2.0, k=2.0
    )
    # σ_L = L/k = 1, ν = 4, σ̂ = 0.5 → 0.0902040104 (hand-computed above).
    assert ok.risk_false_accept == pytest.approx(0.0902040104, abs=1e-9)
    assert ok.risk_false_reject is None
    bad = d.decide_limit(
        name="sigma", rule="simple", sigma=1.0, ci_low=0.8, ci_high=1.3, dof=2, limit=1.8, k=2.0
    )
    # σ_L = 0.9: P(σ ≤ 0.9) = 1 − F₂(2/0.81) = e^{−1/0.81}.
    assert bad.verdict == "fail"
    assert bad.risk_false_reject == pytest.approx(math.exp(-1.0 / 0.81), abs=1e-9)
    assert bad.risk_false_accept is None


def test_the_overall_verdict_is_the_worst_and_the_risks_add_up():
    dec = d.decide(
        rule="non_binary",
        k=1.0,
        sigma=0.5,
        ci_low=0.5 * math.sqrt(4 / chi2.ppf(0.975, 4)),
        ci_high=0.5 * math.sqrt(4 / chi2.ppf(0.025, 4)),  # 1.437
        dof=4,
        sigma_limit=1.5,
        mean=0.15,
        mean_limit=0.2,
        band={
            "sigma_deg": 0.3,
            "ci95_deg": [0.3 * math.sqrt(2 / chi2.ppf(q, 2)) for q in (0.975, 0.025)],
            "dof": 2,
        },
        band_sigma_limit=0.4,
    )
    verdicts = {c.name: c.verdict for c in dec.criteria}
    assert verdicts == {"sigma": "pass", "band_sigma": "conditional_pass", "mean": "pass"}
    assert dec.verdict == "conditional_pass"
    # Risks: σ: F₄(4·0.25/2.25); band: F₂(2·0.09/0.16) = 1 − e^{−0.5625}; the mean has no
    # uncertainty here (simple acceptance, no risk).
    expected = _cdf4(1.0 / 2.25) + (1.0 - math.exp(-0.5625))
    assert dec.risk_false_accept == pytest.approx(expected, abs=1e-9)


def test_the_mean_is_decided_by_simple_acceptance():
    c = d.decide_mean(mean=-0.3, limit=0.2)
    assert (c.rule, c.value, c.verdict) == ("simple", 0.3, "fail")
    assert (
        d.decide(
            rule="guarded",
            k=2.0,
            sigma=0.1,
            ci_low=0.09,
            ci_high=0.11,
            dof=100,
            sigma_limit=1.5,
            mean=-0.3,
            mean_limit=0.2,
        ).verdict
        == "fail"
    )


def test_it_rejects_an_interval_that_does_not_contain_sigma():
    with pytest.raises(ValueError, match="must contain σ"):
        d.decide_limit(
            name="sigma", rule="simple", sigma=0.5, ci_low=0.6, ci_high=0.7, dof=10, limit=1.0
        )


def test_it_rejects_an_unknown_rule_and_non_positive_limits():
    with pytest.raises(ValueError, match="unknown decision rule"):
        d.decide_limit(
            name="sigma", rule="lenient", sigma=0.5, ci_low=0.4, ci_high=0.6, dof=10, limit=1.0
        )
    with pytest.raises(ValueError, match="positive"):
        d.decide_limit(
            name="sigma", rule="simple", sigma=0.5, ci_low=0.4, ci_high=0.6, dof=10, limit=0.0
        )
    with pytest.raises(ValueError, match="finite"):
        d.decide_limit(
            name="sigma",
            rule="simple",
            sigma=0.5,
            ci_low=float("nan"),
            ci_high=0.6,
            dof=10,
            limit=1.0,
        )
