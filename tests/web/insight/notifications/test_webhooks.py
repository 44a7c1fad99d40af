"""Webhooks delivered to a real local HTTP receiver: the HMAC-SHA256 signature checked with
an independent computation, retries with backoff until a 2xx, the delivery log with status
codes in the API, nothing sent without subscribers; e-mail per user preference (outbox)."""

from __future__ import annotations

import hashlib
import hmac
import json

import pytest
from django.urls import reverse
from rest_framework.test import APIClient

from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from dynerr_web.insight.notifications import services
from dynerr_web.insight.notifications.delivery import backoff_s
from dynerr_web.insight.notifications.models import WebhookDelivery
from dynerr_web.testing.benchruns.models import Status
from tests.web import factories as F
from tests.web.certification.factories import make_draft, make_issued

from .conftest import Receiver

pytestmark = pytest.mark.django_db

SECRET = "s3cret-for-the-test-receiver"


def _subscribe(lead, url, events):
    return services.webhook_subscriber_create(
        name="LIMS", url=url, events=events, secret=SECRET, user=lead
    )


def _expected_signature(req: dict) -> str:
    # Truth: the receiver's own HMAC-SHA256 of "<timestamp>." + raw body under the secret.
    signed = req["headers"]["X-Dynerr-Timestamp"].encode() + b"." + req["body"]
    return "sha256=" + hmac.new(SECRET.encode(), signed, hashlib.sha256).hexdigest()


def test_an_issued_certificate_is_posted_signed_to_the_subscriber(
    receiver, lead, django_capture_on_commit_callbacks
):
    sub = _subscribe(lead, receiver.url, ["certificate.issued"])
    draft = make_draft()
    with django_capture_on_commit_callbacks(execute=True):
        cert = make_issued(draft=draft, lead=lead)
    assert len(receiver.requests) == 1
    req = receiver.requests[0]
    assert req["path"] == "/hook"
    assert req["headers"]["X-Dynerr-Signature"] == _expected_signature(req)
    assert req["headers"]["X-Dynerr-Event"] == "certificate.issued"
    payload = json.loads(req["body"])
    assert payload["event"] == "certificate.issued" and payload["object_type"] == "certificate"
    assert payload["object"]["number"] == cert.number and payload["object"]["state"] == "issued"
    assert payload["object"]["url"].endswith(f"/certificates/{cert.pk}/")
    d = WebhookDelivery.objects.get(subscriber=sub)
    assert (d.state, d.attempts, d.last_status_code) == ("delivered", 1, 200)
    assert payload["delivery"] == str(d.pk) == req["headers"]["X-Dynerr-Delivery"]
    # The draft event went nowhere: the subscriber did not ask for it.
    assert WebhookDelivery.objects.count() == 1


def test_a_failing_receiver_is_retried_until_it_answers_2xx(
    lead, django_capture_on_commit_callbacks
):
    with Receiver(statuses=[500, 503]) as rx:
        sub = _subscribe(lead, rx.url, ["certificate.draft"])
        with django_capture_on_commit_callbacks(execute=True):
            make_draft()
        d = WebhookDelivery.objects.get(subscriber=sub)
        assert [a.status_code for a in d.attempt_log.all()] == [500, 503, 200]
        assert (d.state, d.attempts) == ("delivered", 3)
        # The same body each time, each signed.
        bodies = {r["body"] for r in rx.requests}
        assert len(rx.requests) == 3 and len(bodies) == 1
        assert all(
            r["headers"]["X-Dynerr-Signature"] == _expected_signature(r) for r in rx.requests
        )


def test_a_receiver_that_never_answers_2xx_fails_after_the_last_attempt(
    lead, settings, django_capture_on_commit_callbacks
):
    settings.DYNERR_WEBHOOK_MAX_ATTEMPTS = 3
    with Receiver(statuses=[500] * 10) as rx:
        sub = _subscribe(lead, rx.url, ["certificate.draft"])
        with django_capture_on_commit_callbacks(execute=True):
            make_draft()
    d = WebhookDelivery.objects.get(subscriber=sub)
    assert (d.state, d.attempts, d.last_status_code) == ("failed", 3, 500)
    assert len(rx.requests) == 3


def test_the_backoff_doubles_from_30_seconds_up_to_an_hour():
    # Truth: 30 s · 2^(n−1), capped at 3600 s.
    assert [backoff_s(n) for n in (1, 2, 3, 4, 8, 20)] == [30, 60, 120, 240, 3600, 3600]


