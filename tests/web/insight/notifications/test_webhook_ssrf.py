"""Webhooks cannot probe the lab's own network (issue 19, item 3): every non-public address
class is refused at registration (API and page) and again at delivery (DNS rebinding), the
delivery connects to the vetted address, a lead owns their subscribers, and the signed
timestamp lets the README's receiver refuse a replay."""

from __future__ import annotations

import hashlib
import hmac
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
from django.core.exceptions import PermissionDenied, ValidationError
from django.urls import reverse
from rest_framework.test import APIClient

from dynerr_web.core import roles
from dynerr_web.insight.notifications import services
from dynerr_web.insight.notifications.delivery import sign, verify
from dynerr_web.insight.notifications.models import WebhookDelivery, WebhookSubscriber
from dynerr_web.insight.notifications.urlguard import address_problem
from tests.web import factories as F
from tests.web.certification.factories import make_draft

from .conftest import Receiver

pytestmark = pytest.mark.django_db

ROOT = Path(__file__).resolve().parents[4]
SECRET = "s3cret-for-the-test-receiver"

# (url, the address class the refusal names); the first five are the issue's own.
REFUSED = [
    ("http://127.0.0.1:5432/", "loopback"),
    ("http://169.254.169.254/latest/meta-data/", "link-local"),
    ("http://[::1]:8000/hook", "loopback"),
    ("http://localhost:8000/hook", "loopback"),
    ("http://10.1.2.3/hook", "private"),
    ("http://172.16.0.1/hook", "private"),
    ("http://192.168.0.10/hook", "private"),
    ("http://[fd00::1]/hook", "private"),
    ("http://[fe80::1]/hook", "link-local"),
    ("http://224.0.0.251/hook", "multicast"),
    ("http://[ff02::1]/hook", "multicast"),
    ("http://240.0.0.1/hook", "reserved"),
    ("http://0.0.0.0:8000/hook", "unspecified"),
    ("http://[::]/hook", "unspecified"),
    ("http://[::ffff:127.0.0.1]/hook", "loopback"),
    ("http://100.64.0.1/hook", "non-public"),
    ("http://mixed.example/hook", "private"),  # one public and one private address
    ("http://rebind.example/hook", "loopback"),  # a name that resolves to 127.0.0.1
]


@pytest.fixture
def names(dns):
    dns.names["mixed.example"] = ["93.184.215.14", "10.0.0.7"]
    dns.names["rebind.example"] = ["127.0.0.1"]
    return dns


def _api(user) -> APIClient:
    api = APIClient()
    api.force_authenticate(user)
    return api


@pytest.mark.parametrize(("url", "kind"), REFUSED)
def test_each_non_public_address_is_refused_at_registration_through_the_api(lead, names, url, kind):
    resp = _api(lead).post(
        "/api/v1/webhooks/", {"name": "x", "url": url, "events": ["run.done"]}, format="json"
    )
    assert resp.status_code == 400, resp.content
    body = resp.json()
    assert body["errors"]["url"][0]["code"] == "webhook_address_refused"
    assert f" {kind} address" in body["url"][0]
    assert not WebhookSubscriber.objects.exists()


def test_other_schemes_are_refused_and_production_wants_https(lead, dns, settings):
    api = _api(lead)
    for url in ("ftp://lims.example/hook", "file:///etc/passwd", "gopher://lims.example/"):
        resp = api.post(
            "/api/v1/webhooks/", {"name": "x", "url": url, "events": ["run.done"]}, format="json"
        )
        assert resp.status_code == 400
        assert resp.json()["errors"]["url"][0]["code"] in {"webhook_scheme", "invalid"}
    settings.DYNERR_WEBHOOK_ALLOW_HTTP = False  # as in production
    with pytest.raises(ValidationError) as exc:
        services.webhook_subscriber_create(
            name="x", url="http://lims.example/hook", events=["run.done"], user=lead
        )
    assert exc.value.error_dict["url"][0].code == "webhook_https_required"
    sub = services.webhook_subscriber_create(
        name="x", url="https://lims.example/hook", events=["run.done"], user=lead
    )
    assert sub.pk


def test_address_classes_follow_the_ipaddress_module():
    # Truth: the documented ranges (RFC 1918, 3927, 4193, 5735, 6598), not our function.
    assert address_problem("93.184.215.14") is None
    assert address_problem("2606:4700::1111") is None
    assert address_problem("127.8.9.10") == "loopback"
    assert address_problem("::ffff:10.0.0.1") == "private"


