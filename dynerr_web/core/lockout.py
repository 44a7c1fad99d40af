"""Failed-login lockout and its audit trail.

The login page counts wrong passwords per **user name and client address** (as django-axes'
``[["username", "ip_address"]]``): after DYNERR_LOGIN_MAX_FAILURES for one pair that name is
refused from that address for DYNERR_LOGIN_LOCKOUT_SECONDS, and after
DYNERR_LOGIN_MAX_FAILURES_PER_ADDRESS wrong passwords from one address (any names) the
address is refused. So a stranger cannot lock the QA lead out from the lead's own desk, and
one address cannot spray passwords over many names.

A password re-entered to sign or revoke a certificate comes from a signed-in session (only that
user can get it wrong); those failures are counted per user name and lock signing only.

Counters live in the shared cache (CACHE_URL, required in production), so every web process
sees the same counts. Every failed login and every lockout refusal is in the audit trail.
"""

from __future__ import annotations

import hashlib

from django import forms
from django.conf import settings
from django.contrib.admin.forms import AdminAuthenticationForm
from django.contrib.auth import get_user_model
from django.contrib.auth.forms import AuthenticationForm
from django.contrib.auth.signals import user_logged_in, user_login_failed
from django.core.cache import cache
from django.dispatch import receiver
from django.utils.translation import gettext as _

__all__ = [
    "LockoutAdminAuthenticationForm",
    "LockoutAuthenticationForm",
    "address_failures",
    "client_address",
    "failures",
    "is_locked",
    "lockout_message",
]


def client_address(request) -> str:
    """The client's IP address: REMOTE_ADDR, or behind NUM_PROXIES trusted reverse proxies
    (REST_FRAMEWORK setting; 1 behind the compose Caddy) the address the nearest proxy saw
    in X-Forwarded-For. A client-sent X-Forwarded-For is never trusted beyond that."""
    from rest_framework.settings import api_settings

    remote = request.META.get("REMOTE_ADDR", "") or ""
    proxies = api_settings.NUM_PROXIES
    xff = request.META.get("HTTP_X_FORWARDED_FOR", "")
    if not proxies or not xff:
        return remote
    hops = [a.strip() for a in xff.split(",") if a.strip()]
    return hops[-min(proxies, len(hops))] if hops else remote


def _digest(*parts: str) -> str:
    return hashlib.sha256("\x1f".join(parts).encode()).hexdigest()[:32]


def _name(username: str) -> str:
    return username.strip().lower()


def _keys(username: str, address: str | None) -> list[str]:
    if address is None:  # a signature's password, from a signed-in session
        return [f"dynerr:sign-failures:{_digest(_name(username))}"]
    return [
        f"dynerr:login-failures:{_digest(_name(username), address)}",
        f"dynerr:login-failures-address:{_digest(address)}",
    ]


def failures(username: str, address: str | None = None) -> int:
    """Wrong passwords counted for `username` from `address` (None: at signing)."""
    return int(cache.get(_keys(username, address)[0]) or 0)


def address_failures(address: str) -> int:
    """Wrong passwords from `address`, whatever the user names."""
    return int(cache.get(_keys("", address)[1]) or 0)


def is_locked(username: str, address: str | None = None) -> bool:
    """True when `username` may not log in from `address` (or, address None, may not sign)."""
    if failures(username, address) >= settings.DYNERR_LOGIN_MAX_FAILURES:
        return True
    return (
        address is not None
        and address_failures(address) >= settings.DYNERR_LOGIN_MAX_FAILURES_PER_ADDRESS
    )


def lockout_message() -> str:
    minutes = max(1, round(settings.DYNERR_LOGIN_LOCKOUT_SECONDS / 60))
    return _("Too many wrong passwords for this user: try again in %(m)d minutes.") % {"m": minutes}


def _incr(key: str) -> None:
    timeout = settings.DYNERR_LOGIN_LOCKOUT_SECONDS
    if not cache.add(key, 1, timeout):
        try:
            cache.incr(key)
        except ValueError:  # expired between add and incr
            cache.set(key, 1, timeout)


def _audit_login(event: str, username: str, address: str) -> None:
    from .audit import audit_record
    from .models import AuditEntry

    user = (
        get_user_model()
        .objects.filter(**{f"{get_user_model().USERNAME_FIELD}__iexact": username})
        .first()
    )
    audit_record(
        action=AuditEntry.Action.EVENT,
        model="auth.user",
        object_pk=user.pk if user else "",
        object_repr=username[:150],
        changes={"event": event, "address": address},
        actor=None,
    )


@receiver(user_login_failed, dispatch_uid="dynerr-count-login-failures")
def _count_failure(sender, credentials, request=None, **kwargs):
    username = credentials.get("username")
    if not username:
        return
    address = client_address(request) if request is not None else None
    for key in _keys(username, address):
        _incr(key)
    if address is not None:  # a signature's failure is audited against its certificate
        _audit_login("login failed", username, address)


@receiver(user_logged_in, dispatch_uid="dynerr-reset-login-failures")
def _reset_failures(sender, user, request=None, **kwargs):
    address = client_address(request) if request is not None else None
    # The pair's counter only: the address keeps the count of its other names' failures.
    cache.delete(_keys(user.get_username(), address)[0])


class LockoutAuthenticationForm(AuthenticationForm):
    """The login form, refusing a locked (user name, address) before its password is tried."""

    def clean(self):
        username = self.cleaned_data.get("username")
        address = client_address(self.request) if self.request is not None else ""
        if username and is_locked(username, address):
            _audit_login("login refused (locked)", username, address)
            raise forms.ValidationError(lockout_message(), code="locked")
        return super().clean()


class LockoutAdminAuthenticationForm(LockoutAuthenticationForm, AdminAuthenticationForm):
    """The admin's login form under the same lockout."""
