"""With CERT_TSA_URL, signatures carry an RFC 3161 token of a real (local) time-stamping
authority (PAdES B-T); without it they stay B-B and the certificate says the signing time is
the signer's claim."""

import base64
import datetime as dt
import io

import pytest
from asn1crypto import cms, tsp
from django.core.exceptions import ImproperlyConfigured
from pyhanko.pdf_utils.reader import PdfFileReader
from pypdf import PdfReader

from dynerr_web.certification import signing

from .factories import make_issued
from .tsa import TSA_NAME, start_tsa

pytestmark = pytest.mark.django_db


@pytest.fixture(scope="module")
def tsa(tmp_path_factory):
    server = start_tsa(tmp_path_factory.mktemp("tsa"))
    yield server
    server.stop()


@pytest.fixture
def with_tsa(settings, tsa):
    settings.CERT_TSA_URL = tsa.url
    settings.CERT_TSA_TRUST_ROOTS = str(tsa.root_pem)
    return tsa


def _data(cert) -> bytes:
    with cert.pdf.open("rb") as fh:
        return fh.read()


def _text(data: bytes) -> str:
    return " ".join((p.extract_text() or "") for p in PdfReader(io.BytesIO(data)).pages)


def _token_time(data: bytes) -> dt.datetime:
    """genTime read straight from the CMS unsigned attribute (independent of verify_pdf)."""
    sig = PdfFileReader(io.BytesIO(data), strict=False).embedded_signatures[0]
    si = sig.signed_data["signer_infos"][0]
    attr = next(a for a in si["unsigned_attrs"] if a["type"].native == "signature_time_stamp_token")
    token: cms.ContentInfo = attr["values"][0]
    info = token["content"]["encap_content_info"]["content"].parsed
    assert isinstance(info, tsp.TSTInfo)
    return info["gen_time"].native


def test_a_configured_tsa_time_stamps_the_signature_b_t(with_tsa):
    before = dt.datetime.now(dt.UTC)
    n0 = len(with_tsa.requests)
    data = _data(make_issued())
    after = dt.datetime.now(dt.UTC)
    assert len(with_tsa.requests) > n0  # real HTTP requests reached the server
    check = signing.verify_pdf(data)
    assert check.ok, check.message
    assert check.level in {"B-T", "B-LT"}
    assert check.timestamp_ok and check.timestamp_trusted
    assert TSA_NAME in check.timestamp_authority
    # truth: the token's genTime as parsed from the CMS; both lie within the signing call
    gen = _token_time(data)
    assert before - dt.timedelta(seconds=2) <= gen <= after + dt.timedelta(seconds=2)
    assert abs(dt.datetime.fromisoformat(check.timestamp) - gen) < dt.timedelta(seconds=1)


def test_a_self_signed_lab_key_has_no_revocation_info_so_the_level_is_b_t(with_tsa):
    # truth: the demo key's chain publishes no CRL or OCSP, so nothing can make it B-LT
    assert signing.verify_pdf(_data(make_issued())).level == "B-T"


def test_a_tsa_outside_the_trust_roots_is_reported_untrusted(with_tsa, settings, tmp_path):
    data = _data(make_issued())
    settings.CERT_TSA_TRUST_ROOTS = ""  # the system store does not hold the test root
    check = signing.verify_pdf(data)
    assert check.ok and check.timestamp_ok and not check.timestamp_trusted


def test_tsa_credentials_go_as_http_basic_auth(settings, tmp_path):
    expected = "Basic " + base64.b64encode(b"lab:s3cret").decode()
    server = start_tsa(tmp_path, require_auth=expected)
    try:
        settings.CERT_TSA_URL = server.url
        settings.CERT_TSA_TRUST_ROOTS = str(server.root_pem)
        settings.CERT_TSA_USERNAME, settings.CERT_TSA_PASSWORD = "lab", "s3cret"
        assert signing.verify_pdf(_data(make_issued())).timestamp_ok
        assert server.requests[-1][1] == expected
    finally:
        server.stop()


def test_an_unreachable_tsa_refuses_to_sign_rather_than_sign_weaker(settings):
    from tests.web import factories as F

    from .factories import make_draft

    settings.CERT_TSA_URL = "http://127.0.0.1:9/tsa"  # the discard port: nothing answers
    draft = make_draft()
    with pytest.raises(ImproperlyConfigured, match="time-stamping authority"):
        make_issued(draft=draft, lead=F.make_user(role="qa_lead"))
    draft.refresh_from_db()
    assert draft.state == draft.State.DRAFT and not draft.number


def test_without_a_tsa_the_signature_is_b_b_and_the_pdf_says_so(settings):
    settings.CERT_TSA_URL = ""
    data = _data(make_issued())
    check = signing.verify_pdf(data)
    assert check.ok and check.level == "B-B" and check.timestamp == ""
    assert "signing time is the signer's claim" in " ".join(_text(data).split())


def test_with_a_tsa_the_pdf_names_the_time_stamp(with_tsa):
    text = " ".join(_text(_data(make_issued())).split())
    assert "RFC 3161" in text and with_tsa.url in text


def test_the_verify_page_reports_the_time_stamp_and_its_authority(client, with_tsa):
    from django.core.files.uploadedfile import SimpleUploadedFile
    from django.urls import reverse

    cert = make_issued()
    data = _data(cert)
    url = reverse("certificates:verify", args=[cert.number])
    page = client.get(url).content.decode()
    assert 'data-signature-level="B-T"' in page
    resp = client.post(url, {"pdf": SimpleUploadedFile("c.pdf", data, "application/pdf")})
    html = resp.content.decode()
    gen = _token_time(data)  # truth: the token's genTime parsed from the CMS
    assert f'data-timestamp="{gen.isoformat()}"' in html
    assert TSA_NAME in html and 'data-timestamp-trusted="true"' in html


def test_the_verify_page_of_a_b_b_certificate_says_the_time_is_the_signers_claim(client, settings):
    from django.urls import reverse

    settings.CERT_TSA_URL = ""
    cert = make_issued()
    page = client.get(reverse("certificates:verify", args=[cert.number])).content.decode()
    assert 'data-signature-level="B-B"' in page and "the signing time is the signer" in page
