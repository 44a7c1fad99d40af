"""Issue 11 items 2, 5 and 6: revoke and replace in a lab with one QA lead, the lead's queue of
drafts, a second valid certificate for one serial warned about, the device's certificates."""

import pytest
from django.urls import reverse

from dynerr_web.certification.models import Certificate
from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from dynerr_web.registry.models import Device
from tests.web import factories as F

from .factories import make_done_run, make_draft, make_issued

pytestmark = pytest.mark.django_db


def test_one_lead_and_one_operator_revoke_and_replace_with_corrected_firmware(
    client, lead, operator
):
    cert = make_issued(lead=lead)
    device = cert.run.device
    Device.objects.filter(pk=device.pk).update(firmware="1.0")
    client.force_login(lead)
    resp = client.post(
        reverse("certificates:revoke", args=[cert.pk]),
        {"reason": "wrong firmware", "password": F.PASSWORD},
        follow=True,
    )
    page = resp.content.decode()
    # The lead is told the way out, and nothing was prepared in their name.
    assert "A QA operator now prepares the replacement" in page
    assert not Certificate.objects.filter(supersedes=cert).exists()

    # The firmware is corrected in the registry; the operator prepares the replacement.
    Device.objects.filter(pk=device.pk).update(firmware="2.1")
    client.force_login(operator)
    page = client.get(reverse("certificates:certificate_detail", args=[cert.pk])).content.decode()
    assert 'data-action="prepare-replacement"' in page and 'data-action="edit-device"' in page
    prepare_url = reverse("certificates:prepare", args=[cert.run_id]) + f"?supersedes={cert.pk}"
    form = client.get(prepare_url).content.decode()
    assert f'<option value="{cert.pk}" selected>' in form and "firmware 2.1" in form
    resp = client.post(
        reverse("certificates:prepare", args=[cert.run_id]),
        {"tolerance": cert.tolerance_id, "supersedes": cert.pk},
    )
    assert resp.status_code == 302
    draft = Certificate.objects.get(supersedes=cert)
    # truth: the registry's current firmware, not the one frozen in the revoked certificate
    assert draft.figures["device"]["firmware"] == "2.1"
    assert cert.figures["device"]["firmware"] != "2.1"

    # The one lead signs it.
    client.force_login(lead)
    resp = client.post(
        reverse("certificates:sign", args=[draft.pk]), {"password": F.PASSWORD, "confirm": "on"}
    )
    draft.refresh_from_db()
    assert draft.state == Certificate.State.ISSUED and draft.signed_by_id == lead.pk


def test_a_lead_who_prepared_the_replacement_can_hand_it_over(client, lead):
    cert = make_issued(lead=F.make_user(role=roles.QA_LEAD))
    client.force_login(lead)
    resp = client.post(
        reverse("certificates:revoke", args=[cert.pk]),
        {"reason": "wrong serial", "password": F.PASSWORD, "prepare_replacement": "on"},
        follow=True,
    )
    page = resp.content.decode()
    assert "hand it over to a QA operator" in page
    assert "data-way-out" in page and 'data-action="handover"' in page
    draft = Certificate.objects.get(supersedes=cert)
    resp = client.post(reverse("certificates:discard", args=[draft.pk]), {"handover": "1"})
    draft.refresh_from_db()
    assert draft.state == Certificate.State.DISCARDED
    assert AuditEntry.objects.filter(
        object_pk=str(draft.pk), reason__startswith="Handed over"
    ).exists()
    assert resp["Location"] == reverse("certificates:certificate_detail", args=[cert.pk])
    # The revoked certificate may now be replaced again, by an operator.
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    page = client.get(reverse("certificates:certificate_detail", args=[cert.pk])).content.decode()
    assert 'data-action="prepare-replacement"' in page


def test_a_draft_says_when_the_device_data_changed_after_it_was_prepared(client, lead):
    draft = make_draft()
    Device.objects.filter(pk=draft.run.device_id).update(firmware="9.9")
    client.force_login(lead)
    page = client.get(reverse("certificates:certificate_detail", args=[draft.pk])).content.decode()
    assert "data-device-changed" in page and "→ 9.9" in page


def test_the_lead_sees_the_drafts_awaiting_signature_on_the_start_page(client, lead, operator):
    draft = make_draft(operator=operator)
    own = make_draft(operator=lead)
    client.force_login(lead)
    page = client.get(reverse("home")).content.decode()
    assert "data-queue" in page
    assert f'data-draft="{draft.pk}"' in page and f'data-draft="{own.pk}"' in page
    assert "data-own-draft" in page
    client.force_login(operator)
    assert "data-queue" not in client.get(reverse("home")).content.decode()


def test_drafts_sort_before_issued_certificates_in_the_list(client, lead):
    make_issued(lead=lead)
    make_issued(lead=lead)
    draft = make_draft()
    client.force_login(lead)
    page = client.get(reverse("certificates:list")).content.decode()
    rows = page.split('data-table="certificates"')[1]
    assert rows.index(f'href="/certificates/{draft.pk}/"') < rows.index('data-number="DE-')


def test_a_second_valid_certificate_for_the_serial_is_warned_about(client, lead, operator):
    first = make_issued(lead=lead)
    device = first.run.device
    run2 = make_done_run(device=device, profile=first.run.profile)
    type(run2).objects.filter(pk=run2.pk).update(
        created_at=first.tolerance.fixed_at.replace(year=2099)
    )
    client.force_login(operator)
    page = client.get(reverse("certificates:prepare", args=[run2.pk])).content.decode()
    assert f'data-other-valid="{first.number}"' in page
    second = make_draft(run=run2, tolerance=first.tolerance, operator=operator)
    client.force_login(lead)
    page = client.get(reverse("certificates:certificate_detail", args=[second.pk])).content.decode()
    assert f'data-other-valid="{first.number}"' in page
    assert "two valid certificates for the same serial number" in page


def test_the_device_page_lists_its_certificates(client, lead):
    cert = make_issued(lead=lead)
    client.force_login(F.make_user(role=roles.MANAGER))
    page = client.get(reverse("devices:device_detail", args=[cert.run.device_id])).content.decode()
    assert "data-device-certificates" in page
    assert f'data-number="{cert.number}" data-state="issued"' in page
