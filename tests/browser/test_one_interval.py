"""One labelled 95 % interval of σ (issue 17 item 5): on the certificate page, the public
verification page and in the PDF it is the uncertainty budget's, σ ± U with U = k·u_c from the
budget's own rows, in English and in Russian; the χ² interval appears only as "sampling
only" when there is no budget."""

from __future__ import annotations

import io
import re

import pytest
from pypdf import PdfReader

from analysis.uncertainty import ReferenceData
from dynerr_web.certification.models import DecisionRule
from dynerr_web.core import roles
from dynerr_web.core.templatetags.dynerr_ui import sig
from tests.web import factories as F
from tests.web.certification.factories import make_issued
from tests.web.certification.test_budget import _budget, _certificate

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]


def _expected(budget, sigma):
    # Truth: the analysis library's budget, computed in the test on the run's σ and ν (not
    # the figure the page prints); it holds σ̂ + s and is about U wide on each side.
    lo, hi = budget.interval
    assert lo < sigma + budget.shift < hi
    assert (hi - lo) / 2 == pytest.approx(budget.U, rel=0.05)
    return lo, hi


def _numbers(text: str) -> list[float]:
    return [float(x.replace(",", ".")) for x in re.findall(r"-?\d+[.,]\d+", text)]


@pytest.mark.parametrize("lang", ["en", "ru"])
def test_the_certificate_shows_the_budget_interval_once(live_server, browser, lab_key, lang):
    a, summary, budget = _budget(
        ReferenceData(ref_uncertainty_deg=0.01, ref_k=2, scale_error=0.01, timing_s=0.02)
    )
    sigma = a["result"]["sigma_deg"]
    cert = _certificate(summary, limit=1.2 * sigma, rule=DecisionRule.GUARDED)
    lo, hi = _expected(budget, sigma)
    chi = (cert.run.result.sigma_ci_low_deg, cert.run.result.sigma_ci_high_deg)
    assert abs(chi[0] - lo) > 1e-3  # the two intervals differ, so the check can fail
    manager = F.make_user(role=roles.MANAGER, username="m-int")
    ctx = browser.new_context()
    ctx.add_cookies([{"name": "django_language", "value": lang, "url": live_server.url}])
    page = ctx.new_page()
    page.goto(f"{live_server.url}/login/")
    page.fill("#id_username", manager.username)
    page.fill("#id_password", F.PASSWORD)
    page.click("button[type=submit]")
    page.wait_for_url(f"{live_server.url}/")
    for url in (f"/certificates/{cert.pk}/", f"/verify/{cert.number}/"):
        page.goto(live_server.url + url)
        shown = page.locator("[data-interval]")
        assert shown.count() == 1, url
        assert shown.get_attribute("data-interval") == "budget"
        got = _numbers(shown.inner_text())[:2]
        assert got == [float(sig(lo).replace(",", ".")), float(sig(hi).replace(",", "."))], url
    pdf = page.request.get(f"{live_server.url}/certificates/{cert.pk}/pdf").body()
    text = " ".join(p.extract_text() for p in PdfReader(io.BytesIO(pdf)).pages)
    text = " ".join(text.split())
    m = re.search(r"95 % interval of σ \(uncertainty budget\) \[([\d.]+)°, ([\d.]+)°\]", text)
    assert m, text[:2000]
    assert float(m.group(1)) == pytest.approx(lo, abs=6e-4)
    assert float(m.group(2)) == pytest.approx(hi, abs=6e-4)
    assert "sampling only" not in text.split("Results", 1)[1].split("СКО по времени")[0]
    ctx.close()


def test_without_a_budget_the_one_interval_says_sampling_only(live_server, browser, lab_key):
    cert = make_issued(sigma_limit_deg=1.0, decision_rule=DecisionRule.GUARDED)
    r = cert.run.result
    manager = F.make_user(role=roles.MANAGER, username="m-int2")
    page = browser.new_page()
    page.goto(f"{live_server.url}/login/")
    page.fill("#id_username", manager.username)
    page.fill("#id_password", F.PASSWORD)
    page.click("button[type=submit]")
    page.wait_for_url(f"{live_server.url}/")
    page.goto(f"{live_server.url}/certificates/{cert.pk}/")
    shown = page.locator("[data-interval]")
    assert shown.count() == 1 and shown.get_attribute("data-interval") == "sampling"
    assert "sampling" in shown.inner_text()
    assert _numbers(shown.inner_text())[:2] == [
        float(sig(r.sigma_ci_low_deg)),
        float(sig(r.sigma_ci_high_deg)),
    ]
