"""Webhook delivery: the body is the payload's canonical JSON, signed with HMAC-SHA256 under
the subscriber's secret in ``X-Dynerr-Signature: sha256=<hex>``; each attempt is logged with
its status code; a 2xx delivers, anything else is retried with exponential backoff."""

from __future__ import annotations

import hashlib
import hmac
import time

import requests
from django.conf import settings
from django.db import transaction
from django.utils import timezone

from dynerr_web.core import canonical
from dynerr_web.core.canonical import canonical_json

from .models import WebhookAttempt, WebhookDelivery

__all__ = ["SIGNATURE_HEADER", "backoff_s", "body_of", "sign", "verify", "webhook_attempt"]

SIGNATURE_HEADER = "X-Dynerr-Signature"


def body_of(payload: dict) -> bytes:
    """Canonical JSON (sorted keys, no spaces, UTF-8): the bytes that are signed and sent."""
    return canonical_json(payload, **canonical.WEBHOOK)


def sign(secret: str, body: bytes) -> str:
    """``sha256=`` + hex HMAC-SHA256 of ``body`` under ``secret``."""
    return "sha256=" + hmac.new(secret.encode(), body, hashlib.sha256).hexdigest()


def verify(secret: str, body: bytes, header: str) -> bool:
    """What a receiver does: recompute and compare in constant time."""
    return hmac.compare_digest(sign(secret, body), header or "")


def backoff_s(attempt: int) -> float:
    """Seconds before attempt ``attempt + 1``: 30 s · 2^(attempt − 1), at most one hour."""
    return float(min(3600, 30 * 2 ** max(0, attempt - 1)))


def webhook_attempt(*, delivery_id: int) -> WebhookDelivery:
    """POST the delivery once and log the attempt. Idempotent: a delivered (or failed)
    delivery is returned unchanged. The state becomes ``delivered`` on a 2xx, ``failed`` when
    ``DYNERR_WEBHOOK_MAX_ATTEMPTS`` attempts have failed, else stays ``pending``."""
    delivery = WebhookDelivery.objects.select_related("subscriber").get(pk=delivery_id)
    if delivery.state != WebhookDelivery.State.PENDING:
        return delivery
    body = body_of(delivery.payload)
    headers = {
        "Content-Type": "application/json",
        "User-Agent": "dynerr-webhooks/1",
        SIGNATURE_HEADER: sign(delivery.subscriber.secret, body),
        "X-Dynerr-Event": delivery.event,
        "X-Dynerr-Delivery": str(delivery.pk),
    }
    t0 = time.monotonic()
    code, error = None, ""
    try:
        resp = requests.post(
            delivery.subscriber.url,
            data=body,
            headers=headers,
            timeout=settings.DYNERR_WEBHOOK_TIMEOUT_S,
            allow_redirects=False,
        )
        code = resp.status_code
        if not 200 <= code < 300:
            error = f"HTTP {code}"
    except requests.RequestException as exc:
        error = f"{type(exc).__name__}: {exc}"[:500]
    ms = int((time.monotonic() - t0) * 1000)
    with transaction.atomic():
        delivery = WebhookDelivery.objects.select_for_update().get(pk=delivery_id)
        WebhookAttempt.objects.create(
            delivery=delivery, status_code=code, error=error, duration_ms=ms
        )
        delivery.attempts += 1
        delivery.last_status_code = code
        if not error:
            delivery.state = WebhookDelivery.State.DELIVERED
            delivery.delivered_at = timezone.now()
        elif delivery.attempts >= settings.DYNERR_WEBHOOK_MAX_ATTEMPTS:
            delivery.state = WebhookDelivery.State.FAILED
        delivery.save(update_fields=["attempts", "last_status_code", "state", "delivered_at"])
    return delivery
