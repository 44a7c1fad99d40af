"""Issue 11 item 10: the verification page forgives how a number is typed, names the
laboratory, marks a revoked certificate, and says the state of another certificate's PDF."""

import pytest
from django.core.files.uploadedfile import SimpleUploadedFile
from django.urls import reverse

from dynerr_web.certification import services
from dynerr_web.certification.forms import normalise_certificate_number
from tests.web import factories as F

from .factories import make_issued

pytestmark = pytest.mark.django_db


@pytest.mark.parametrize(
    "typed",
    ["de-2026-000123", " DE 2026 000123 ", "DE2026000123", "de 2026-000123", "DE–2026–000123"],
)
def test_a_number_typed_in_any_case_or_spacing_reads_as_the_printed_one(typed):
    # truth: the printed form DE-YYYY-NNNNNN
    assert normalise_certificate_number(typed) == "DE-2026-000123"


def test_a_lowercase_or_spaced_number_finds_the_certificate(client):
    cert = make_issued()
    lookup = client.get(
        reverse("certificates:verify_lookup"),
        {"number": " " + cert.number.lower().replace("-", " ") + " "},
    )
    assert lookup.status_code == 302
    assert lookup["Location"] == reverse("certificates:verify", args=[cert.number])
    direct = client.get(reverse("certificates:verify", args=[cert.number.lower()]), follow=True)
    assert direct.status_code == 200
    assert 'data-verify="valid"' in direct.content.decode()


def test_the_page_names_the_laboratory(client, settings):
    settings.LAB_NAME = "Baltic Navigation Test Laboratory"
    cert = make_issued()
    page = client.get(reverse("certificates:verify", args=[cert.number])).content.decode()
    assert "Issued by Baltic Navigation Test Laboratory" in page
    lookup = client.get(reverse("certificates:verify_lookup")).content.decode()
    assert "Certificates issued by Baltic Navigation Test Laboratory" in lookup
    unknown = client.get(reverse("certificates:verify", args=["DE-2026-999999"]))
    assert (
        "No certificate DE-2026-999999 was issued by Baltic Navigation Test Laboratory"
        in unknown.content.decode()
    )


def test_a_revoked_certificate_does_not_offer_its_pdf_as_the_main_button(client, lead):
    cert = make_issued(lead=lead)
    services.certificate_revoke(
        certificate=cert,
        actor=lead,
        password=F.PASSWORD,
        reason="wrong firmware",
        prepare_replacement=False,
    )
    client.force_login(lead)
    page = client.get(reverse("certificates:certificate_detail", args=[cert.pk])).content.decode()
    assert "data-revoked-pdf" in page and "Download the revoked PDF" in page
    pdf = reverse("certificates:pdf", args=[cert.pk])
    assert f'class="button primary" href="{pdf}"' not in page and f'href="{pdf}"' in page
    assert "REVOKED" in page


def test_an_uploaded_pdf_of_a_revoked_certificate_says_that_one_is_revoked(client, lead):
    a = make_issued(lead=lead)
    b = make_issued(lead=lead)
    services.certificate_revoke(
        certificate=b,
        actor=lead,
        password=F.PASSWORD,
        reason="wrong serial",
        prepare_replacement=False,
    )
    with b.pdf.open("rb") as fh:
        data = fh.read()
    page = client.post(
        reverse("certificates:verify", args=[a.number]),
        {"pdf": SimpleUploadedFile("b.pdf", data, "application/pdf")},
    ).content.decode()
    assert f'data-other="{b.number}"' in page and 'data-other-state="revoked"' in page
    assert "That certificate is REVOKED" in page and "wrong serial" in page


def test_an_uploaded_pdf_of_a_valid_certificate_says_that_one_is_valid(client, lead):
    a = make_issued(lead=lead)
    b = make_issued(lead=lead)
    with b.pdf.open("rb") as fh:
        data = fh.read()
    page = client.post(
        reverse("certificates:verify", args=[a.number]),
        {"pdf": SimpleUploadedFile("b.pdf", data, "application/pdf")},
    ).content.decode()
    assert 'data-other-state="issued"' in page and "That certificate is valid." in page
