"""The mean's interval, the reference-noise treatment and the stated risk of every criterion on
the run page, the certificate page, ``/verify/`` and the PDF, in English and Russian
(issue 18, last paragraph).

Truths: the interval is the analysis result's own ``mean_ci95_deg`` (what the worker stored);
the noise treatment is the one the reference data asked for (a stated s, or an unknown noise
of size u); the risks are the decision the certificate froze, formatted by
:func:`dynerr_web.core.numbers.risk_percent` — and two certificates whose risks differ must
print different sentences, so no sentence is a fixed text.
"""

from __future__ import annotations

import html
import re

import pytest
from django.urls import reverse

from analysis.uncertainty import MotionStatistics, ReferenceData, budget_from_values
from dynerr_web.certification.models import DecisionRule
from dynerr_web.core.numbers import risk_percent
from tests.web import factories as F

from .factories import analysed, make_done_run, make_issued, make_tolerance
from .test_one_number import _pdf_text

pytestmark = pytest.mark.django_db

STATED = ReferenceData(ref_uncertainty_deg=0.01, ref_k=2, ref_noise_deg=0.004)
UNKNOWN = ReferenceData(ref_uncertainty_deg=0.01, ref_k=2)


def _summary(reference):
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
    return a, summary


def _certificate(reference, *, limit, mean_limit, rule=DecisionRule.GUARDED, over=None):
    """An issued certificate; with `over`, the σ limit is ``over·k·σ̂`` (k the tolerance's)."""
    _a, summary = _summary(reference)
    device, profile = F.make_device(), F.make_profile()
    if over is not None:
        k = make_tolerance(
            device_model=device.device_model, profile=profile, name="probe"
        ).sigma_factor
        limit = over * float(k) * summary["budget"]["sigma_deg"]
    tol = make_tolerance(
        device_model=device.device_model,
        profile=profile,
        sigma_limit_deg=limit,
        decision_rule=rule,
        mean_limit_deg=mean_limit,
    )
    run = make_done_run(device=device, profile=profile, result={"summary": summary})
    return make_issued(run=run, tolerance=tol), summary


def _text(page: str) -> str:
    return " ".join(html.unescape(re.sub(r"<[^>]+>", " ", page)).split())


def _risks(page: str) -> dict[str, str]:
    """``{criterion: printed risk}`` of the statement's list."""
    out = {}
    for name, body in re.findall(r'<li data-criterion-risk="([a-z_]+)">(.*?)</li>', page, re.S):
        m = re.search(r"<span data-risk=\"[^\"]*\">([^<]*)</span>", body)
        out[name] = html.unescape(m.group(1)) if m else ""
    return out


def _expected(decision, lang):
    sep = "," if lang == "ru" else "."
    out = {}
    for c in decision["criteria"]:
        p = c["risk_false_accept"] if c["risk_false_accept"] is not None else c["risk_false_reject"]
        out[c["name"]] = risk_percent(p, decimal_separator=sep)
    return out


def _check_page(page: str, cert, summary, lang: str, noise: str) -> None:
    d = cert.decision
    # the stated risk of every criterion, the decision's own numbers
    assert {c["name"] for c in d["criteria"]} == {"sigma", "mean"}
    assert _risks(page) == _expected(d, lang)
    # the mean's 95 % interval, as the analysis stored it
    lo, hi = summary["mean_ci95_deg"]
    m = re.search(r'data-mean-low="([^"]+)" data-mean-high="([^"]+)"', page)
    assert m is not None, "the mean's interval is missing"
    assert float(m.group(1)) == pytest.approx(lo) and float(m.group(2)) == pytest.approx(hi)
    # how the reference's noise entered σ
    assert f'data-reference-noise="{noise}"' in page
    text = _text(page)
    if noise == "stated":
        assert ("σ = √(σ̂² − s²)" in text) and ("0.004" in text or "0,004" in text)
    else:
        assert "[0, u²]" in text
    if lang == "ru":
        assert "риск ложного принятия" in text and "Шум эталона" in text
    else:
        assert "false-accept risk" in text and "Reference noise" in text


