"""``notify(event, obj)``: the one call a service makes when something happens. Nothing is sent
unless the transaction commits; then each active webhook subscriber of the event gets a
delivery (sent by the ``notifications.deliver_webhook`` task) and each user who asked for the
event gets an e-mail (``notifications.send_event_mail``). No subscribers, no preferences (the
default): nothing is sent."""

from __future__ import annotations

import logging
import uuid

from django.conf import settings
from django.db import transaction
from django.urls import reverse
from django.utils import timezone

from .models import Event, NotificationPreference, WebhookDelivery, WebhookSubscriber

__all__ = ["build_payload", "notify"]

log = logging.getLogger(__name__)


def _object_of(obj) -> tuple[str, dict]:
    label = obj._meta.label_lower
    site = settings.SITE_URL.rstrip("/")
    if label == "benchruns.benchrun":
        return "bench_run", {
            "id": obj.pk,
            "status": obj.status,
            "device": str(obj.device),
            "device_serial": obj.device.serial,
            "bench": obj.bench.code,
            "tested_at": obj.tested_at.isoformat(),
            "sigma_deg": obj.sigma_deg,
            "error": obj.error or None,
            "url": site + reverse("benchruns:run_detail", args=[obj.pk]),
        }
    if label == "certificates.certificate":
        return "certificate", {
            "id": obj.pk,
            "number": obj.number,
            "state": obj.state,
            "run": obj.run_id,
            "verdict": obj.verdict or None,
            "device": str(obj.run.device),
            "url": site + reverse("certificates:certificate_detail", args=[obj.pk]),
        }
    raise ValueError(f"no notification payload for {label}")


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


def notify(event: str, obj) -> None:
    """Announce ``event`` about ``obj`` (a BenchRun or a Certificate) once the current
    transaction commits. Never raises into the caller after the commit (logged instead)."""
    if event not in Event.values:
        raise ValueError(f"unknown event {event!r}")
    model, pk = type(obj), obj.pk
    transaction.on_commit(lambda: _dispatch(event, model, pk))


def _dispatch(event: str, model, pk: int) -> None:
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
