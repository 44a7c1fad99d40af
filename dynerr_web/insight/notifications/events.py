"""What an event (``core.events.notify``) becomes once its transaction commits: each active
webhook subscriber of the event gets a delivery (sent by the ``notifications.deliver_webhook``
task) and each user who asked for the event gets an e-mail (``notifications.send_event_mail``).
No subscribers, no preferences (the default): nothing is sent. The payload's object is the
model's own ``event_payload()``."""

from __future__ import annotations

import logging
import uuid

from django.dispatch import receiver
from django.utils import timezone

from dynerr_web.core.events import event_committed, notify

from .models import NotificationPreference, WebhookDelivery, WebhookSubscriber

__all__ = ["build_payload", "notify"]  # notify: core.events.notify, re-exported

log = logging.getLogger(__name__)


def _object_of(obj) -> tuple[str, dict]:
    # each announced model gives its own payload (core.events)
    return obj.event_payload()


def build_payload(event: str, obj, *, delivery: str | None = None) -> dict:
    """The JSON body of an event (see README, "Notifications")."""
    kind, data = _object_of(obj)
    return {
        "event": event,
        "delivery": delivery or str(uuid.uuid4()),
        "occurred_at": timezone.now().isoformat(),
        "object_type": kind,
        "object": data,
    }


@receiver(event_committed, dispatch_uid="dynerr-notifications-dispatch")
def _dispatch(sender, *, event: str, pk: int, **kwargs) -> None:
    model = sender
    try:
        subscribers = [
            s for s in WebhookSubscriber.objects.filter(active=True) if event in (s.events or [])
        ]
        wanted = [
            p.user_id
            for p in NotificationPreference.objects.filter(user__is_active=True).exclude(
                user__email=""
            )
            if event in (p.email_events or [])
        ]
        if not subscribers and not wanted:
            return
        obj = model.objects.get(pk=pk)
        kind, _ = _object_of(obj)
        for sub in subscribers:
            delivery = WebhookDelivery(
                subscriber=sub, event=event, object_type=kind, object_pk=pk, payload={}
            )
            delivery.save()
            delivery.payload = build_payload(event, obj, delivery=str(delivery.pk))
            delivery.save(update_fields=["payload"])
            _send("deliver_webhook", delivery.pk)
        if wanted:
            _send("send_event_mail", event, build_payload(event, obj), wanted)
    except Exception:  # the caller's work is committed; a notification must not undo it
        log.exception("could not dispatch %s for %s %s", event, model.__name__, pk)


def _send(task: str, *args) -> None:
    from . import tasks

    fn = getattr(tasks, task)
    try:
        fn.delay(*args)
    except Exception as exc:
        if fn.app.conf.task_always_eager:
            raise
        log.warning(
            "could not send notifications.%s to the broker (%s: %s)", task, type(exc).__name__, exc
        )
