"""The certificate names the customer and the order (ISO/IEC 17025 §7.8.2.1 e), frozen at
preparation; the customer's page shows the certificate and the next test's due date."""

import datetime as dt
import io

import pytest
from django.urls import reverse
from django.utils import timezone
from pypdf import PdfReader

from dynerr_web.registry import services as dev_services
from tests.web import factories as F

from .factories import make_done_run, make_draft, make_issued, make_tolerance

pytestmark = pytest.mark.django_db


def _text(cert) -> str:
    with cert.pdf.open("rb") as fh:
        return " ".join(
            " ".join(p.extract_text() or "" for p in PdfReader(io.BytesIO(fh.read())).pages).split()
        )


def _customer_run(lead, *, months=None):
    model = F.make_device_model()
    if months:
        model.retest_interval_months = months
        model.save()
    customer = dev_services.customer_create(
        user=lead,
        name="Nordic Navigation AS",
        address="Strandveien 1, 0150 Oslo",
        contact_name="Kari Nordmann",
        contact_email="kari@nordic.example",
    )
    batch = dev_services.batch_create(device_model=model, code=f"B-{model.pk}")
    dev_services.customer_assign(
        customer=customer, user=lead, batches=[batch], order_reference="PO-2026-4711"
    )
    device = F.make_device(device_model=model, batch=batch)
    profile = F.make_profile()
    tol = make_tolerance(device_model=model, profile=profile)
    return customer, make_done_run(device=device, profile=profile), tol


def test_the_pdf_names_the_customer_its_address_contact_and_order(lead):
    _c, run, tol = _customer_run(lead)
    cert = make_issued(draft=make_draft(run=run, tolerance=tol))
    text = _text(cert)
    assert "Заказчик Customer" in text or "Customer" in text
    assert "Nordic Navigation AS" in text and "Strandveien 1, 0150 Oslo" in text
    assert "Kari Nordmann, kari@nordic.example" in text
    assert "PO-2026-4711" in text
    assert cert.figures["customer"]["order_reference"] == "PO-2026-4711"


def test_a_later_change_of_the_customer_does_not_change_an_issued_certificate(lead):
    customer, run, tol = _customer_run(lead)
    cert = make_issued(draft=make_draft(run=run, tolerance=tol))
    dev_services.customer_update(customer=customer, user=lead, name="Renamed AS")
    cert.refresh_from_db()
    assert cert.figures["customer"]["name"] == "Nordic Navigation AS"


def test_a_device_without_customer_prints_no_customer_section():
    assert "Заказчик" not in _text(make_issued())


def test_the_customer_page_lists_the_certificate_and_the_due_date(client, lead):
    customer, run, tol = _customer_run(lead, months=12)
    issued = timezone.make_aware(dt.datetime(2025, 3, 10, 12, 0))
    cert = make_issued(draft=make_draft(run=run, tolerance=tol), now=issued)
    client.force_login(F.make_user(role="manager"))
    html = client.get(reverse("devices:customer_detail", args=[customer.pk])).content.decode()
    assert f'data-certificate="{cert.number}"' in html
    # truth: issued 2025-03-10 + 12 months; today (2026) is past it
    assert 'data-due="2026-03-10"' in html and "data-overdue" in html
