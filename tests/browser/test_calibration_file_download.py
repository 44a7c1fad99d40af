"""The calibration certificate file of a reference standard is downloadable from the
standard's page, byte for byte (issue 17 item 3), in English and in Russian, by a manager (who
reads standards but not raw logs) and a QA lead; a file whose bytes changed is refused (409)."""

from __future__ import annotations

import datetime as dt
import hashlib

import pytest
from django.core.files.uploadedfile import SimpleUploadedFile
from django.utils import timezone

from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from dynerr_web.lab.standards import services
from tests.web import factories as F

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]

PDF = b"%PDF-1.4\n% a scanned calibration certificate (test)\n1 0 obj <<>> endobj\n%%EOF\n"


def _standard(lead):
    today = timezone.localdate()
    standard = services.standard_create(
        code="enc-c", name="optical encoder", serial="E-78", bench=F.make_bench(), user=lead
    )
    services.standard_calibration_record(
        standard=standard,
        user=lead,
        calibrated_on=today - dt.timedelta(days=100),
        due_on=today + dt.timedelta(days=265),
        certificate_number="VN-2",
        issuer="VNIIM",
        uncertainty_deg=0.01,
        file=SimpleUploadedFile("VN-2.pdf", PDF, content_type="application/pdf"),
    )
    return standard


def _login(browser, base, user, lang):
    ctx = browser.new_context(accept_downloads=True)
    ctx.add_cookies([{"name": "django_language", "value": lang, "url": base}])
    page = ctx.new_page()
    page.goto(f"{base}/login/")
    page.fill("#id_username", user.username)
    page.fill("#id_password", F.PASSWORD)
    page.click("button[type=submit]")
    page.wait_for_url(f"{base}/")
    return ctx, page


@pytest.mark.parametrize(("role", "lang"), [(roles.MANAGER, "en"), (roles.QA_LEAD, "ru")])
def test_the_calibration_certificate_downloads_byte_for_byte(
    live_server, browser, media_root, role, lang
):
    lead = F.make_user(role=roles.QA_LEAD, username="lead-c")
    standard = _standard(lead)
    user = lead if role == roles.QA_LEAD else F.make_user(role=role, username=f"u-{role}")
    ctx, page = _login(browser, live_server.url, user, lang)
    page.goto(f"{live_server.url}/standards/{standard.pk}/")
    link = page.locator("[data-table=calibrations] a[data-action=calibration-file]")
    assert link.inner_text() == "VN-2.pdf"
    with page.expect_download() as info:
        link.click()
    download = info.value
    assert download.suggested_filename == "VN-2.pdf"
    with open(download.path(), "rb") as fh:
        assert hashlib.sha256(fh.read()).hexdigest() == hashlib.sha256(PDF).hexdigest()
    assert AuditEntry.objects.filter(
        model="standards.standardcalibration", changes__event="download", actor=user
    ).exists()
    ctx.close()


def test_a_changed_calibration_file_is_refused(live_server, browser, media_root):
    lead = F.make_user(role=roles.QA_LEAD, username="lead-d")
    cal = _standard(lead).calibrations.get()
    with open(cal.file.path, "wb") as fh:  # the bytes changed behind the app's back
        fh.write(PDF.replace(b"test", b"TEST"))
    ctx, page = _login(browser, live_server.url, lead, "en")
    resp = page.request.get(f"{live_server.url}/standards/calibrations/{cal.pk}/file")
    assert resp.status == 409 and "calibration_file_hash_mismatch" in resp.text()
    ctx.close()
