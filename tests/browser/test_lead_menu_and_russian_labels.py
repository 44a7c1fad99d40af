"""Issue 17 item 9, in the browser: the QA lead's menu offers Statistics and the Audit trail,
which open; in Russian the device-type filter names the standard types in Russian and a
non-conformance opened by hand says so in Russian (not "manual", not "Electronic
inclinometer")."""

from __future__ import annotations

import pytest

from dynerr_web.core import roles
from dynerr_web.core.audit import audit_context
from dynerr_web.insight.stats.services import nonconformance_open
from dynerr_web.registry.services import device_type_create
from tests.web import factories as F
from tests.web.certification.factories import make_done_run

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]


def _login(browser, base, user, lang):
    ctx = browser.new_context()
    ctx.add_cookies([{"name": "django_language", "value": lang, "url": base}])
    page = ctx.new_page()
    page.goto(f"{base}/login/")
    page.fill("#id_username", user.username)
    page.fill("#id_password", F.PASSWORD)
    page.click("button[type=submit]")
    page.wait_for_url(f"{base}/")
    return ctx, page


@pytest.mark.parametrize(
    ("lang", "stats", "audit"),
    [("en", "Statistics", "Audit trail"), ("ru", "Статистика", "Журнал аудита")],
)
def test_the_leads_menu_has_statistics_and_the_audit_trail(
    live_server, browser, lang, stats, audit
):
    lead = F.make_user(role=roles.QA_LEAD, username=f"lead-{lang}")
    ctx, page = _login(browser, live_server.url, lead, lang)
    nav = page.locator("nav.mainnav")
    for label, url in ((stats, "/stats/"), (audit, "/audit/")):
        link = nav.get_by_role("link", name=label, exact=True)
        assert link.get_attribute("href") == url
        with page.expect_navigation():
            link.click()
        assert page.url == live_server.url + url
        assert page.locator("h1").count() == 1
        nav = page.locator("nav.mainnav")
    operator = F.make_user(role=roles.QA_OPERATOR, username=f"op-{lang}")
    ctx.close()
    ctx, page = _login(browser, live_server.url, operator, lang)
    assert page.locator("nav.mainnav a[href='/stats/'], nav.mainnav a[href='/audit/']").count() == 0
    ctx.close()


def test_russian_device_types_and_a_manual_nonconformance(live_server, browser):
    lead = F.make_user(role=roles.QA_LEAD, username="lead-ru2")
    kind = device_type_create(
        code="inc-std", name="Electronic inclinometer", kind="inclinometer", quantity="roll"
    )
    model = F.make_device_model(device_type=kind)
    batch = F.make_batch(device_model=model, code="B-RU")
    run = make_done_run(device=F.make_device(device_model=model, batch=batch))
    with audit_context(actor=lead, reason="test"):
        nonconformance_open(
            batch=batch,
            rule="manual",
            first_run=run,
            points=[{"run_id": run.pk, "serial": run.device.serial, "sigma_deg": 0.3}],
            description="held",
            user=lead,
        )
    ctx, page = _login(browser, live_server.url, lead, "ru")
    page.goto(f"{live_server.url}/devices/")
    options = page.locator("#id_device_type option").all_inner_texts()
    assert "Электронный инклинометр" in options and "Electronic inclinometer" not in options
    page.goto(f"{live_server.url}/stats/nonconformances/")
    table = page.inner_text("main table")
    assert "открыто вручную" in table and "manual" not in table
    ctx.close()