@pytest.mark.parametrize(("url", "kind"), REFUSED[:6])
def test_the_page_form_refuses_them_with_the_reason_on_the_url_field(
    client, lead, names, url, kind
):
    client.force_login(lead)
    resp = client.post(
        reverse("notifications:webhook_new"),
        {"name": "x", "url": url, "events": ["run.done"]},
    )
    assert resp.status_code == 200
    assert kind in " ".join(resp.context["form"].errors["url"])
    assert not WebhookSubscriber.objects.exists()


def test_changing_the_url_to_a_private_address_is_refused(lead, names):
    sub = services.webhook_subscriber_create(
        name="x", url="https://lims.example/hook", events=["run.done"], user=lead
    )
    resp = _api(lead).patch(
        f"/api/v1/webhooks/{sub.pk}/", {"url": "http://169.254.169.254/"}, format="json"
    )
    assert resp.status_code == 400
    assert resp.json()["errors"]["url"][0]["code"] == "webhook_address_refused"
    sub.refresh_from_db()
    assert sub.url == "https://lims.example/hook"


def test_a_name_that_resolves_to_loopback_at_delivery_is_not_contacted(
    lead, dns, settings, django_capture_on_commit_callbacks
):
    settings.DYNERR_WEBHOOK_MAX_ATTEMPTS = 2
    # A real server on loopback that is not the allowed test receiver: what an attacker wants
    # the worker to reach (PostgreSQL, Redis, a metadata service).
    with Receiver(allowed=False) as rx:
        dns.names["hooks.example"] = ["93.184.215.14"]  # public when registered
        sub = services.webhook_subscriber_create(
            name="LIMS",
            url=f"http://hooks.example:{rx.port}/hook",
            events=["certificate.draft"],
            secret=SECRET,
            user=lead,
        )
        dns.names["hooks.example"] = ["127.0.0.1"]  # rebinding: loopback when delivered
        with django_capture_on_commit_callbacks(execute=True):
            make_draft()
        assert rx.requests == []  # the worker never connected to the loopback receiver
    d = WebhookDelivery.objects.get(subscriber=sub)
    assert (d.state, d.attempts, d.last_status_code) == ("failed", 2, None)
    errors = [a.error for a in d.attempt_log.all()]
    assert all(e.startswith("refused:") and "loopback" in e for e in errors), errors


def test_the_delivery_connects_to_the_vetted_address_and_names_the_host(
    lead, dns, django_capture_on_commit_callbacks
):
    with Receiver() as rx:
        dns.names["hooks.example"] = ["127.0.0.1"]  # allowed: the test receiver's own port
        services.webhook_subscriber_create(
            name="LIMS",
            url=f"http://hooks.example:{rx.port}/hook?src=dynerr",
            events=["certificate.draft"],
            secret=SECRET,
            user=lead,
        )
        dns.lookups.clear()
        with django_capture_on_commit_callbacks(execute=True):
            make_draft()
        assert len(rx.requests) == 1
        req = rx.requests[0]
    assert req["path"] == "/hook?src=dynerr"
    assert req["headers"]["Host"] == f"hooks.example:{rx.port}"
    # One lookup, the vetting one: the connection used its answer, not a second resolution.
    assert dns.lookups == ["hooks.example"]


