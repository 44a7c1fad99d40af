"""A revoked certificate's own PDF, uploaded to /verify/, is recognised as the file once
issued but never shown in a green "genuine" box under the red REVOKED banner (issue 17
item 9)."""

import pytest
from django.core.files.uploadedfile import SimpleUploadedFile
from django.urls import reverse

from dynerr_web.certification import services
from tests.web import factories as F

from .factories import make_issued

pytestmark = pytest.mark.django_db


def _upload(client, cert):
    with cert.pdf.open("rb") as fh:
        data = fh.read()
    url = reverse("certificates:verify", args=[cert.number])
    return client.post(url, {"pdf": SimpleUploadedFile("mine.pdf", data, "application/pdf")})


@pytest.mark.parametrize("lang", ["en", "ru"])
def test_the_revoked_pdf_verifies_as_revoked_not_valid(client, lead, lang):
    cert = make_issued()
    client.cookies["django_language"] = lang
    page = _upload(client, cert).content.decode()
    assert 'data-check="genuine"' in page and 'class="alert ok" data-check' in page
    services.certificate_revoke(
        certificate=cert, actor=lead, password=F.PASSWORD, reason="wrong serial"
    )
    cert.refresh_from_db()
    page = _upload(client, cert).content.decode()
    assert 'data-verify="revoked"' in page
    assert 'data-hash-match="true"' in page  # it is the file once issued…
    assert 'data-check="genuine-revoked"' in page  # …but not a valid certificate
    assert 'class="alert ok"' not in page  # nothing green on the page
    assert "data-revoked-file" in page
