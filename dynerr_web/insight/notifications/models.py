"""Notifications: webhook subscribers (URL + secret, the events they want), each delivery
with its attempts (status codes), and each user's e-mail preferences."""

from __future__ import annotations

from django.conf import settings
from django.db import models
from django.utils.translation import gettext_lazy as _

from dynerr_web.core.events import Event

__all__ = [
    "Event",
    "NotificationPreference",
    "WebhookAttempt",
    "WebhookDelivery",
    "WebhookSubscriber",
]


class WebhookSubscriber(models.Model):
    audit_label = "notifications.webhooksubscriber"  # the label the audit trail stores (kept)

    name = models.CharField(_("name"), max_length=120)
    url = models.URLField(_("URL"), max_length=500)
    # The HMAC-SHA256 key of the signature header (shown once; never in the audit trail).
    secret = models.CharField(max_length=128)
    events = models.JSONField(_("events"), default=list)
    active = models.BooleanField(_("active"), default=True)
    created_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.PROTECT, related_name="+"
    )
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        db_table = "notifications_webhooksubscriber"
        ordering = ["name"]
        verbose_name = _("webhook subscriber")
        verbose_name_plural = _("webhook subscribers")

    def __str__(self) -> str:
        return f"{self.name} ({self.url})"


class WebhookDelivery(models.Model):
    audit_label = "notifications.webhookdelivery"  # the label the audit trail stores (kept)

    class State(models.TextChoices):
        PENDING = "pending", _("pending")
        DELIVERED = "delivered", _("delivered")
        FAILED = "failed", _("failed")

    subscriber = models.ForeignKey(
        WebhookSubscriber, on_delete=models.CASCADE, related_name="deliveries"
    )
    event = models.CharField(max_length=40, choices=Event.choices, db_index=True)
    object_type = models.CharField(max_length=40)
    object_pk = models.PositiveIntegerField()
    payload = models.JSONField()
    state = models.CharField(
        max_length=10, choices=State.choices, default=State.PENDING, db_index=True
    )
    attempts = models.PositiveIntegerField(default=0)
    last_status_code = models.PositiveIntegerField(null=True, blank=True)
    created_at = models.DateTimeField(auto_now_add=True)
    delivered_at = models.DateTimeField(null=True, blank=True)

    class Meta:
        db_table = "notifications_webhookdelivery"
        ordering = ["-created_at", "-pk"]
        verbose_name = _("webhook delivery")
        verbose_name_plural = _("webhook deliveries")

    def __str__(self) -> str:
        return f"{self.event} → {self.subscriber_id} ({self.state})"


class WebhookAttempt(models.Model):
    audit_label = "notifications.webhookattempt"  # the label the audit trail stores (kept)

    delivery = models.ForeignKey(
        WebhookDelivery, on_delete=models.CASCADE, related_name="attempt_log"
    )
    at = models.DateTimeField(auto_now_add=True)
    status_code = models.PositiveIntegerField(null=True, blank=True)
    error = models.CharField(max_length=500, blank=True)
    duration_ms = models.PositiveIntegerField(default=0)

    class Meta:
        db_table = "notifications_webhookattempt"
        ordering = ["at", "pk"]

    def __str__(self) -> str:
        return f"{self.delivery_id} @ {self.at}: {self.status_code or self.error}"


class NotificationPreference(models.Model):
    """The events a user wants by e-mail (none by default)."""

    audit_label = "notifications.notificationpreference"  # the label the audit trail stores (kept)

    user = models.OneToOneField(
        settings.AUTH_USER_MODEL, on_delete=models.CASCADE, related_name="notification_preference"
    )
    email_events = models.JSONField(default=list)

    def __str__(self) -> str:
        return f"{self.user_id}: {', '.join(self.email_events)}"

    class Meta:
        db_table = "notifications_notificationpreference"