@pytest.mark.parametrize("lang", ["en", "ru"])
@pytest.mark.parametrize(("reference", "noise"), [(STATED, "stated"), (UNKNOWN, "unknown")])
def test_certificate_verify_and_run_pages_state_mean_interval_noise_and_risks(
    client, lead, lang, reference, noise
):
    cert, summary = _certificate(reference, limit=1.0, mean_limit=0.5)
    assert cert.decision["verdict"] == "pass"
    assert cert.figures["result"]["mean_ci95_deg"] == pytest.approx(summary["mean_ci95_deg"])
    client.cookies["django_language"] = lang
    # /verify/ is public: anonymous
    page = client.get(reverse("certificates:verify", args=[cert.number])).content.decode()
    _check_page(page, cert, summary, lang, noise)
    client.force_login(lead)
    page = client.get(reverse("certificates:certificate_detail", args=[cert.pk])).content.decode()
    _check_page(page, cert, summary, lang, noise)
    run_page = client.get(reverse("benchruns:run_detail", args=[cert.run.pk])).content.decode()
    lo, hi = summary["mean_ci95_deg"]
    m = re.search(r'data-mean-low="([^"]+)" data-mean-high="([^"]+)"', run_page)
    assert m and float(m.group(1)) == pytest.approx(lo) and float(m.group(2)) == pytest.approx(hi)
    assert f'data-reference-noise="{noise}"' in run_page
    # the run page's standing states the risk the tolerance's decision computes
    assert set(_risks(run_page)) == {"sigma", "mean"}


def test_the_statement_sentence_states_the_decisions_risk_not_a_fixed_text(client, lead):
    # Two limits, two risks: each sentence (page and PDF) carries its own decision's number.
    loose, _ = _certificate(STATED, limit=1.0, mean_limit=0.5)
    # a limit just above k·σ̂: the non-binary rule accepts it with a risk of percents
    tight, _ = _certificate(STATED, limit=None, mean_limit=0.5, rule="non_binary", over=1.15)
    risks = [c.decision["risk_false_accept"] for c in (loose, tight)]
    assert None not in risks and risk_percent(risks[0]) != risk_percent(risks[1])
    client.force_login(lead)
    for cert in (loose, tight):
        total = risk_percent(cert.decision["risk_false_accept"])
        page = client.get(reverse("certificates:certificate_detail", args=[cert.pk]))
        sentence = re.search(
            r"<p data-statement-sentence>(.*?)</p>", page.content.decode(), re.S
        ).group(1)
        assert f"false-accept risk {total} (summed over the criteria)" in html.unescape(sentence)
        pdf = _pdf_text(cert)
        assert f"false-accept risk {total} (сумма" in pdf or f"false-accept risk {total}" in pdf
        for c in cert.decision["criteria"]:
            assert f"PFA {risk_percent(c['risk_false_accept'])}" in pdf
        assert "95 % interval of the mean" in pdf
        assert re.search(r"reference.s noise is stated \(s = 0\.004(0*)°\)", pdf)


def test_a_certificate_frozen_before_the_mean_interval_says_it_has_none(client, lead):
    _a, summary = _summary(UNKNOWN)
    for key in ("mean_u_deg", "mean_dof", "mean_ci95_deg"):
        summary.pop(key, None)
    device, profile = F.make_device(), F.make_profile()
    tol = make_tolerance(device_model=device.device_model, profile=profile, sigma_limit_deg=1.0)
    run = make_done_run(device=device, profile=profile, result={"summary": summary})
    cert = make_issued(run=run, tolerance=tol)
    assert "mean_ci95_deg" not in cert.figures["result"]  # the stored dict keeps its old keys
    page = client.get(reverse("certificates:verify", args=[cert.number])).content.decode()
    assert 'data-mean-interval="none"' in page
    assert "none: the result predates it" in _pdf_text(cert)


def test_each_risk_model_is_described_as_it_decided():
    # A certificate says how its own decision was computed: v2 (before the centring loss was
    # given back and while an unknown reference noise was credited) keeps its text.
    from dynerr_web.certification.decision import RISK_MODEL
    from dynerr_web.certification.pdf.conformity import _risk_text

    budget = {"rows": []}
    v2 = _risk_text(budget, 0.001, "chi-square-estimated-dof-v2")
    now = _risk_text(budget, 0.001, RISK_MODEL)
    assert RISK_MODEL == "chi-square-estimated-dof-v3"
    assert "centring" not in v2 and "not subtracted" not in v2
    assert "r² = 10/ν" in v2 and "r² = 20/ν" not in v2
    assert now.startswith(v2.split("; сумма")[0].replace("10/ν", "20/ν"))
    assert "centring removed given back" in now
    assert "unknown reference noise is not subtracted" in now
    assert "неизвестный шум эталона не вычитается" in now
