"""Webhook delivery: the body is the payload's canonical JSON; ``X-Dynerr-Timestamp`` is the
Unix time of the attempt and ``X-Dynerr-Signature: sha256=<hex>`` the HMAC-SHA256 under the
subscriber's secret of ``<timestamp>.<body>``, so the time is signed with the body and a
receiver refuses one older than ``DYNERR_WEBHOOK_REPLAY_WINDOW_S`` (README). Each attempt
re-vets the URL (``urlguard``: public addresses only) and connects to the vetted address;
each is logged with its status code; a 2xx delivers, anything else is retried with backoff."""

from __future__ import annotations

import hashlib
import hmac
import time
from typing import Any

import urllib3
from django.conf import settings
from django.core.exceptions import ValidationError
from django.db import transaction
from django.utils import timezone

from dynerr_web.core import canonical
from dynerr_web.core.canonical import canonical_json

from .models import WebhookAttempt, WebhookDelivery
from .urlguard import Target, vet_url

__all__ = [
    "SIGNATURE_HEADER",
    "TIMESTAMP_HEADER",
    "backoff_s",
    "body_of",
    "post_to",
    "sign",
    "verify",
    "webhook_attempt",
]

SIGNATURE_HEADER = "X-Dynerr-Signature"
TIMESTAMP_HEADER = "X-Dynerr-Timestamp"


def body_of(payload: dict) -> bytes:
    """Canonical JSON (sorted keys, no spaces, UTF-8): the bytes that are signed and sent."""
    return canonical_json(payload, **canonical.WEBHOOK)


def sign(secret: str, body: bytes, timestamp: int) -> str:
    """``sha256=`` + hex HMAC-SHA256 of ``b"<timestamp>." + body`` under ``secret``."""
    signed = str(int(timestamp)).encode("ascii") + b"." + body
    return "sha256=" + hmac.new(secret.encode(), signed, hashlib.sha256).hexdigest()


def verify(
    secret: str, body: bytes, header: str, timestamp: str, *, now: float | None = None
) -> bool:
    """What a receiver does: the timestamp within the replay window of ``now``, then the
    signature recomputed and compared in constant time."""
    try:
        ts = int(timestamp)
    except (TypeError, ValueError):
        return False
    now = time.time() if now is None else now
    if abs(now - ts) > settings.DYNERR_WEBHOOK_REPLAY_WINDOW_S:
        return False
    return hmac.compare_digest(sign(secret, body, ts), header or "")


def backoff_s(attempt: int) -> float:
    """Seconds before attempt ``attempt + 1``: 30 s · 2^(attempt − 1), at most one hour."""
    return float(min(3600, 30 * 2 ** max(0, attempt - 1)))


def post_to(target: Target, body: bytes, headers: dict[str, str], *, timeout: float) -> int:
    """POST ``body`` to the vetted ``target`` (no redirect followed); the status code.

    The connection goes to ``target.address`` (no second lookup of the name), while the
    ``Host`` header, the TLS SNI and the certificate check name ``target.host``.
    """
    default_port = 443 if target.scheme == "https" else 80
    host_header = target.host if target.port == default_port else f"{target.host}:{target.port}"
    if ":" in target.host:  # an IPv6 literal
        host_header = f"[{target.host}]" + (
            "" if target.port == default_port else f":{target.port}"
        )
    common: dict[str, Any] = {
        "timeout": urllib3.Timeout(total=timeout),
        "retries": False,
        "maxsize": 1,
    }
    pool: urllib3.HTTPConnectionPool
    if target.scheme == "https":
        pool = urllib3.HTTPSConnectionPool(
            target.address,
            target.port,
            server_hostname=target.host,
            assert_hostname=target.host,
            cert_reqs="CERT_REQUIRED",
            **common,
        )
    else:
        pool = urllib3.HTTPConnectionPool(target.address, target.port, **common)
    try:
        resp = pool.urlopen(
            "POST",
            target.path,
            body=body,
            headers={**headers, "Host": host_header},
            redirect=False,
            retries=False,
            assert_same_host=False,
        )
        return resp.status
    finally:
        pool.close()


def webhook_attempt(*, delivery_id: int) -> WebhookDelivery:
    """POST the delivery once and log the attempt. Idempotent: a delivered (or failed)
    delivery is returned unchanged. The state becomes ``delivered`` on a 2xx, ``failed`` when
    ``DYNERR_WEBHOOK_MAX_ATTEMPTS`` attempts have failed, else stays ``pending``."""
    delivery = WebhookDelivery.objects.select_related("subscriber").get(pk=delivery_id)
    if delivery.state != WebhookDelivery.State.PENDING:
        return delivery
    body = body_of(delivery.payload)
    timestamp = int(time.time())
    headers = {
        "Content-Type": "application/json",
        "User-Agent": "dynerr-webhooks/1",
        TIMESTAMP_HEADER: str(timestamp),
        SIGNATURE_HEADER: sign(delivery.subscriber.secret, body, timestamp),
        "X-Dynerr-Event": delivery.event,
        "X-Dynerr-Delivery": str(delivery.pk),
    }
    t0 = time.monotonic()
    code, error = None, ""
    try:
        # Vetted again now: the name may resolve elsewhere than at registration.
        target = vet_url(delivery.subscriber.url)
        code = post_to(target, body, headers, timeout=settings.DYNERR_WEBHOOK_TIMEOUT_S)
        if not 200 <= code < 300:
            error = f"HTTP {code}"
    except ValidationError as exc:
        error = ("refused: " + " ".join(exc.messages))[:500]
    except (urllib3.exceptions.HTTPError, OSError) as exc:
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
