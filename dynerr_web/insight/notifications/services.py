"""Writes of the notifications: webhook subscribers (QA leads and admins) and each user's
e-mail preferences. Audited (the subscriber's secret never enters the trail)."""

from __future__ import annotations

import secrets

from django.core.exceptions import PermissionDenied, ValidationError
from django.db import transaction
from django.utils.translation import gettext as _

from dynerr_web.core import roles
from dynerr_web.core.audit import audit_context

from .models import Event, NotificationPreference, WebhookSubscriber
from .urlguard import vet_url

__all__ = [
    "MANAGE_ROLES",
    "notification_preference_set",
    "webhook_subscriber_create",
    "webhook_subscriber_update",
]

MANAGE_ROLES = roles.LEADS


def _check_events(events) -> list[str]:
    events = list(dict.fromkeys(events or []))
    unknown = [e for e in events if e not in Event.values]
    if unknown:
        raise ValidationError(
            {
                "events": ValidationError(
                    _("Unknown events: %(e)s.") % {"e": ", ".join(map(str, unknown))},
                    code="unknown_event",
                )
            }
        )
    return events


def _require(user) -> None:
    if not roles.has_role(user, MANAGE_ROLES):
        raise PermissionDenied(_("Only QA leads and administrators manage webhooks."))


def _require_owner(user, sub: WebhookSubscriber) -> None:
    """A lead changes only the subscribers they created; an administrator changes any."""
    if sub.created_by_id != user.pk and not roles.has_role(user, roles.ADMINS):
        raise PermissionDenied(_("Only its creator or an administrator changes this webhook."))


@transaction.atomic
def webhook_subscriber_create(
    *, name: str, url: str, events: list[str], user, secret: str | None = None
) -> WebhookSubscriber:
    """A webhook subscriber; ``secret`` (≥ 16 characters) defaults to a random 43-character
    token, returned once on the created object."""
    _require(user)
    secret = secret or secrets.token_urlsafe(32)
    if len(secret) < 16:
        raise ValidationError(
            {
                "secret": ValidationError(
                    _("The secret needs at least 16 characters."), code="secret_too_short"
                )
            }
        )
    vet_url(url)  # https (http outside production), public addresses only
    sub = WebhookSubscriber(
        name=name, url=url, events=_check_events(events), secret=secret, created_by=user
    )
    with audit_context(actor=user):
        sub.full_clean()
        sub.save()
    return sub


@transaction.atomic
def webhook_subscriber_update(
    *, subscriber: WebhookSubscriber, user, **changes
) -> WebhookSubscriber:
    """Change ``name``, ``url``, ``events``, ``active`` or ``secret`` of a subscriber
    ``user`` created (any subscriber for an administrator)."""
    _require(user)
    unknown = set(changes) - {"name", "url", "events", "active", "secret"}
    if unknown:
        raise ValidationError(
            _("These fields cannot be changed: %(f)s.") % {"f": ", ".join(sorted(unknown))},
            code="not_editable",
        )
    sub = WebhookSubscriber.objects.select_for_update().get(pk=subscriber.pk)
    _require_owner(user, sub)
    if "url" in changes:
        vet_url(changes["url"])
    if "events" in changes:
        changes["events"] = _check_events(changes["events"])
    if "secret" in changes and len(changes["secret"] or "") < 16:
        raise ValidationError(
            {
                "secret": ValidationError(
                    _("The secret needs at least 16 characters."), code="secret_too_short"
                )
            }
        )
    for key, value in changes.items():
        setattr(sub, key, value)
    with audit_context(actor=user):
        sub.full_clean()
        sub.save()
    return sub


@transaction.atomic
def notification_preference_set(*, user, email_events: list[str]) -> NotificationPreference:
    """The events ``user`` wants by e-mail (their own preference only)."""
    pref, _created = NotificationPreference.objects.get_or_create(user=user)
    pref.email_events = _check_events(email_events)
    with audit_context(actor=user):
        pref.save()
    return pref
