"""Celery tasks of the notifications: one webhook delivery (retried with backoff) and the
e-mail of an event to the users who asked for it."""

from __future__ import annotations

from celery import shared_task
from django.conf import settings
from django.contrib.auth import get_user_model
from django.core.mail import send_mail

from .delivery import backoff_s, webhook_attempt
from .models import WebhookDelivery


@shared_task(bind=True, name="notifications.deliver_webhook", max_retries=None)
def deliver_webhook(self, delivery_id: int) -> str:
    """Attempt the delivery; while it is pending, try again after ``backoff_s(attempts)``."""
    delivery = webhook_attempt(delivery_id=delivery_id)
    if delivery.state == WebhookDelivery.State.PENDING:
        if self.request.is_eager:  # no broker (tests, CELERY_TASK_ALWAYS_EAGER): at once
            return self.apply(args=[delivery_id]).get()
        raise self.retry(countdown=backoff_s(delivery.attempts))
    return delivery.state


@shared_task(
    name="notifications.send_event_mail", autoretry_for=(OSError,), retry_backoff=60, max_retries=5
)
def send_event_mail(event: str, payload: dict, user_ids: list[int]) -> int:
    """One e-mail per user who asked for ``event`` (their own address only)."""
    from .mail import event_message

    users = get_user_model().objects.filter(pk__in=user_ids, is_active=True).exclude(email="")
    n = 0
    for user in users:
        subject, body = event_message(event, payload, user)
        send_mail(subject, body, settings.DEFAULT_FROM_EMAIL, [user.email])
        n += 1
    return n
