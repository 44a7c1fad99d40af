"""Certificates decide with the uncertainty budget's U and print its table (pypdf)."""

from __future__ import annotations

import io

import pytest
import scipy.stats
from django.urls import reverse
from pypdf import PdfReader

from analysis.uncertainty import MotionStatistics, ReferenceData, budget_from_values
from dynerr_web.certificates.models import DecisionRule
from dynerr_web.certificates.pdf import fmt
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


def test_a_guarded_decision_uses_the_budget_s_u_where_the_sampling_term_would_pass():
    ref = ReferenceData(ref_uncertainty_deg=0.01, ref_k=2, scale_error=0.01, timing_s=0.02)
    a, summary, budget = _budget(ref)
    sigma, chi_hi = a["result"]["sigma_deg"], a["result"]["sigma_ci_high_deg"]
    budget_hi = budget.interval[1]
    assert budget_hi > chi_hi  # the bench's contributions widen the interval
    limit = 0.5 * (chi_hi + budget_hi)  # passes on σ_hi alone, fails with the budget
    cert = _certificate(summary, limit=limit, rule=DecisionRule.GUARDED)
    c = next(c for c in cert.decision["criteria"] if c["name"] == "sigma")
    # Truth: ILAC-G8 guarded rule by hand: w = k·(σ_hi − σ) with σ_hi the budget's upper end.
    assert c["uncertainty_basis"] == "budget"
    assert c["guard_band"] == pytest.approx(budget_hi - sigma, rel=1e-9)
    assert c["acceptance_limit"] == pytest.approx(limit - (budget_hi - sigma), rel=1e-9)
    assert cert.verdict == "fail"
    # the false-reject risk from u_c and ν_eff (Student t about σ̂ + s), by scipy
    z = (limit - (sigma + budget.shift)) / budget.u_c
    p_exceeds = scipy.stats.t.sf(z, budget.dof_eff)
    assert c["risk_false_reject"] == pytest.approx(1 - p_exceeds, rel=1e-9)
    assert cert.figures["uncertainty"]["basis"] == "budget"
    assert cert.figures["uncertainty"]["budget"]["U_deg"] == pytest.approx(budget.U)


def test_without_a_budget_the_certificate_falls_back_to_the_sampling_interval_and_says_so():
    cert = make_issued(sigma_limit_deg=1.0, decision_rule=DecisionRule.GUARDED)
    run = cert.run
    c = next(c for c in cert.decision["criteria"] if c["name"] == "sigma")
    assert c["uncertainty_basis"] == "chi-square"
    assert c["guard_band"] == pytest.approx(
        run.result.sigma_ci_high_deg - run.result.sigma_deg, rel=1e-9
    )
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


def test_with_a_student_budget_the_risk_at_the_acceptance_limit_is_2_5_percent():
    # Truth: σ_hi = σ̂ + s + t_0.975(ν_eff)·u_c, so P(σ > σ_hi) = 2.5 % exactly.
    from dynerr_web.certificates import decision as rules

    b = budget_from_values(
        sigma=0.3, dof_sigma=60.0, reference=ReferenceData(ref_uncertainty_deg=0.02, ref_k=2)
    )
    assert b.k_method == "student-t"
    hi = b.interval[1]
    c = rules.decide_limit(
        name="sigma",
        rule="guarded",
        sigma=0.3,
        ci_low=0.25,
        ci_high=0.35,
        dof=60.0,
        limit=2 * hi,
        k=2.0,
        budget=b.to_dict(),
    )
    assert c.verdict == "pass" and c.uncertainty_basis == "budget"
    assert c.risk_false_accept == pytest.approx(0.025, rel=1e-6)


def test_the_non_binary_rule_uses_the_budget_s_lower_end_for_a_conditional_fail():
    # Truth: ILAC-G8 §4.2.3 by hand: k·σ > L ≥ k·σ_lo → conditional fail, with σ_lo the budget's.
    from dynerr_web.certificates import decision as rules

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
    assert with_budget.rejection_limit == pytest.approx(limit + (0.3 - lo), rel=1e-9)
