"""The auditors' trail page: 25 rows a page, record types by name, people by full name,
a certificate's history one click from its page, and its number finds its draft's creation."""

from __future__ import annotations

import pytest
from django.db import connection
from django.test.utils import CaptureQueriesContext
from django.urls import reverse

from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from tests.web import factories as F

from .factories import make_draft, make_issued

pytestmark = pytest.mark.django_db


@pytest.fixture
def auditor_client(client):
    client.force_login(F.make_user(role=roles.AUDITOR, first_name="Anna", last_name="Audit"))
    return client


def test_the_trail_shows_25_rows_a_page(auditor_client):
    batch = F.make_batch()
    for _ in range(30):
        F.make_device(batch=batch)
    assert AuditEntry.objects.count() > 25
    resp = auditor_client.get(reverse("certificates:audit"))
    assert len(resp.context["entries"]) == 25
    assert resp.context["page_obj"].paginator.num_pages == -(-AuditEntry.objects.count() // 25)


def test_records_are_named_by_their_type_and_people_by_their_full_names(auditor_client):
    lead = F.make_user(
        role=roles.QA_LEAD, username="ibelova", first_name="Irina", last_name="Belova"
    )
    F.make_device_model()
    from dynerr_web.registry import services

    device = F.make_device()
    services.device_update(device=device, firmware="9.9", user=lead, reason="typo")
    html = auditor_client.get(
        reverse("certificates:audit"), {"model": "devices.device"}
    ).content.decode()
    assert "Device #" in html and "devices.device:" not in html
    assert "Irina Belova" in html and 'data-actor="ibelova"' in html
    # The record-type filter offers the names too.
    form = auditor_client.get(reverse("certificates:audit")).context["filter_form"]
    assert ("devices.device", "Device") in form.fields["model"].choices


def test_a_certificate_number_finds_its_drafts_creation(auditor_client):
    cert = make_issued()
    entries = (
        auditor_client.get(reverse("certificates:audit"), {"q": cert.number})
        .context["page_obj"]
        .paginator.object_list
    )
    mine = [
        e for e in entries if e.model == "certificates.certificate" and e.object_pk == str(cert.pk)
    ]
    # The draft's creation was written as "draft <pk>", before the number existed.
    assert any(e.action == "create" and cert.number not in e.object_repr for e in mine)


def test_the_certificate_page_links_to_its_history_for_auditors(auditor_client):
    cert = make_issued()
    page = auditor_client.get(reverse("certificates:certificate_detail", args=[cert.pk]))
    link = f"{reverse('certificates:audit')}?model=certificates.certificate&amp;object_pk={cert.pk}"
    assert link in page.content.decode()
    history = auditor_client.get(
        reverse("certificates:audit"), {"model": "certificates.certificate", "object_pk": cert.pk}
    )
    assert {e.object_pk for e in history.context["entries"]} == {str(cert.pk)}


def test_the_trail_page_costs_the_same_queries_however_many_people_wrote(auditor_client):
    url = reverse("certificates:audit")
    make_draft()
    auditor_client.get(url)
    with CaptureQueriesContext(connection) as before:
        auditor_client.get(url)
    for k in range(4):
        user = F.make_user(role=roles.QA_LEAD, first_name=f"P{k}", last_name="Q")
        from dynerr_web.registry import services

        services.device_update(device=F.make_device(), firmware=str(k), user=user)
    with CaptureQueriesContext(connection) as after:
        auditor_client.get(url)
    assert len(after.captured_queries) == len(before.captured_queries)


def test_a_bad_date_filter_is_named_and_the_other_filters_still_apply(auditor_client):
    F.make_device()
    resp = auditor_client.get(
        reverse("certificates:audit"), {"since": "yesterday", "model": "devices.device"}
    )
    html = resp.content.decode()
    assert "From: Enter a valid date. This filter was not applied." in html
    assert {e.model for e in resp.context["entries"]} == {"devices.device"}
