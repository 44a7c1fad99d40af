"""Certificates decide with the uncertainty budget's U and print its table (pypdf)."""

from __future__ import annotations

import io
import itertools

import numpy as np
import pytest
from django.urls import reverse
from pypdf import PdfReader

from analysis.uncertainty import MotionStatistics, ReferenceData, budget_from_values
from dynerr_web.certification.models import DecisionRule
from dynerr_web.certification.pdf import fmt
from dynerr_web.core.templatetags.dynerr_ui import sig
from tests.web import factories as F

from .factories import analysed, make_done_run, make_issued, make_tolerance

pytestmark = pytest.mark.django_db


def _budget(reference: ReferenceData):
    """The real analysis's summary with a budget computed on its own σ and ν, and the budget."""
    a = analysed()
    summary = dict(a["result"]["summary"])
    motion = MotionStatistics(
        motion_sigma_deg=4.0, motion_rate_sigma_dps=3.0, cov_error_motion=0.3, cov_error_rate=-0.2
    )
    budget = budget_from_values(
        sigma=a["result"]["sigma_deg"],
        dof_sigma=summary["dof_sigma"],
        reference=reference,
        motion=motion,
    )
    summary["budget"], summary["budget_reason"] = budget.to_dict(), None
    return a, summary, budget


def _certificate(summary, *, limit, rule):
    """Tolerance first (the rule is fixed before the run), then the run, then the certificate."""
    device, profile = F.make_device(), F.make_profile()
    tol = make_tolerance(
        device_model=device.device_model, profile=profile, sigma_limit_deg=limit, decision_rule=rule
    )
    run = make_done_run(device=device, profile=profile, result={"summary": summary})
    return make_issued(run=run, tolerance=tol)


def test_a_guarded_decision_states_the_risk_of_the_chi_square_and_type_b_model():
    ref = ReferenceData(ref_uncertainty_deg=0.01, ref_k=2, scale_error=0.01, timing_s=0.02)
    a, summary, budget = _budget(ref)
    sigma, nu = a["result"]["sigma_deg"], summary["dof_sigma"]
    limit = 1.2 * sigma
    cert = _certificate(summary, limit=limit, rule=DecisionRule.GUARDED)
    c = next(c for c in cert.decision["criteria"] if c["name"] == "sigma")
    assert c["uncertainty_basis"] == "budget"
    assert c["guard_band"] == pytest.approx(limit - c["acceptance_limit"], rel=1e-9)
    # Truth, an independent Monte Carlo of the model: σ² = σ̂²·ν'/χ²_ν' + 2κC' + κ²S + 2δD'
    # + δ²R (κ, δ rectangular; ν' = ν·e^{r z}, r² = 20/ν); the unknown reference noise v_r is
    # not credited (C2')
    rng = np.random.default_rng(5)
    n = 400_000
    nus = nu * np.exp(np.sqrt(20.0 / nu) * rng.standard_normal(n))
    kap = rng.uniform(-0.01, 0.01, n)
    dt = rng.uniform(-0.02, 0.02, n)
    var = (
        sigma**2 * nus / rng.chisquare(nus)
        + 2 * kap * 0.3
        + kap**2 * 16.0
        + 2 * dt * -0.2
        + dt**2 * 9.0
    )
    p_exceeds = float(np.mean(np.sqrt(np.clip(var, 0, None)) > limit / c["k"]))
    got = (
        c["risk_false_accept"] if c["risk_false_accept"] is not None else 1 - c["risk_false_reject"]
    )
    assert got == pytest.approx(p_exceeds, abs=0.005)
    assert cert.verdict == (
        "pass" if p_exceeds <= 0.02 else "fail" if p_exceeds > 0.03 else cert.verdict
    )
    assert cert.figures["uncertainty"]["basis"] == "budget"
    assert cert.figures["uncertainty"]["budget"]["U_deg"] == pytest.approx(budget.U)


def test_without_a_budget_the_certificate_falls_back_to_the_sampling_interval_and_says_so():
    cert = make_issued(sigma_limit_deg=1.0, decision_rule=DecisionRule.GUARDED)
    run = cert.run
    c = next(c for c in cert.decision["criteria"] if c["name"] == "sigma")
    assert c["uncertainty_basis"] == "chi-square"
    assert c["guard_band"] == pytest.approx(c["limit"] - c["acceptance_limit"], rel=1e-9)
    # stricter than the plain chi-square rule (which accepts up to L·σ̂/σ_hi): ν is estimated
    r = run.result
    assert c["acceptance_limit"] <= c["limit"] * r.sigma_deg / r.sigma_ci_high_deg + 1e-12
    unc = cert.figures["uncertainty"]
    assert unc["basis"] == "chi-square" and "reference" in unc["reason"]
    text = "\n".join(p.extract_text() for p in _reader(cert).pages)
    assert "No uncertainty budget" in text