def test_without_subscribers_an_analysed_run_sends_nothing(
    receiver, django_capture_on_commit_callbacks
):
    with django_capture_on_commit_callbacks(execute=True):
        run, _ = F.make_run()
    run.refresh_from_db()
    assert run.status == Status.DONE
    assert receiver.requests == [] and not WebhookDelivery.objects.exists()


def test_an_analysed_run_is_posted_and_mailed_to_who_asked(
    receiver, lead, mailoutbox, django_capture_on_commit_callbacks
):
    _subscribe(lead, receiver.url, ["run.done", "run.failed"])
    inactive = _subscribe(lead, receiver.url, ["run.done"])
    services.webhook_subscriber_update(subscriber=inactive, user=lead, active=False)
    wants = F.make_user(role=roles.MANAGER, email="boss@lab.example")
    services.notification_preference_set(user=wants, email_events=["run.done"])
    services.notification_preference_set(
        user=F.make_user(role=roles.MANAGER, email="other@lab.example"),
        email_events=["certificate.issued"],
    )
    with django_capture_on_commit_callbacks(execute=True):
        run, _ = F.make_run()
    assert len(receiver.requests) == 1
    payload = json.loads(receiver.requests[0]["body"])
    assert payload["event"] == "run.done" and payload["object"]["id"] == run.pk
    assert payload["object"]["sigma_deg"] == pytest.approx(run.result.sigma_deg)
    assert [m.to for m in mailoutbox] == [["boss@lab.example"]]
    assert f"/runs/{run.pk}/" in mailoutbox[0].body


def test_the_delivery_log_api_shows_status_codes_to_leads_only(
    lead, operator, django_capture_on_commit_callbacks
):
    with Receiver(statuses=[502]) as rx:
        _subscribe(lead, rx.url, ["certificate.draft"])
        with django_capture_on_commit_callbacks(execute=True):
            make_draft()
    api = APIClient()
    api.force_authenticate(lead)
    data = api.get("/api/v1/webhook-deliveries/").json()
    row = data["results"][0]
    assert [a["status_code"] for a in row["attempt_log"]] == [502, 200]
    assert row["state"] == "delivered" and "secret" not in json.dumps(data)
    api.force_authenticate(operator)
    assert api.get("/api/v1/webhook-deliveries/").status_code == 403
    assert (
        api.post(
            "/api/v1/webhooks/",
            {"name": "x", "url": "http://127.0.0.1:9/", "events": ["run.done"]},
            format="json",
        ).status_code
        == 403
    )


def test_a_lead_creates_a_subscriber_through_the_api_and_the_secret_stays_out_of_the_trail(
    lead, dns
):
    api = APIClient()
    api.force_authenticate(lead)
    resp = api.post(
        "/api/v1/webhooks/",
        {"name": "LIMS", "url": "https://lims.example/hook", "events": ["certificate.issued"]},
        format="json",
    )
    assert resp.status_code == 201
    secret = resp.json()["secret"]
    assert len(secret) >= 32
    assert "secret" not in api.get(f"/api/v1/webhooks/{resp.json()['id']}/").json()
    entries = AuditEntry.objects.filter(model="notifications.webhooksubscriber")
    assert entries.exists() and all(secret not in json.dumps(e.changes) for e in entries)
    bad = api.post(
        "/api/v1/webhooks/",
        {"name": "x", "url": "https://lims.example/", "events": ["nothing.happened"]},
        format="json",
    )
    assert bad.status_code == 400


def test_the_openapi_schema_documents_the_delivery_log(client, lead):
    client.force_login(lead)
    schema = client.get(reverse("api-schema"), HTTP_ACCEPT="application/json").content.decode()
    assert "/api/v1/webhook-deliveries/" in schema and "/api/v1/webhooks/" in schema
    assert "status_code" in schema


@pytest.mark.parametrize("role", [roles.AUDITOR, roles.MANAGER, roles.QA_OPERATOR])
def test_every_user_sets_only_their_own_email_preference(role):
    user = F.make_user(role=role, email="me@lab.example")
    api = APIClient()
    api.force_authenticate(user)
    assert api.get("/api/v1/notification-preferences/").json() == {"email_events": []}
    resp = api.put(
        "/api/v1/notification-preferences/", {"email_events": ["run.failed"]}, format="json"
    )
    assert resp.status_code == 200 and resp.json() == {"email_events": ["run.failed"]}
    assert (
        api.put(
            "/api/v1/notification-preferences/", {"email_events": ["nope"]}, format="json"
        ).status_code
        == 400
    )
    other = F.make_user(role=role)
    api.force_authenticate(other)
    assert api.get("/api/v1/notification-preferences/").json() == {"email_events": []}
