"""The certificate in a real browser (Debian's Chromium through Playwright).

A QA operator's draft waits for review; the QA lead logs in, reviews it and signs with their
password; the auditor logs in, downloads the PDF (byte for byte the one issued, signature
valid), opens the public verification page from the certificate and checks the downloaded PDF
there. The server thread and the test never touch the in-memory database at the same time:
the test prepares before the browser starts and reads after each page has settled.
"""

from __future__ import annotations

import hashlib

import pytest

from dynerr_web.certification import signing
from dynerr_web.certification.models import Certificate
from dynerr_web.core import roles
from tests.browser.conftest import sign_in
from tests.web import factories as F
from tests.web.certification.factories import make_draft

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]


def test_the_lead_signs_and_the_auditor_downloads_and_verifies(
    live_server, browser, lab_key, tmp_path, settings
):
    settings.SITE_URL = live_server.url
    operator = F.make_user(
        role=roles.QA_OPERATOR, username="olga", first_name="Olga", last_name="Petrova"
    )
    lead = F.make_user(role=roles.QA_LEAD, username="lev", first_name="Lev", last_name="Smirnov")
    auditor = F.make_user(role=roles.AUDITOR, username="anna")
    draft = make_draft(operator=operator)
    base = live_server.url

    page = browser.new_page(viewport={"width": 1280, "height": 900}, accept_downloads=True)
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))

    # The QA lead reviews the draft and signs it by re-entering the password.
    sign_in(page, base, lead)
    page.goto(f"{base}/certificates/{draft.pk}/")
    assert page.locator('[data-condition][data-ok="false"]').count() == 0
    page.fill("[data-form=sign] #id_password", F.PASSWORD)
    page.check("[data-form=sign] #id_confirm")
    page.click("[data-form=sign] button[type=submit]")
    page.locator("h1[data-number^='DE-']").wait_for()
    number = page.locator("h1[data-number]").get_attribute("data-number")
    assert "Lev Smirnov" in page.locator("[data-signed-by]").inner_text()
    page.click("header form[action$='/logout/'] button")
    page.wait_for_url(f"{base}/login/")

    cert = Certificate.objects.get(pk=draft.pk)
    assert (cert.number, cert.state, cert.signed_by_id) == (number, "issued", lead.pk)

    # The auditor finds it in the list, downloads the PDF and opens the verification page.
    sign_in(page, base, auditor)
    page.goto(f"{base}/certificates/")
    page.click(f"[data-number='{number}'] a")
    page.locator("[data-integrity=ok]").wait_for()
    with page.expect_download() as dl:
        page.click("[data-action=download-pdf]")
    saved = tmp_path / "downloaded.pdf"
    dl.value.save_as(saved)
    assert dl.value.suggested_filename == f"{number}.pdf"
    data = saved.read_bytes()
    assert hashlib.sha256(data).hexdigest() == cert.pdf_sha256
    assert signing.verify_pdf(data).ok

    page.click("[data-action=verify-page]")
    page.locator("[data-verify=valid]").wait_for()
    assert cert.pdf_sha256 in page.locator("[data-pdf-sha256]").inner_text()
    page.set_input_files("[data-form=verify-upload] input[type=file]", str(saved))
    page.click("[data-form=verify-upload] button[type=submit]")
    page.locator("[data-check=genuine]").wait_for()
    assert page.locator('[data-signature-ok="true"]').count() == 1
    assert not errors, errors