def test_the_pdf_prints_the_budget_table_with_k_and_the_coverage_probability():
    ref = ReferenceData(
        ref_uncertainty_deg=0.01, ref_k=2, scale_error=0.002, timing_s=0.005, resolution_deg=0.01
    )
    _a, summary, budget = _budget(ref)
    cert = _certificate(summary, limit=1.0, rule=DecisionRule.NON_BINARY)
    text = " ".join(" ".join(p.extract_text() for p in _reader(cert).pages).split())
    assert "Uncertainty budget of σ" in text
    for label in ("sampling of σ", "reference's scale error", "device resolution"):
        assert label in text
    assert f"k = {fmt(budget.k)}" in text
    assert "P = 95 %" in text
    assert "U = k·u" in text and f"{fmt(budget.U)}°" in text
    assert "from the uncertainty budget" in text


def _reader(cert):
    with cert.pdf.open("rb") as fh:
        return PdfReader(io.BytesIO(fh.read()))


def test_the_certificate_page_says_which_uncertainty_the_decision_used(client, lead):
    _a, summary, budget = _budget(
        ReferenceData(ref_uncertainty_deg=0.01, scale_error=0.002, timing_s=0.005)
    )
    cert = _certificate(summary, limit=1.0, rule=DecisionRule.GUARDED)
    client.force_login(lead)
    page = client.get(reverse("certificates:certificate_detail", args=[cert.pk])).content.decode()
    assert 'data-uncertainty-basis="budget"' in page
    assert f"U = {sig(budget.U)}°" in page


def test_a_guarded_pass_states_a_risk_of_at_most_2_5_percent_and_the_risk_falls_with_the_limit():
    # Truth: ILAC-G8 §4.2.2 — a guarded pass means P(σ > L/k | data) ≤ 2.5 %; P falls as L grows.
    from dynerr_web.certification import decision as rules

    b = budget_from_values(
        sigma=0.3, dof_sigma=60.0, reference=ReferenceData(ref_uncertainty_deg=0.02, ref_k=2)
    )
    hi = b.interval[1]
    risks = []
    for f in (1.6, 1.8, 2.0, 2.2, 2.6, 3.0):
        c = rules.decide_limit(
            name="sigma",
            rule="guarded",
            sigma=0.3,
            ci_low=0.25,
            ci_high=0.35,
            dof=60.0,
            limit=f * hi,
            k=2.0,
            budget=b.to_dict(),
        )
        assert c.uncertainty_basis == "budget"
        p = c.risk_false_accept if c.verdict == "pass" else 1 - c.risk_false_reject
        assert (c.verdict == "pass") == (p <= 0.025 + 1e-9)
        assert (c.verdict == "pass") == (c.acceptance_limit + 1e-12 >= 2.0 * 0.3)
        risks.append(p)
    assert all(a >= b_ for a, b_ in itertools.pairwise(risks))
    assert risks[0] > 0.025 and risks[-1] < 0.025


def test_the_non_binary_rule_uses_the_budget_s_lower_end_for_a_conditional_fail():
    # Truth: ILAC-G8 §4.2.3 by hand: k·σ > L ≥ k·σ_lo → conditional fail, with σ_lo the budget's.
    from dynerr_web.certification import decision as rules

    motion = MotionStatistics(motion_sigma_deg=5.0, motion_rate_sigma_dps=3.0, cov_error_motion=0.4)
    b = budget_from_values(
        sigma=0.3, dof_sigma=400.0, reference=ReferenceData(scale_error=0.02), motion=motion
    )
    lo = b.interval[0]
    chi_lo = 0.29  # a sampling interval narrower than the budget's
    assert lo < chi_lo
    limit = 0.5 * (lo + chi_lo)  # below both σ and the sampling interval, above the budget's lo
    with_budget = rules.decide_limit(
        name="sigma",
        rule="non_binary",
        sigma=0.3,
        ci_low=chi_lo,
        ci_high=0.31,
        dof=400.0,
        limit=limit,
        budget=b.to_dict(),
    )
    without = rules.decide_limit(
        name="sigma",
        rule="non_binary",
        sigma=0.3,
        ci_low=chi_lo,
        ci_high=0.31,
        dof=400.0,
        limit=limit,
    )
    assert with_budget.verdict == "conditional_fail" and without.verdict == "fail"
    # the rejection limit lies beyond L (the data might still come from a conforming device)
    # and beyond σ̂, which is why this σ̂ is a conditional fail and not a fail
    assert limit < 0.3 <= with_budget.rejection_limit
    assert with_budget.risk_false_reject is not None and with_budget.risk_false_reject < 0.975
