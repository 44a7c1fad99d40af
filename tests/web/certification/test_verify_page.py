"""The public page /verify/<number>/: valid or revoked, device and result, PDF hash; an
uploaded PDF is checked against the one issued and its signature validated."""

import re

import pytest
from django.core.files.uploadedfile import SimpleUploadedFile
from django.urls import reverse

from dynerr_web.certification import services
from tests.web import factories as F

from .factories import make_draft, make_issued

pytestmark = pytest.mark.django_db


def _url(cert):
    return reverse("certificates:verify", args=[cert.number])


def _pdf_bytes(cert) -> bytes:
    with cert.pdf.open("rb") as fh:
        return fh.read()


def _upload(client, cert, data: bytes):
    return client.post(_url(cert), {"pdf": SimpleUploadedFile("mine.pdf", data, "application/pdf")})


def test_anyone_sees_that_a_certificate_is_valid_without_logging_in(client):
    cert = make_issued()
    resp = client.get(_url(cert))
    page = resp.content.decode()
    assert resp.status_code == 200
    assert 'data-verify="valid"' in page
    assert cert.run.device.serial in page and cert.pdf_sha256 in page
    assert 'data-verdict="pass"' in page


def test_a_revoked_certificate_says_so_and_names_its_replacement(client, lead):
    old = make_issued()
    _revoked, draft = services.certificate_revoke(
        certificate=old,
        actor=lead,
        password=F.PASSWORD,
        reason="wrong model",
        prepare_replacement=True,
    )
    new = services.certificate_sign(
        certificate=draft, signer=F.make_user(role="qa_lead"), password=F.PASSWORD
    )
    page = client.get(_url(old)).content.decode()
    assert 'data-verify="revoked"' in page
    assert "wrong model" not in page  # the reason is internal free text, not for the public
    assert "data-revoked" in page and 'data-state="revoked"' in page
    assert f'data-superseded-by="{new.number}"' in page


def test_an_unknown_number_or_a_draft_is_not_found(client):
    make_draft()
    resp = client.get(reverse("certificates:verify", args=["DE-2026-999999"]))
    assert resp.status_code == 404 and 'data-verify="unknown"' in resp.content.decode()


def test_the_pdf_as_issued_matches_and_its_signature_holds(client):
    cert = make_issued()
    page = _upload(client, cert, _pdf_bytes(cert)).content.decode()
    assert 'data-check="genuine"' in page
    assert 'data-hash-match="true"' in page and 'data-signature-ok="true"' in page


def test_a_pdf_with_one_changed_byte_neither_matches_nor_holds(client):
    cert = make_issued()
    data = bytearray(_pdf_bytes(cert))
    data[data.index(b"dynerr", 200)] ^= 0x01
    page = _upload(client, cert, bytes(data)).content.decode()
    assert 'data-check="not-genuine"' in page
    assert 'data-hash-match="false"' in page and 'data-signature-ok="false"' in page


def test_another_certificates_pdf_is_named(client, lead):
    a = make_issued(lead=lead)
    b = make_issued(lead=lead)
    page = _upload(client, a, _pdf_bytes(b)).content.decode()
    assert f"The file is certificate {b.number}, not this one." in page
    assert 'data-signature-ok="true"' in page  # genuine, but another certificate


def test_the_lookup_form_leads_to_the_page(client):
    cert = make_issued()
    resp = client.get(reverse("certificates:verify_lookup"), {"number": cert.number})
    assert resp.status_code == 302 and resp["Location"] == _url(cert)
    bad = client.get(reverse("certificates:verify_lookup"), {"number": "12345"})
    assert bad.status_code == 200 and "DE-YYYY-NNNNNN" in bad.content.decode()


def test_the_page_is_throttled_per_address(client, settings):
    settings.REST_FRAMEWORK = {
        **settings.REST_FRAMEWORK,
        "DEFAULT_THROTTLE_RATES": {"verify": "3/minute"},
    }
    cert = make_issued()
    codes = [client.get(_url(cert)).status_code for _ in range(4)]
    assert codes == [200, 200, 200, 429]
    assert int(client.get(_url(cert))["Retry-After"]) > 0
    # A forged X-Forwarded-For does not reset the count (no proxies are configured).
    assert client.get(_url(cert), HTTP_X_FORWARDED_FOR="203.0.113.9").status_code == 429


def test_the_page_shows_number_state_dates_laboratory_and_item(client, settings):
    settings.LAB_NAME = "Quay Metrology Lab"
    cert = make_issued()
    page = client.get(_url(cert)).content.decode()
    assert f"<td data-number>{cert.number}</td>" in page
    assert 'data-state="issued"' in page
    assert f"<td data-issued>{cert.issued_at:%Y-%m-%d}</td>" in page
    assert "<td data-lab>Quay Metrology Lab</td>" in page
    assert cert.run.device.serial in page


@pytest.mark.parametrize("damage", ["cms-head", "cms-middle"])
def test_a_damaged_signature_is_worded_for_the_public(client, damage):
    cert = make_issued()
    data = _pdf_bytes(cert)
    s = re.search(rb"/Contents\s*<([0-9a-fA-F]+)>", data).start(1)
    # Overwrite part of the signature's CMS blob (same length: the PDF still parses).
    at, n = (s, 40) if damage == "cms-head" else (s + 400, 200)
    data = data[:at] + b"0" * n + data[at + n :]
    resp = _upload(client, cert, data)
    page = resp.content.decode()
    assert resp.status_code == 200
    assert 'data-signature-ok="false"' in page
    assert "the signature is damaged and cannot be validated." in page
    assert not re.search(r"\w+Error\b|Traceback|asn1crypto|bytes requested", page)


def test_a_file_that_is_no_pdf_is_worded_for_the_public(client):
    cert = make_issued()
    page = _upload(client, cert, b"%PDF-1.7\n" + b"garbage " * 100).content.decode()
    assert not re.search(r"\w+Error\b|Traceback", page)
    assert 'data-signature-ok="false"' in page
