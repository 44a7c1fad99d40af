"""Reads of the notifications: whose webhook subscribers and deliveries a user sees."""

from __future__ import annotations

from django.db.models import Prefetch, QuerySet

from dynerr_web.core import roles

from .models import WebhookAttempt, WebhookDelivery, WebhookSubscriber

__all__ = ["visible_deliveries", "visible_subscribers"]


def visible_subscribers(user) -> QuerySet[WebhookSubscriber]:
    """The subscribers ``user`` created; every subscriber for an administrator."""
    qs = WebhookSubscriber.objects.order_by("name", "pk")
    if roles.has_role(user, roles.ADMINS):
        return qs
    if user is None or not user.is_authenticated:
        return qs.none()
    return qs.filter(created_by=user)


def visible_deliveries(user) -> QuerySet[WebhookDelivery]:
    """The delivery log of the subscribers ``user`` sees, newest first, with every attempt."""
    qs = WebhookDelivery.objects.order_by("-created_at", "-pk").prefetch_related(
        Prefetch("attempt_log", queryset=WebhookAttempt.objects.order_by("at", "pk"))
    )
    if roles.has_role(user, roles.ADMINS):
        return qs
    if user is None or not user.is_authenticated:
        return qs.none()
    return qs.filter(subscriber__created_by=user)
