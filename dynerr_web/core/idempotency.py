"""Idempotency keys: a retried upload POST returns what its first attempt made.

A client that did not see the answer to a POST (a timeout, a dropped connection, a 5xx of a
proxy) sends it again with the same ``Idempotency-Key`` header; the HTML upload forms carry a
hidden per-form token that does the same for a double click or a browser re-submission.
The upload services (:func:`dynerr_web.testing.benchruns.services.bench_run_create`,
``deterministic_series_create``, :func:`dynerr_web.testing.seatrials.services.sea_trial_create`)
take the key: the first request stores ``(user, scope, key) → object id`` in the transaction
that makes the object; a later one with the same key and the same content gets that object
back; with other content it is refused (``idempotency_key_reused``). Keys belong to a user:
another user's key never matches.
"""

from __future__ import annotations

import re

from django.core.exceptions import ValidationError
from django.db import IntegrityError, transaction
from django.utils.translation import gettext as _

from . import canonical
from .canonical import sha256_of
from .models import IdempotencyKey

__all__ = ["HEADER", "IdempotencyConflict", "claim", "clean_key", "fingerprint", "replay"]

#: The HTTP header of the API's upload POSTs.
HEADER = "Idempotency-Key"

_KEY = re.compile(r"^[\x21-\x7e]{1,200}$")  # printable ASCII, no spaces, ≤ 200 characters


class IdempotencyConflict(Exception):
    """Another request with the same key committed first (raised inside the transaction)."""


def clean_key(key: str | None) -> str | None:
    """``None`` for no key; the key itself when it is 1–200 printable ASCII characters.

    Raises
    ------
    ValidationError
        ``code="idempotency_key_invalid"`` otherwise.
    """
    if key is None or key == "":
        return None
    if not _KEY.match(key):
        raise ValidationError(
            {
                "idempotency_key": ValidationError(
                    _(
                        "An idempotency key is 1 to 200 printable ASCII characters without "
                        "spaces (e.g. a UUID)."
                    ),
                    code="idempotency_key_invalid",
                )
            }
        )
    return key


def fingerprint(*parts) -> str:
    """SHA-256 of the canonical JSON of what a request asked for (files' SHA-256, choices)."""
    return sha256_of(parts, **canonical.AUDIT)


def replay(*, user, scope: str, key: str | None, fingerprint: str) -> int | None:
    """The id of the object an earlier request with this key made, or None.

    Raises
    ------
    ValidationError
        ``code="idempotency_key_reused"`` when the key was used for other content.
    """
    if key is None or not getattr(user, "pk", None):
        return None
    row = IdempotencyKey.objects.filter(user=user, scope=scope, key=key).first()
    if row is None:
        return None
    if row.fingerprint != fingerprint:
        raise ValidationError(
            {
                "idempotency_key": ValidationError(
                    _(
                        "This idempotency key was used for another upload (%(scope)s %(id)s, other "
                        "files or choices); send a new key."
                    )
                    % {"scope": scope, "id": row.object_id},
                    code="idempotency_key_reused",
                )
            }
        )
    return row.object_id


def claim(*, user, scope: str, key: str | None, fingerprint: str, object_id: int) -> None:
    """Record the key for the object made, in the caller's transaction.

    Raises
    ------
    IdempotencyConflict
        When a concurrent request with the same key has committed first (the caller's
        transaction must then roll back and :func:`replay` the key).
    """
    if key is None or not getattr(user, "pk", None):
        return
    try:
        with transaction.atomic():
            IdempotencyKey.objects.create(
                user=user, scope=scope, key=key, fingerprint=fingerprint, object_id=object_id
            )
    except IntegrityError as exc:
        raise IdempotencyConflict(key) from exc
