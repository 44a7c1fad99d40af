"""Issue 11: the journeys that were dead ends, walked in Debian's Chromium through Playwright.

1. A visitor switches to Russian on the login page (before logging in) and then logs in.
2. A lab with one QA lead and one operator revokes a certificate for a wrong firmware and
   replaces it: the operator prepares the replacement with the corrected firmware, the lead
   signs it from the start page's queue.
3. An operator uploads the real Palmer two-clock pair (1 Hz reference) as a bench run: the
   form refuses it before Confirm and sends the operator to the sea-trial form.

The server thread and the test never touch the database at the same time: the test prepares
before each page is opened and reads after the page has settled. Screenshots go to the test's
temporary folder (``DYNERR_SCREENSHOTS=folder`` keeps them elsewhere).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from analysis.prepare import load_pair
from dynerr_web.certification.models import Certificate
from dynerr_web.core import roles
from dynerr_web.registry.models import Device
from tests.web import factories as F
from tests.web.certification.factories import make_issued

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]

GYRO = "openrvdas-nbp1406/NBP1406_gyr1-2014-08-01.log"
SEAPATH = "openrvdas-nbp1406/NBP1406_s330-2014-08-01.log"


@pytest.fixture
def shots(tmp_path) -> Path:
    folder = Path(os.environ.get("DYNERR_SCREENSHOTS") or tmp_path)
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def _page(browser):
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    return page, errors


def _login(page, base, user):
    page.goto(f"{base}/login/")
    page.fill("#id_username", user.username)
    page.fill("#id_password", F.PASSWORD)
    page.click("main button[type=submit]")
    page.wait_for_url(f"{base}/")


def _logout(page, base):
    page.click("header form[action$='/logout/'] button")
    page.wait_for_url(re.compile(r"/login/"))


def test_a_visitor_switches_to_russian_on_the_login_page(live_server, browser, shots):
    user = F.make_user(role=roles.QA_OPERATOR, username="olga")
    base = live_server.url
    page, errors = _page(browser)
    page.goto(f"{base}/login/")
    assert page.get_attribute("html", "lang") == "en"
    with page.expect_navigation():
        page.select_option("header select[name=language]", "ru")
    page.wait_for_load_state()
    # Still the login page, now in Russian; not a login form asking to log in to set_language.
    assert page.url.startswith(f"{base}/login/")
    assert page.get_attribute("html", "lang") == "ru"
    assert page.locator("main h1").inner_text() == "Вход"  # "Log in" in the Russian catalogue
    page.screenshot(path=str(shots / "login-ru.png"))
    page.fill("#id_username", user.username)
    page.fill("#id_password", F.PASSWORD)
    page.click("main button[type=submit]")
    page.wait_for_url(f"{base}/")
    assert page.get_attribute("html", "lang") == "ru"
    assert page.locator("#id_username").count() == 0  # logged in, not the login form again
    # The public verification page offers the switch too, and it works there.
    _logout(page, base)
    page.goto(f"{base}/verify/")
    with page.expect_navigation():
        page.select_option("header select[name=language]", "en")
    assert page.url.endswith("/verify/") and page.get_attribute("html", "lang") == "en"
    assert errors == []


def test_one_lead_and_one_operator_revoke_and_replace(
    live_server, browser, lab_key, shots, settings
):
    settings.SITE_URL = live_server.url
    lead = F.make_user(role=roles.QA_LEAD, username="lev", first_name="Lev", last_name="Smirnov")
    operator = F.make_user(
        role=roles.QA_OPERATOR, username="olga", first_name="Olga", last_name="Petrova"
    )
    cert = make_issued(lead=lead, operator=operator)
    device_id = cert.run.device_id
    Device.objects.filter(pk=device_id).update(firmware="1.0")
    base = live_server.url
    page, errors = _page(browser)

    # The only QA lead revokes it for a wrong firmware, without preparing the replacement.
    _login(page, base, lead)
    page.goto(f"{base}/certificates/{cert.pk}/")
    page.click("text=Revoke this certificate")
    page.fill("[data-form=revoke] #id_reason", "wrong firmware: 1.0 printed, 2.1 installed")
    page.fill("[data-form=revoke] #id_password", F.PASSWORD)
    assert not page.is_checked("[data-form=revoke] #id_prepare_replacement")
    page.click("[data-form=revoke] button[type=submit]")
    page.locator("[data-revoked]").wait_for()
    assert "A QA operator now prepares the replacement" in page.locator(".messages").inner_text()
    assert page.locator("[data-action=download-pdf]").get_attribute("class") == "button"
    page.screenshot(path=str(shots / "revoked-lead.png"), full_page=True)
    _logout(page, base)

    # The registry gets the right firmware (the device edit page of the registry work).
    Device.objects.filter(pk=device_id).update(firmware="2.1")

    # The operator prepares the replacement from the revoked certificate's page.
    _login(page, base, operator)
    page.goto(f"{base}/certificates/{cert.pk}/")
    assert page.locator("[data-action=edit-device]").count() == 1
    page.click("[data-action=prepare-replacement]")
    page.wait_for_url(re.compile(r"/certificates/prepare/\d+/\?supersedes="))
    assert page.locator("#id_supersedes").input_value() == str(cert.pk)
    assert "firmware 2.1" in page.locator("[data-device-data]").inner_text()
    page.click("[data-form=prepare] button[type=submit]")
    page.wait_for_url(re.compile(r"/certificates/\d+/$"))
    page.locator("[data-supersedes]").wait_for()
    _logout(page, base)
    draft = Certificate.objects.get(supersedes=cert)
    assert draft.prepared_by_id == operator.pk
    assert draft.figures["device"]["firmware"] == "2.1"

    # The lead finds it in the start page's queue and signs it.
    _login(page, base, lead)
    row = page.locator(f"[data-queue] [data-draft='{draft.pk}']")
    assert row.count() == 1
    page.screenshot(path=str(shots / "queue-lead.png"), full_page=True)
    row.locator("text=Review and sign").click()
    page.wait_for_url(f"{base}/certificates/{draft.pk}/")
    page.fill("[data-form=sign] #id_password", F.PASSWORD)
    page.check("[data-form=sign] #id_confirm")
    page.click("[data-form=sign] button[type=submit]")
    page.locator("h1[data-number^='DE-']").wait_for()
    assert cert.number in page.locator("[data-supersedes]").inner_text()
    page.screenshot(path=str(shots / "replacement-issued.png"), full_page=True)
    draft.refresh_from_db()
    assert draft.state == Certificate.State.ISSUED and draft.signed_by_id == lead.pk
    assert errors == []


def test_the_palmer_pair_is_sent_to_the_sea_trial_form(
    live_server, browser, real_data, shots, media_root
):
    operator = F.make_user(role=roles.QA_OPERATOR, username="olga")
    gyro = F.make_device(
        device_model=F.make_device_model(kind="gyrocompass", name="G1"), serial="GYR1"
    )
    bench = F.make_bench(axis="yaw", code="YAW-1")
    profile = F.make_profile(axis="yaw", band=(0.05, 0.6))
    base = live_server.url
    page, errors = _page(browser)
    _login(page, base, operator)
    page.goto(f"{base}/runs/new/")
    page.select_option("#id_device", str(gyro.pk))
    page.select_option("#id_bench", str(bench.pk))
    page.select_option("#id_profile", str(profile.pk))
    page.set_input_files("#id_log", str(real_data / GYRO))
    page.locator('[data-preview-file="NBP1406_gyr1-2014-08-01.log"]').wait_for()
    page.set_input_files("#id_bench_log", str(real_data / SEAPATH))
    # The check runs again when the bench log is chosen: wait for the pair's refusal, not for
    # the one the device log alone may have had a moment before.
    refused = page.locator("[data-check-result=refused]", has_text="cannot show the motion band")
    refused.wait_for()
    text = refused.inner_text()
    assert "cannot show the motion band up to 0.6 Hz" in text
    assert page.is_disabled("[data-confirm]")
    page.screenshot(path=str(shots / "palmer-refused.png"), full_page=True)
    page.click("[data-action=sea-trial]")
    page.wait_for_url(re.compile(r"/sea-trials/new/\?"))
    assert page.locator("[data-from-bench]").is_visible()
    assert page.locator("#id_device").input_value() == str(gyro.pk)
    page.screenshot(path=str(shots / "palmer-sea-trial-form.png"), full_page=True)
    assert errors == []


def test_the_sea_trial_page_shows_latency_and_method(
    live_server, browser, real_data, shots, media_root
):
    import datetime as dt

    from dynerr_web.testing.seatrials import services as trial_services

    auditor = F.make_user(role=roles.AUDITOR, username="anna")
    model = F.make_device_model(kind="gyrocompass", name="G1")
    trial = trial_services.sea_trial_create(
        name="NBP1406 gyro vs Seapath",
        device_model=model,
        vessel="RVIB N.B. Palmer",
        axis="yaw",
        reference_instrument="Kongsberg Seapath 330",
        trial_date=dt.date(2014, 8, 1),
        reference_log=F.uploaded("s330.log", (real_data / SEAPATH).read_bytes()),
        device_log=F.uploaded("gyr1.log", (real_data / GYRO).read_bytes()),
        user=auditor,
    )
    trial_services.sea_trial_analyse(reference_id=trial.pk)
    base = live_server.url
    page, errors = _page(browser)
    _login(page, base, auditor)
    page.goto(f"{base}/sea-trials/{trial.pk}/")
    latency = page.locator("[data-latency]")
    # truth: the pair's latency by the CLI (issue 11): 1.06 s from the sample-grid peak,
    # 1.04 s from the band-limited (sinc-interpolated) peak of issue 18 — about 1.05 s
    text = latency.inner_text()
    assert text.startswith("latency of the device\n")
    value = float(re.search(r"\n([0-9.]+)\s*s", text).group(1))
    assert 1.0 <= value <= 1.1, text
    # One number, one value: the page shows the stored latency to its 3 figures, and the
    # stored one is the analysis's own on the same two logs (analysis.prepare.align).
    stored = float(latency.get_attribute("data-latency"))
    assert value == float(f"{stored:.3g}"), (value, stored)
    pair = load_pair(real_data / GYRO, real_data / SEAPATH)
    assert stored == pytest.approx(pair.latency_s, abs=1e-9)
    card = page.locator("[data-method-card]").inner_text()
    assert "blackman-tukey" in card and "Hz" in card and "ν =" in card
    assert page.locator("[data-profile-heading]").count() == 0
    assert "0.00 – 0.00" not in page.locator("main").inner_text()
    page.screenshot(path=str(shots / "sea-trial.png"), full_page=True)
    assert errors == []
