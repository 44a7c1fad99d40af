"""One number has one value on every page (issue 17 item 5): the false-accept risk, the budget's
input uncertainties and σ's interval read the same on the web pages and in the PDF.

Truths: the risk strings are written out by hand for the values asked (0, 1e-5, 0.004, 0.3…);
the budget's standard uncertainties come from the reference data themselves (u_ref = U/k,
q/√12), not from the budget's rows.
"""

from __future__ import annotations

import html
import io
import math
import re

import pytest
from django.template import Context, Template
from django.urls import reverse
from django.utils import translation
from pypdf import PdfReader

from analysis.uncertainty import MotionStatistics, ReferenceData, budget_from_values
from dynerr_web.certification.models import DecisionRule
from dynerr_web.certification.pdf import fmt
from dynerr_web.certification.pdf.text import _pct
from dynerr_web.core.numbers import risk_percent
from dynerr_web.core.templatetags.dynerr_ui import sig
from tests.web import factories as F

from .factories import analysed, make_done_run, make_issued, make_tolerance

pytestmark = pytest.mark.django_db

#: (probability, what the certificate prints), by hand.
RISKS = [
    (0.0, "0.00 %"),
    (1e-5, "< 0.01 %"),
    (9.9e-5, "< 0.01 %"),
    (1e-4, "0.01 %"),
    (0.004, "0.40 %"),
    (0.025, "2.50 %"),
    (0.3, "30.00 %"),
    (0.99999, "> 99.99 %"),
    (1.0, "100.00 %"),
    (None, "—"),
]


@pytest.mark.parametrize(("p", "text"), RISKS)
def test_the_web_filter_and_the_pdf_print_a_risk_alike(p, text):
    page = Template("{% load dynerr_ui %}{{ p|risk }}")
    with translation.override("en"):
        web = page.render(Context({"p": p}, autoescape=False))
    assert web == _pct(p) == risk_percent(p) == text
    with translation.override("ru"):
        ru = page.render(Context({"p": p}, autoescape=False))
    assert ru == text.replace(".", ",")  # the page's decimal comma, the same digits


def _budget(reference: ReferenceData):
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
    device, profile = F.make_device(), F.make_profile()
    tol = make_tolerance(
        device_model=device.device_model, profile=profile, sigma_limit_deg=limit, decision_rule=rule
    )
    run = make_done_run(device=device, profile=profile, result={"summary": summary})
    return make_issued(run=run, tolerance=tol)


def _pdf_text(cert) -> str:
    with cert.pdf.open("rb") as fh:
        reader = PdfReader(io.BytesIO(fh.read()))
    return " ".join(" ".join(p.extract_text() for p in reader.pages).split())


REF = ReferenceData(
    ref_uncertainty_deg=0.01, ref_k=2, scale_error=0.002, timing_s=0.005, resolution_deg=0.01
)


@pytest.mark.parametrize("limit", [1.0, 0.3])
def test_the_certificate_page_and_its_pdf_state_the_same_false_accept_risk(client, lead, limit):
    _a, summary, _b = _budget(REF)
    cert = _certificate(summary, limit=limit, rule=DecisionRule.SIMPLE)
    risk = cert.decision["risk_false_accept"]
    assert risk is not None
    client.force_login(lead)
    page = client.get(reverse("certificates:certificate_detail", args=[cert.pk])).content.decode()
    cell = re.search(r"<td data-risk-false-accept>(.*?)</td>", page).group(1)
    printed = html.unescape(cell)
    assert printed == risk_percent(risk)
    assert f"summed over the criteria: {printed}" in _pdf_text(cert)


def _budget_rows(page: str) -> dict[str, tuple[str, str]]:
    return {
        key: (u, unit)
        for key, u, unit in re.findall(
            r'<tr data-row="([a-z_]+)"[^>]*>.*?data-u="([^"]+)" data-unit="([^"]*)"', page
        )
    }


@pytest.mark.parametrize("lang", ["en", "ru"])
def test_the_budget_shows_standard_uncertainties_in_degrees(client, lead, lang):
    _a, summary, _b = _budget(REF)
    cert = _certificate(summary, limit=1.0, rule=DecisionRule.GUARDED)
    client.cookies["django_language"] = lang
    client.force_login(lead)
    page = client.get(reverse("benchruns:run_detail", args=[cert.run.pk])).content.decode()
    rows = _budget_rows(page)
    # Truth from the reference data: u_ref = U/k and the quantisation's q/√12, in degrees.
    u_ref, u_q = REF.ref_uncertainty_deg / REF.ref_k, REF.resolution_deg / math.sqrt(12)
    assert rows["reference"][1] == "deg" and float(rows["reference"][0]) == pytest.approx(u_ref)
    assert rows["resolution"][1] == "deg" and float(rows["resolution"][0]) == pytest.approx(u_q)
    assert {unit for _u, unit in rows.values()} <= {"deg", "1", "s"}  # no deg² as u(xᵢ)
    # The variance inputs' own uncertainty in its labelled column: (a²)/√12 deg².
    var = re.findall(r"data-u-variance>([^<]*)<", page)
    with translation.override(lang):
        assert f"{sig(u_q**2 / math.sqrt(12))} deg²" in var
        assert f"{sig(u_ref)}°" in page
    assert "0.000000289" not in page
    # The PDF prints the same standard uncertainties.
    text = _pdf_text(cert)
    assert f"{fmt(u_ref)}°" in text and f"{fmt(u_q)}°" in text
    assert "u(vᵢ), deg²" in text


@pytest.mark.parametrize("lang", ["en", "ru"])
def test_the_run_page_shows_one_labelled_interval_and_the_sampling_one_as_such(client, lead, lang):
    _a, summary, budget = _budget(REF)
    cert = _certificate(summary, limit=1.0, rule=DecisionRule.GUARDED)
    result = cert.run.result
    client.cookies["django_language"] = lang
    client.force_login(lead)
    page = client.get(reverse("benchruns:run_detail", args=[cert.run.pk])).content.decode()
    figures = page.split("data-result", 1)[1].split("</div>\n\n", 1)[0]
    # In the result's figures: one interval, the budget's (what the certificate decides with).
    assert figures.count('class="value range"') == 1
    lo, hi = re.search(
        r'data-interval-low="([^"]+)" data-interval-high="([^"]+)"', figures
    ).groups()
    assert (float(lo), float(hi)) == pytest.approx(budget.interval)
    # The χ² interval appears once, in the budget's details, marked as the sampling term.
    assert page.count('data-interval="sampling"') == 1
    details = page.split('data-interval="sampling"', 1)[1][:600]
    lo2, hi2 = re.search(r'data-ci-low="([^"]+)" data-ci-high="([^"]+)"', details).groups()
    assert (float(lo2), float(hi2)) == pytest.approx(
        (result.sigma_ci_low_deg, result.sigma_ci_high_deg)
    )
    with translation.override(lang):
        from django.utils.translation import gettext

        # a template's {% translate %} msgid has its % doubled (makemessages' python-format)
        assert gettext("95 %% interval of σ, sampling only").replace("%%", "%") in details