def test_a_lead_sees_and_changes_only_their_own_subscribers(
    lead, names, django_capture_on_commit_callbacks
):
    other = F.make_user(role=roles.QA_LEAD)
    admin = F.make_user(role=roles.ADMIN)
    with Receiver(statuses=[200, 200]) as rx:
        mine = services.webhook_subscriber_create(
            name="mine", url=rx.url, events=["certificate.draft"], secret=SECRET, user=lead
        )
        theirs = services.webhook_subscriber_create(
            name="theirs", url=rx.url, events=["certificate.draft"], secret=SECRET, user=other
        )
        with django_capture_on_commit_callbacks(execute=True):
            make_draft()
    api = _api(lead)
    assert [s["id"] for s in api.get("/api/v1/webhooks/").json()["results"]] == [mine.pk]
    assert api.get(f"/api/v1/webhooks/{theirs.pk}/").status_code == 404
    assert (
        api.patch(
            f"/api/v1/webhooks/{theirs.pk}/", {"url": "https://lims.example/x"}, format="json"
        ).status_code
        == 404
    )
    log = api.get("/api/v1/webhook-deliveries/").json()["results"]
    assert {d["subscriber"] for d in log} == {mine.pk}
    with pytest.raises(PermissionDenied):
        services.webhook_subscriber_update(subscriber=theirs, user=lead, active=False)
    theirs.refresh_from_db()
    assert theirs.url == rx.url and theirs.active
    # The page: the same rule (another lead's edit page is not found).
    from django.test import Client

    page = Client()
    page.force_login(lead)
    html = page.get(reverse("notifications:settings")).content.decode()
    assert f'data-webhook="{mine.pk}"' in html and f'data-webhook="{theirs.pk}"' not in html
    assert page.get(reverse("notifications:webhook_edit", args=[theirs.pk])).status_code == 404
    # An administrator sees and changes all.
    api = _api(admin)
    assert {s["id"] for s in api.get("/api/v1/webhooks/").json()["results"]} == {
        mine.pk,
        theirs.pk,
    }
    assert len(api.get("/api/v1/webhook-deliveries/").json()["results"]) == 2
    resp = api.patch(f"/api/v1/webhooks/{theirs.pk}/", {"active": False}, format="json")
    assert resp.status_code == 200 and resp.json()["active"] is False


def _readme_verified():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = next(b for b in re.findall(r"```python\n(.*?)```", text, re.S) if "def verified" in b)
    namespace: dict = {}
    exec(compile(block, "README.md", "exec"), namespace)
    return namespace["verified"], namespace["REPLAY_WINDOW_S"]


def test_the_timestamp_is_signed_and_the_readme_receiver_refuses_a_stale_one(
    receiver, lead, settings, django_capture_on_commit_callbacks
):
    verified, window = _readme_verified()
    assert window == settings.DYNERR_WEBHOOK_REPLAY_WINDOW_S == 300
    services.webhook_subscriber_create(
        name="LIMS", url=receiver.url, events=["certificate.draft"], secret=SECRET, user=lead
    )
    with django_capture_on_commit_callbacks(execute=True):
        make_draft()
    req = receiver.requests[0]
    body, sig = req["body"], req["headers"]["X-Dynerr-Signature"]
    ts = req["headers"]["X-Dynerr-Timestamp"]
    assert abs(int(ts) - time.time()) < 120
    # Truth: an independent HMAC over "<timestamp>." + body.
    assert (
        sig
        == "sha256="
        + hmac.new(SECRET.encode(), ts.encode() + b"." + body, hashlib.sha256).hexdigest()
    )
    assert verified(SECRET, body, sig, ts)
    # The same delivery captured and replayed after the window is refused…
    assert not verified(SECRET, body, sig, ts, now=int(ts) + window + 1)
    assert verified(SECRET, body, sig, ts, now=int(ts) + window - 1)
    # …and moving its timestamp forward breaks the signature.
    assert not verified(SECRET, body, sig, str(int(ts) + window))
    assert not verified(SECRET, body + b" ", sig, ts)
    # The app's own verify() agrees with the README's.
    assert verify(SECRET, body, sig, ts) and not verify(SECRET, body, sig, ts, now=int(ts) + 301)
    assert sign(SECRET, body, int(ts)) == sig


def test_production_refuses_to_start_with_the_test_loopback_setting():
    env = {k: v for k, v in os.environ.items() if k not in {"PYTEST_VERSION", "DATABASE_URL"}}
    env.update(
        DYNERR_ENV="prod",
        SECRET_KEY="k" * 20 + "-production-secret-from-the-environment-0123456789",
        ALLOWED_HOSTS="dynerr.example.org",
        AUDIT_HMAC_KEY="audit-hmac-key-from-a-secret-file-0123456789",
        DYNERR_VAR_DIR="/tmp/dynerr-settings-test",
        CACHE_URL="redis://127.0.0.1:6379/7",
        DYNERR_WEBHOOK_LOOPBACK_ALLOWED="127.0.0.1:8080",
    )
    r = subprocess.run(
        [sys.executable, "manage.py", "check"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert r.returncode != 0 and "DYNERR_WEBHOOK_LOOPBACK_ALLOWED" in r.stderr
