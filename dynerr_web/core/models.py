"""The audit trail: one append-only, hash-chained row per change of a domain record."""

from __future__ import annotations

import hashlib
import hmac

from django.conf import settings
from django.db import models
from django.utils.translation import gettext_lazy as _

from . import canonical
from .canonical import canonical_json


class AuditEntryQuerySet(models.QuerySet):
    def update(self, **kwargs):
        raise PermissionError("audit entries are append-only")

    def delete(self):
        raise PermissionError("audit entries are append-only")


class AuditEntry(models.Model):
    class Action(models.TextChoices):
        CREATE = "create", _("create")
        UPDATE = "update", _("update")
        DELETE = "delete", _("delete")
        EVENT = "event", _("event")

    seq = models.BigAutoField(primary_key=True)
    at = models.DateTimeField(db_index=True)
    actor = models.ForeignKey(
        settings.AUTH_USER_MODEL,
        null=True,
        blank=True,
        on_delete=models.SET_NULL,
        related_name="+",
        db_constraint=False,
    )
    actor_username = models.CharField(max_length=150, blank=True)
    action = models.CharField(max_length=10, choices=Action.choices)
    model = models.CharField(max_length=100, db_index=True)  # app_label.modelname
    object_pk = models.CharField(max_length=64, db_index=True)
    object_repr = models.CharField(max_length=300, blank=True)
    changes = models.JSONField(default=dict)  # {"field": [old, new]} or {"event": ..., ...}
    reason = models.TextField(blank=True)
    prev_hash = models.CharField(max_length=64)
    hash = models.CharField(max_length=64, unique=True)
    # HMAC-SHA256 of ``hash`` with settings.AUDIT_HMAC_KEY (a key the database never holds):
    # a chain rewritten and re-hashed without the key fails it. Empty on entries written
    # before the key was introduced (core 0004); the hash does not cover it.
    mac = models.CharField(max_length=64, blank=True, default="")

    objects = AuditEntryQuerySet.as_manager()

    class Meta:
        ordering = ["seq"]
        indexes = [models.Index(fields=["model", "object_pk", "seq"])]
        verbose_name = _("audit entry")
        verbose_name_plural = _("audit entries")

    def __str__(self) -> str:
        who = self.actor_username or "system"
        return f"#{self.seq} {self.at:%Y-%m-%d %H:%M} {who} {self.action} {self.model}"

    def payload(self) -> dict:
        """The fields the hash covers, in a canonical form."""
        return {
            "at": self.at.isoformat(),
            "actor": self.actor_username,
            "action": self.action,
            "model": self.model,
            "object_pk": self.object_pk,
            "object_repr": self.object_repr,
            "changes": self.changes,
            "reason": self.reason,
        }

    def compute_mac(self) -> str:
        return self.mac_of(self.hash)

    @staticmethod
    def mac_of(entry_hash: str, key: str | bytes | None = None) -> str:
        """``HMAC-SHA256(AUDIT_HMAC_KEY, "dynerr-audit-mac/1:" + hash)``, hex."""
        if key is None:
            key = settings.AUDIT_HMAC_KEY
        if isinstance(key, str):
            key = key.encode()
        return hmac.new(
            key, b"dynerr-audit-mac/1:" + entry_hash.encode(), hashlib.sha256
        ).hexdigest()

    def compute_hash(self) -> str:
        return self.hash_of(self.prev_hash, self.payload())

    @staticmethod
    def hash_of(prev_hash: str, payload: dict) -> str:
        """``sha256(prev_hash + canonical JSON of payload)``, hex: the chain's link.

        The canonical JSON has sorted keys and no spaces (:func:`.canonical.canonical_json`
        with :data:`.canonical.AUDIT`: ``json.dumps(..., sort_keys=True,
        separators=(",", ":"), default=str)``), so an export can be re-hashed anywhere.
        """
        body = canonical_json(payload, **canonical.AUDIT)
        return hashlib.sha256(prev_hash.encode() + body).hexdigest()

    def save(self, *args, **kwargs):
        if self.pk is not None and not self._state.adding:
            raise PermissionError("audit entries are append-only")
        super().save(*args, **kwargs)

    def delete(self, *args, **kwargs):
        raise PermissionError("audit entries are append-only")


class AuditCapture(models.Model):
    """One row change of an audited table, written by a PostgreSQL trigger (core.capture).

    ``entry_seq`` is the audit entry that records it (the application's, or one written by
    the reconciliation for a bulk or raw-SQL change); 0 when there was nothing to record;
    null until reconciled. A trigger refuses any other UPDATE and every DELETE.
    """

    id = models.BigAutoField(primary_key=True)
    at = models.DateTimeField()
    table_name = models.CharField(max_length=100)
    op = models.CharField(max_length=1)  # I | U | D
    row_pk = models.CharField(max_length=100)
    model = models.CharField(max_length=100)  # app_label.modelname of the audit entry
    object_pk = models.CharField(max_length=100)
    action = models.CharField(max_length=10)
    old_row = models.JSONField(null=True, blank=True)
    new_row = models.JSONField(null=True, blank=True)
    backend_pid = models.IntegerField()
    txid = models.BigIntegerField()
    db_user = models.CharField(max_length=100)
    from_capture = models.BooleanField(default=False)
    entry_seq = models.BigIntegerField(null=True, blank=True)

    class Meta:
        ordering = ["id"]
        indexes = [
            models.Index(fields=["backend_pid", "id"]),
            models.Index(fields=["table_name", "row_pk", "backend_pid"]),
            models.Index(fields=["entry_seq"]),
        ]
        verbose_name = _("captured database change")
        verbose_name_plural = _("captured database changes")

    def __str__(self) -> str:
        return f"capture #{self.id} {self.op} {self.table_name} {self.row_pk}"


class IdempotencyKey(models.Model):
    """A client's ``Idempotency-Key`` (API header, or the hidden token of an upload form)
    bound to what its first request made, so a retried POST returns that object instead of a
    duplicate.

    ``scope`` names the kind of object (``benchruns.benchrun``, ``benchruns.deterministicseries``,
    ``references.seatrialreference``); ``fingerprint`` is the SHA-256 of what was uploaded
    (the files' hashes and the choices), so the same key with other content is refused.
    """

    user = models.ForeignKey(settings.AUTH_USER_MODEL, on_delete=models.CASCADE, related_name="+")
    scope = models.CharField(max_length=60)
    key = models.CharField(max_length=200)
    fingerprint = models.CharField(max_length=64)
    object_id = models.BigIntegerField()
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        constraints = [
            models.UniqueConstraint(fields=["user", "scope", "key"], name="uniq_idempotency_key"),
        ]
        verbose_name = _("idempotency key")
        verbose_name_plural = _("idempotency keys")

    def __str__(self) -> str:
        return f"{self.scope} {self.key} → {self.object_id}"
