"""The mean's interval, the reference-noise treatment and each criterion's stated risk, seen in
Chromium (issue 18): the auditor on the certificate page, the QA lead on the run page, anyone
on ``/verify/`` in Russian. Truth: the decision and the analysis result the certificate froze,
formatted by :func:`dynerr_web.core.numbers.risk_percent`."""

from __future__ import annotations

import pytest

from dynerr_web.core import roles
from dynerr_web.core.numbers import risk_percent
from tests.browser.conftest import sign_in
from tests.web import factories as F
from tests.web.certification.test_stated_risks import STATED, _certificate

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]


def _risk_shown(page, name):
    cell = page.locator(f"[data-statement] [data-criterion-risk={name}] [data-risk]").first
    assert cell.is_visible()
    return cell.inner_text().strip()


def _check(page, cert, summary, sep):
    for c in cert.decision["criteria"]:
        p = c["risk_false_accept"] if c["risk_false_accept"] is not None else c["risk_false_reject"]
        assert _risk_shown(page, c["name"]) == risk_percent(p, decimal_separator=sep)
    lo, hi = summary["mean_ci95_deg"]
    iv = page.locator("[data-mean-low]").first
    assert iv.is_visible()
    assert float(iv.get_attribute("data-mean-low")) == pytest.approx(lo)
    assert float(iv.get_attribute("data-mean-high")) == pytest.approx(hi)
    assert page.locator('[data-reference-noise="stated"]').first.is_visible()
    total = risk_percent(cert.decision["risk_false_accept"], decimal_separator=sep)
    assert total in page.locator("[data-statement-sentence]").first.inner_text()


def test_the_pages_show_the_mean_interval_the_noise_and_each_risk(live_server, browser, lab_key):
    cert, summary = _certificate(STATED, limit=1.0, mean_limit=0.5)
    auditor = F.make_user(role=roles.AUDITOR, username="anna")
    lead = F.make_user(role=roles.QA_LEAD, username="lev")
    base = live_server.url
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))

    sign_in(page, base, auditor)
    page.goto(f"{base}/certificates/{cert.pk}/")
    _check(page, cert, summary, ".")
    page.click("header form[action$='/logout/'] button")
    page.wait_for_url(f"{base}/login/")

    sign_in(page, base, lead)
    page.goto(f"{base}/runs/{cert.run.pk}/")
    page.locator("[data-result]").wait_for()
    assert page.locator("[data-mean-low]").first.is_visible()
    assert page.locator(
        '[data-budget-reference-noise] [data-reference-noise="stated"]'
    ).is_visible()
    assert page.locator("[data-standing] [data-criterion-risk=mean]").first.is_visible()
    page.click("header form[action$='/logout/'] button")
    page.wait_for_url(f"{base}/login/")

    page.context.add_cookies([{"name": "django_language", "value": "ru", "url": base}])
    page.goto(f"{base}/verify/{cert.number}/")
    page.locator("[data-verify=valid]").wait_for()
    _check(page, cert, summary, ",")
    assert "риск ложного принятия" in page.locator("[data-statement]").first.inner_text()
    assert errors == []
