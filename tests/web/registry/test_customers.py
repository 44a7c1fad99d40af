"""Customers: QA leads register, edit and assign them to batches and devices (audited);
managers and auditors read; a device's customer is its own or its batch's; the customer's
page lists its devices in a constant number of queries."""

from __future__ import annotations

import datetime as dt

import pytest
from django.core.exceptions import PermissionDenied, ValidationError
from django.urls import reverse
from rest_framework.test import APIClient

from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from dynerr_web.registry import selectors, services
from dynerr_web.registry.models import Customer, customer_of
from tests.web import factories as F

pytestmark = pytest.mark.django_db


@pytest.fixture
def lead():
    return F.make_user(role=roles.QA_LEAD)


def _customer(lead, name="Nordic Navigation AS", **kw):
    return services.customer_create(
        user=lead,
        name=name,
        address="Strandveien 1\n0150 Oslo",
        contact_name="Kari N.",
        contact_email="kari@nordic.example",
        **kw,
    )


def test_a_lead_registers_a_customer_and_the_audit_records_who(lead):
    c = _customer(lead)
    entry = AuditEntry.objects.get(model="devices.customer", object_pk=str(c.pk))
    assert entry.action == "create" and entry.actor_username == lead.username
    assert entry.changes["name"][1] == "Nordic Navigation AS"


@pytest.mark.parametrize("role", [roles.QA_OPERATOR, roles.MANAGER, roles.AUDITOR])
def test_only_leads_manage_customers(role, lead):
    user = F.make_user(role=role)
    with pytest.raises(PermissionDenied):
        services.customer_create(user=user, name="X")
    c = _customer(lead)
    with pytest.raises(PermissionDenied):
        services.customer_update(customer=c, user=user, name="Y")
    with pytest.raises(PermissionDenied):
        services.customer_assign(customer=c, user=user, devices=[F.make_device()])


def test_a_taken_name_is_refused_with_a_code(lead):
    _customer(lead)
    with pytest.raises(ValidationError) as exc:
        services.customer_create(user=lead, name="nordic  navigation as")
    assert exc.value.error_dict["name"][0].code == "customer_exists"


def test_a_device_takes_its_batchs_customer_unless_it_has_its_own(lead):
    a, b = _customer(lead), _customer(lead, name="Baltic Owner Ltd")
    model = F.make_device_model()
    batch = services.batch_create(device_model=model, code="B-2026-07")
    d1 = F.make_device(device_model=model, batch=batch)
    d2 = F.make_device(device_model=model, batch=batch)
    services.customer_assign(customer=a, user=lead, batches=[batch], order_reference="PO-4711")
    services.customer_assign(customer=b, user=lead, devices=[d2], order_reference="PO-9")
    d1.refresh_from_db()
    d2.refresh_from_db()
    assert customer_of(d1) == (a, "PO-4711")
    assert customer_of(d2) == (b, "PO-9")
    today = dt.date(2026, 12, 1)
    assert [r.device.pk for r in selectors.customer_devices(customer=a, today=today)] == [d1.pk]
    assert [r.device.pk for r in selectors.customer_devices(customer=b, today=today)] == [d2.pk]


@pytest.mark.parametrize(
    ("day", "months", "due"),
    [
        (dt.date(2026, 1, 31), 1, dt.date(2026, 2, 28)),  # clamped to February's last day
        (dt.date(2024, 1, 31), 1, dt.date(2024, 2, 29)),  # leap year
        (dt.date(2026, 3, 15), 12, dt.date(2027, 3, 15)),
        (dt.date(2026, 11, 30), 3, dt.date(2027, 2, 28)),
    ],
)
def test_add_months_follows_the_calendar(day, months, due):
    # truth: the calendar, by hand
    assert selectors.add_months(day, months) == due


def test_an_update_is_audited_with_its_reason(lead):
    c = _customer(lead)
    services.customer_update(
        customer=c, user=lead, contact_phone="+47 22 00 00 00", reason="new switchboard"
    )
    entry = AuditEntry.objects.filter(
        model="devices.customer", object_pk=str(c.pk), action="update"
    ).get()
    assert entry.reason == "new switchboard"
    assert entry.changes["contact_phone"] == ["", "+47 22 00 00 00"]


