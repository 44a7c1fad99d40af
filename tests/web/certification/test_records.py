"""Accreditation items on the certificate (ISO/IEC 17025 §7.8): the signatory's function,
"End of certificate", the accreditation body/number/mark from settings, the signing-time
statement, and production's refusal to issue with the default SITE_URL."""

import io
import struct
import zlib

import pytest
from django.core.exceptions import ValidationError
from pypdf import PdfReader

from dynerr_web.certification import records
from dynerr_web.certification.models import Certificate
from tests.web import factories as F

from .factories import make_draft, make_issued

pytestmark = pytest.mark.django_db


def _reader(cert) -> PdfReader:
    with cert.pdf.open("rb") as fh:
        return PdfReader(io.BytesIO(fh.read()))


def _png(w: int, h: int) -> bytes:
    """A grey w×h 8-bit greyscale PNG written by hand (PNG spec chunks)."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data))
            + kind
            + data
            + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
        )

    raw = b"".join(b"\x00" + bytes([128]) * w for _ in range(h))
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0))
        + chunk(b"IDAT", zlib.compress(raw))
        + chunk(b"IEND", b"")
    )


def _text(cert) -> str:
    return " ".join(" ".join((p.extract_text() or "") for p in _reader(cert).pages).split())


def test_the_pdf_ends_with_end_of_certificate_in_both_languages():
    cert = make_issued()
    last = " ".join((_reader(cert).pages[-1].extract_text() or "").split())
    # truth: the phrase is the last paragraph of the last page (only the page footer follows)
    assert "Конец сертификата / End of certificate" in last
    tail = last.split("End of certificate", 1)[1]
    assert cert.number in tail or tail.strip() == "" or len(tail) < 80
    assert _text(cert).count("End of certificate") == 1


def test_the_signatory_function_chosen_at_signing_is_printed_and_frozen(lead):
    from dynerr_web.certification import services

    draft = make_draft()
    cert = services.certificate_sign(
        certificate=draft,
        signer=lead,
        password=F.PASSWORD,
        function="  Head of   the navigation laboratory ",
    )
    assert cert.figures["signatory"]["function"] == "Head of the navigation laboratory"
    assert "Head of the navigation laboratory" in _text(cert)


def test_without_a_chosen_function_the_lead_default_is_printed():
    cert = make_issued()
    assert cert.figures["signatory"]["function"] == records.DEFAULT_FUNCTION
    assert "Quality assurance lead" in _text(cert)


def test_no_accreditation_is_printed_when_the_settings_are_empty(settings):
    settings.LAB_ACCREDITATION_BODY = settings.LAB_ACCREDITATION_NUMBER = ""
    assert "Accreditation" not in _text(make_issued())


def test_the_accreditation_body_number_and_mark_are_printed(settings, tmp_path):
    mark = tmp_path / "mark.png"
    mark.write_bytes(_png(60, 30))
    settings.LAB_ACCREDITATION_BODY = "Rosaccreditation"
    settings.LAB_ACCREDITATION_NUMBER = "RA.RU.312345"
    settings.LAB_ACCREDITATION_MARK = str(mark)
    cert = make_issued()
    text = _text(cert)
    assert "Rosaccreditation" in text and "RA.RU.312345" in text
    # truth: the mark is drawn as an image XObject on the first page
    res = _reader(cert).pages[0]["/Resources"]
    xobjects = res.get("/XObject") or {}
    assert any(x.get_object().get("/Subtype") == "/Image" for x in xobjects.values())
    assert cert.figures["accreditation"] == {
        "body": "Rosaccreditation",
        "number": "RA.RU.312345",
        "mark": str(mark),
    }


def test_production_refuses_to_issue_with_the_default_site_url(settings, lead):
    settings.PROD = True
    settings.SITE_URL = settings.SITE_URL_DEFAULT
    draft = make_draft()
    with pytest.raises(ValidationError) as exc:
        from dynerr_web.certification import services

        services.certificate_sign(certificate=draft, signer=lead, password=F.PASSWORD)
    assert exc.value.code == "site_url_default"
    assert "SITE_URL" in exc.value.messages[0]
    draft.refresh_from_db()
    assert draft.state == Certificate.State.DRAFT and not draft.number


def test_development_issues_with_the_default_site_url(settings):
    settings.PROD = False
    settings.SITE_URL = settings.SITE_URL_DEFAULT
    cert = make_issued()
    assert cert.state == Certificate.State.ISSUED
    assert cert.verify_url().startswith("http://localhost:8000/")


def test_the_sign_page_tells_the_lead_why_production_refuses(client, settings, lead):
    from django.urls import reverse

    settings.PROD = True
    settings.SITE_URL = settings.SITE_URL_DEFAULT
    draft = make_draft()
    client.force_login(lead)
    resp = client.post(
        reverse("certificates:sign", args=[draft.pk]),
        {"password": F.PASSWORD, "confirm": "on"},
        follow=True,
    )
    assert "SITE_URL" in resp.content.decode()
    draft.refresh_from_db()
    assert draft.state == Certificate.State.DRAFT


def test_the_api_takes_the_signatory_function(lead):
    from rest_framework.test import APIClient

    draft = make_draft()
    api = APIClient()
    api.force_authenticate(lead)
    resp = api.post(
        f"/api/v1/certificates/{draft.pk}/sign/",
        {"password": F.PASSWORD, "function": "Technical manager"},
        format="json",
    )
    assert resp.status_code == 200, resp.content
    cert = Certificate.objects.get(pk=draft.pk)
    assert cert.figures["signatory"]["function"] == "Technical manager"


def test_the_sign_form_takes_the_signatory_function(client, lead):
    from django.urls import reverse

    draft = make_draft()
    client.force_login(lead)
    resp = client.post(
        reverse("certificates:sign", args=[draft.pk]),
        {"password": F.PASSWORD, "confirm": "on", "function": "Deputy head, navigation laboratory"},
    )
    assert resp.status_code == 302
    cert = Certificate.objects.get(pk=draft.pk)
    assert cert.state == Certificate.State.ISSUED
    assert "Deputy head, navigation laboratory" in _text(cert)
