"""Wrong passwords lock a user name from one client address for a while (and an address that
sprays many names); at signing they lock that user's signatures. Every failure is audited."""

import pytest
from django.core.cache import cache
from django.urls import reverse

from dynerr_web.core.lockout import failures, is_locked

pytestmark = pytest.mark.django_db


@pytest.fixture(autouse=True)
def _fresh_counters(settings):
    settings.DYNERR_LOGIN_MAX_FAILURES = 3
    cache.clear()
    yield
    cache.clear()


@pytest.fixture
def user(django_user_model):
    return django_user_model.objects.create_user("lead", password="right-Passw0rd")


def _login(client, password, address="127.0.0.1", username="lead", **extra):
    return client.post(
        reverse("login"), {"username": username, "password": password}, REMOTE_ADDR=address, **extra
    )


def test_the_right_password_logs_in_and_clears_earlier_failures(client, user):
    _login(client, "wrong")
    assert failures("lead", "127.0.0.1") == 1
    resp = _login(client, "right-Passw0rd")
    assert resp.status_code == 302
    assert failures("lead", "127.0.0.1") == 0


def test_after_the_limit_even_the_right_password_is_refused(client, user):
    for _ in range(3):
        assert _login(client, "wrong").status_code == 200
    assert is_locked("LEAD", "127.0.0.1")  # user names are compared case-insensitively
    resp = _login(client, "right-Passw0rd")
    assert resp.status_code == 200
    assert "Too many wrong passwords" in resp.content.decode()
    assert "_auth_user_id" not in client.session


def test_a_locked_name_cannot_sign_a_certificate(user):
    from django.contrib.auth import authenticate

    from dynerr_web.certification.services import SignatureRefused
    from dynerr_web.certification.services.sign import _check_password
    from dynerr_web.core.models import AuditEntry

    for _ in range(3):
        assert authenticate(username="lead", password="wrong") is None
    assert is_locked("lead")
    # Any audited record stands in for the certificate: the refusal is recorded against it.
    with pytest.raises(SignatureRefused, match="Too many wrong passwords"):
        _check_password(user, "right-Passw0rd", certificate=user, what="signature")
    assert AuditEntry.objects.filter(changes__event="signature refused").exists()


def test_a_stranger_elsewhere_cannot_lock_the_lead_out(client, user):
    for _ in range(5):
        _login(client, "wrong", address="203.0.113.66")
    assert is_locked("lead", "203.0.113.66")
    assert not is_locked("lead", "10.0.0.7")
    assert _login(client, "right-Passw0rd", address="10.0.0.7").status_code == 302


def test_one_address_spraying_many_names_is_locked(client, settings, user):
    settings.DYNERR_LOGIN_MAX_FAILURES_PER_ADDRESS = 4
    for name in ("a", "b", "c", "d"):  # one wrong password each: no pair reaches 3
        _login(client, "wrong", address="198.51.100.9", username=name)
    resp = _login(client, "right-Passw0rd", address="198.51.100.9")
    assert resp.status_code == 200 and "Too many wrong passwords" in resp.content.decode()
    assert _login(client, "right-Passw0rd", address="198.51.100.10").status_code == 302


def test_behind_a_trusted_proxy_the_forwarded_address_counts(client, settings, user):
    settings.REST_FRAMEWORK = {**settings.REST_FRAMEWORK, "NUM_PROXIES": 1}
    # The client forges a first hop; the proxy appends the address it saw (the last one).
    for _ in range(3):
        _login(client, "wrong", address="172.18.0.5", HTTP_X_FORWARDED_FOR="10.0.0.7, 203.0.113.66")
    assert is_locked("lead", "203.0.113.66")
    assert not is_locked("lead", "10.0.0.7") and not is_locked("lead", "172.18.0.5")


def test_failed_and_refused_logins_are_in_the_audit_trail(client, user):
    from dynerr_web.core.models import AuditEntry

    for _ in range(4):
        _login(client, "wrong", address="203.0.113.66")
    entries = AuditEntry.objects.filter(
        model="auth.user", object_pk=str(user.pk), action=AuditEntry.Action.EVENT
    )
    events = [e.changes["event"] for e in entries.order_by("seq")]
    assert events == ["login failed"] * 3 + ["login refused (locked)"]
    assert {e.changes["address"] for e in entries} == {"203.0.113.66"}
    unknown = _login(client, "wrong", address="203.0.113.67", username="nobody")
    assert unknown.status_code == 200
    assert AuditEntry.objects.filter(
        model="auth.user", object_repr="nobody", changes__event="login failed"
    ).exists()


def test_the_admin_login_is_under_the_same_lockout(client, user):
    user.is_staff = True
    user.save()
    for _ in range(3):
        _login(client, "wrong")
    resp = client.post(
        reverse("admin:login"),
        {"username": "lead", "password": "right-Passw0rd"},
        REMOTE_ADDR="127.0.0.1",
    )
    assert resp.status_code == 200
    assert "Too many wrong passwords" in resp.content.decode()
