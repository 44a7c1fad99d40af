"""The PAdES signature validates against the lab's certificate and fails after one changed
byte, another key, or appended content."""

import io

import pytest
from django.core.management import call_command
from pyhanko.sign.fields import SigSeedSubFilter
from pypdf import PdfReader

from dynerr_web.certification import signing

from .factories import make_issued, make_key

pytestmark = pytest.mark.django_db


def _data(cert) -> bytes:
    with cert.pdf.open("rb") as fh:
        return fh.read()


def test_the_issued_pdf_is_signed_with_the_labs_key_and_validates():
    data = _data(make_issued())
    check = signing.verify_pdf(data)
    assert check.ok and check.intact and check.valid and check.trusted
    assert check.covers_whole_file
    assert "dynerr test laboratory" in check.signer
    sig = PdfReader(io.BytesIO(data)).trailer["/Root"]["/AcroForm"]["/Fields"][0].get_object()
    assert sig["/V"]["/SubFilter"] == SigSeedSubFilter.PADES.value  # /ETSI.CAdES.detached


def test_one_changed_byte_breaks_the_signature():
    data = bytearray(_data(make_issued()))
    at = data.index(b"dynerr", 200)  # inside the signed revision (document info or content)
    data[at] ^= 0x01
    check = signing.verify_pdf(bytes(data))
    assert not check.ok
    assert not check.intact or not check.present


def test_a_pdf_signed_with_another_key_is_not_trusted(settings, tmp_path):
    lab_key = settings.CERT_SIGNING_P12
    settings.CERT_SIGNING_P12 = str(make_key(tmp_path))  # a stranger's self-signed key
    forged = signing.sign_pdf(_unsigned(), reason="forged")
    settings.CERT_SIGNING_P12 = lab_key
    check = signing.verify_pdf(forged)
    assert check.present and check.intact and check.valid
    assert not check.trusted and not check.ok
    assert "not signed with the laboratory's key" in check.message


def test_content_appended_after_signing_is_detected():
    data = _data(make_issued()) + b"\n% appended after signing\n"
    check = signing.verify_pdf(data)
    assert not check.ok


def test_an_unsigned_or_broken_file_is_reported_not_raised():
    assert signing.verify_pdf(b"%PDF-1.4\nnot really\n%%EOF").present is False
    assert "no signature" in signing.verify_pdf(_unsigned()).message


def _unsigned() -> bytes:
    from reportlab.pdfgen import canvas

    buf = io.BytesIO()
    c = canvas.Canvas(buf)
    c.drawString(100, 700, "no signature here")
    c.save()
    return buf.getvalue()


def test_make_signing_key_creates_a_key_once(settings, tmp_path):
    settings.CERT_SIGNING_P12 = str(tmp_path / "k" / "lab.p12")
    out = io.StringIO()
    call_command("make_signing_key", stdout=out)
    assert "wrote a self-signed signing key" in out.getvalue()
    first = signing.lab_certificate_sha256()
    call_command("make_signing_key", stdout=io.StringIO())
    assert signing.lab_certificate_sha256() == first
    call_command("make_signing_key", "--force", stdout=io.StringIO())
    assert signing.lab_certificate_sha256() != first