@pytest.mark.parametrize(
    ("role", "status"),
    [(roles.QA_LEAD, 200), (roles.MANAGER, 200), (roles.AUDITOR, 200), (roles.QA_OPERATOR, 403)],
)
def test_who_reads_the_customer_pages(client, lead, role, status):
    c = _customer(lead)
    client.force_login(F.make_user(role=role))
    assert client.get(reverse("devices:customer_list")).status_code == status
    resp = client.get(reverse("devices:customer_detail", args=[c.pk]))
    assert resp.status_code == status
    if status == 200:
        html = resp.content.decode()
        assert "Nordic Navigation AS" in html and "Strandveien 1" in html
        assert ('data-action="customer-edit"' in html) is (role == roles.QA_LEAD)


def test_a_manager_cannot_post_the_customer_forms(client, lead):
    c = _customer(lead)
    client.force_login(F.make_user(role=roles.MANAGER))
    assert client.post(reverse("devices:customer_new"), {"name": "Z"}).status_code == 403
    assert (
        client.post(
            reverse("devices:customer_assign", args=[c.pk]), {"device": F.make_device().pk}
        ).status_code
        == 403
    )
    assert Customer.objects.count() == 1


def test_a_lead_creates_edits_and_assigns_through_the_pages(client, lead):
    client.force_login(lead)
    resp = client.post(
        reverse("devices:customer_new"),
        {"name": "Arctic Gyro GmbH", "address": "Kai 3, Kiel", "active": "on"},
    )
    assert resp.status_code == 302
    c = Customer.objects.get(name="Arctic Gyro GmbH")
    resp = client.post(
        reverse("devices:customer_edit", args=[c.pk]),
        {"name": "Arctic Gyro GmbH", "address": "Kai 4, Kiel", "active": "on", "reason": "moved"},
    )
    assert resp.status_code == 302
    c.refresh_from_db()
    assert c.address == "Kai 4, Kiel"
    device = F.make_device()
    resp = client.post(
        reverse("devices:customer_assign", args=[c.pk]),
        {"device": device.pk, "order_reference": "A-17"},
    )
    assert resp.status_code == 302
    device.refresh_from_db()
    assert device.customer_id == c.pk and device.order_reference == "A-17"
    dup = client.post(reverse("devices:customer_new"), {"name": "arctic gyro gmbh"})
    assert dup.status_code == 400 and "exists already" in dup.content.decode()


def test_the_customer_page_costs_the_same_queries_for_many_devices(
    client, lead, django_assert_max_num_queries
):
    c = _customer(lead)
    model = F.make_device_model()
    batch = services.batch_create(device_model=model, code="B-Q")
    services.customer_assign(customer=c, user=lead, batches=[batch])
    for _ in range(12):
        F.make_device(device_model=model, batch=batch)
    client.force_login(F.make_user(role=roles.AUDITOR))
    with django_assert_max_num_queries(14):
        resp = client.get(reverse("devices:customer_detail", args=[c.pk]))
    assert resp.content.decode().count('data-device="') == 12


def test_the_api_lets_leads_write_and_managers_read(lead):
    api = APIClient()
    api.force_authenticate(lead)
    resp = api.post(
        "/api/v1/customers/", {"name": "Api Marine", "contact_email": "a@b.example"}, format="json"
    )
    assert resp.status_code == 201, resp.content
    cid = resp.json()["id"]
    batch = services.batch_create(device_model=F.make_device_model(), code="B-API")
    resp = api.post(
        f"/api/v1/customers/{cid}/assign/",
        {"batches": ["B-API"], "order_reference": "PO-1"},
        format="json",
    )
    assert resp.status_code == 200 and resp.json()["n_batches"] == 1
    batch.refresh_from_db()
    assert batch.customer_id == cid and batch.order_reference == "PO-1"
    manager = APIClient()
    manager.force_authenticate(F.make_user(role=roles.MANAGER))
    assert manager.get("/api/v1/customers/?q=api").json()["results"][0]["name"] == "Api Marine"
    assert manager.get(f"/api/v1/customers/{cid}/devices/").status_code == 200
    assert manager.post("/api/v1/customers/", {"name": "No"}, format="json").status_code == 403
    operator = APIClient()
    operator.force_authenticate(F.make_user(role=roles.QA_OPERATOR))
    assert operator.get("/api/v1/customers/").status_code == 403
    bad = api.get("/api/v1/customers/?active=perhaps")
    assert bad.status_code == 400
