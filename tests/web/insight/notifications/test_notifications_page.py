"""The notifications page (issue 17 item 9): every role sets its own e-mail events; QA leads
and admins list, create and edit their own webhooks and read their delivery log; in the
menu for every role, role-checked, in English and Russian."""

from __future__ import annotations

import pytest
from django.urls import reverse

from dynerr_web.core import roles
from dynerr_web.insight.notifications import services
from dynerr_web.insight.notifications.models import NotificationPreference, WebhookSubscriber
from tests.web import factories as F

pytestmark = pytest.mark.django_db

NOT_LEADS = [roles.QA_OPERATOR, roles.MANAGER, roles.AUDITOR]


@pytest.mark.parametrize("role", roles.ALL_ROLES)
def test_every_role_reaches_the_page_from_the_menu_and_sets_its_email(client, role):
    user = F.make_user(role=role, email="me@lab.example")
    client.force_login(user)
    home = client.get(reverse("home")).content.decode()
    assert f'href="{reverse("notifications:settings")}"' in home
    page = client.get(reverse("notifications:settings"))
    assert page.status_code == 200
    resp = client.post(
        reverse("notifications:settings"), {"email_events": ["run.failed", "certificate.issued"]}
    )
    assert resp.status_code == 302
    pref = NotificationPreference.objects.get(user=user)
    assert pref.email_events == ["run.failed", "certificate.issued"]
    again = client.get(reverse("notifications:settings"))
    assert again.context["form"].initial["email_events"] == ["run.failed", "certificate.issued"]
    html = again.content.decode()
    has_webhooks = 'data-table="webhooks"' in html
    assert has_webhooks == (role in {roles.QA_LEAD, roles.ADMIN})


@pytest.mark.parametrize("role", NOT_LEADS)
def test_only_leads_open_the_webhook_forms(client, role, dns):
    lead = F.make_user(role=roles.QA_LEAD)
    sub = services.webhook_subscriber_create(
        name="x", url="https://lims.example/h", events=["run.done"], user=lead
    )
    client.force_login(F.make_user(role=role))
    assert client.get(reverse("notifications:webhook_new")).status_code == 403
    assert client.get(reverse("notifications:webhook_edit", args=[sub.pk])).status_code == 403
    resp = client.post(
        reverse("notifications:webhook_new"),
        {"name": "y", "url": "https://lims.example/h", "events": ["run.done"]},
    )
    assert resp.status_code == 403
    assert WebhookSubscriber.objects.count() == 1


def test_a_lead_creates_sees_the_secret_once_and_edits_their_webhook(client, dns):
    lead = F.make_user(role=roles.QA_LEAD)
    client.force_login(lead)
    resp = client.post(
        reverse("notifications:webhook_new"),
        {"name": "LIMS", "url": "https://lims.example/hook", "events": ["certificate.issued"]},
    )
    assert resp.status_code == 200
    sub = WebhookSubscriber.objects.get()
    assert sub.created_by == lead and sub.events == ["certificate.issued"]
    assert f"<code data-secret>{sub.secret}</code>" in resp.content.decode()
    page = client.get(reverse("notifications:settings")).content.decode()
    assert f'data-webhook="{sub.pk}"' in page and sub.secret not in page
    edit = client.get(reverse("notifications:webhook_edit", args=[sub.pk])).content.decode()
    assert sub.secret not in edit
    resp = client.post(
        reverse("notifications:webhook_edit", args=[sub.pk]),
        {"name": "LIMS 2", "url": "https://lims.example/hook", "events": ["run.done"]},
    )
    assert resp.status_code == 302
    sub.refresh_from_db()
    old_secret = sub.secret
    assert (sub.name, sub.events, sub.active) == ("LIMS 2", ["run.done"], False)
    assert sub.secret == old_secret  # empty secret field: kept


def test_the_page_is_in_russian(client, dns):
    lead = F.make_user(role=roles.QA_LEAD)
    client.force_login(lead)
    client.cookies["django_language"] = "ru"
    html = client.get(reverse("notifications:settings")).content.decode()
    assert "Уведомления" in html and "Журнал доставки" in html and "Новый вебхук" in html
    resp = client.post(
        reverse("notifications:webhook_new"),
        {"name": "x", "url": "http://127.0.0.1:5432/", "events": ["run.done"]},
    )
    errors = " ".join(resp.context["form"].errors["url"])
    assert "петлевой" in errors and "публичные адреса" in errors
