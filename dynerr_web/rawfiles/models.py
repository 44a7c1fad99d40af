"""The raw files: uploaded logs kept byte for byte, with their SHA-256.

The model moved here from ``benchruns`` without touching the data: its table is still
``benchruns_rawfile`` (migration ``rawfiles.0001`` is state-only), and audit entries still
name it ``benchruns.rawfile`` (:attr:`RawFile.audit_label`), so a file's history stays one.
"""

from __future__ import annotations

from django.conf import settings
from django.core.exceptions import ValidationError
from django.db import models
from django.utils.translation import gettext_lazy as _

from dynerr_web.core.contentmac import content_mac
from dynerr_web.core.immutable import ImmutableQuerySet

__all__ = ["RawFile", "raw_file_path"]


def raw_file_path(instance: RawFile, filename: str) -> str:
    # Content-addressed: the path names the hash, so two uploads never overwrite each other.
    return f"raw/{instance.sha256[:2]}/{instance.sha256}/{filename}"


class RawFile(models.Model):
    """An uploaded log kept byte for byte, with its SHA-256."""

    class Role(models.TextChoices):
        LOG = "log", _("log (reference and device)")
        DEVICE_LOG = "device_log", _("device log")
        BENCH_LOG = "bench_log", _("bench log")
        REFERENCE_LOG = "reference_log", _("reference instrument log")
        HARMONIC_LOG = "harmonic_log", _("harmonic run log")

    #: The model's name in the audit trail (and its integrity checks) since before it moved
    #: to this app: entries already written, and their hashes, name it so.
    audit_label = "benchruns.rawfile"

    file = models.FileField(upload_to=raw_file_path, max_length=300)
    original_name = models.CharField(max_length=255)
    size = models.BigIntegerField()
    sha256 = models.CharField(max_length=64, db_index=True)
    # HMAC of sha256 and size under a key the database never holds (core.contentmac),
    # written by save(): a file and its recorded hash rewritten together fail it.
    content_mac = models.CharField(max_length=64, blank=True, default="")
    role = models.CharField(max_length=20, choices=Role.choices)
    uploaded_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, null=True, on_delete=models.PROTECT, related_name="+"
    )
    uploaded_at = models.DateTimeField(auto_now_add=True)
    # What the reader detected (format, columns, units, rate, rejected lines…).
    summary = models.JSONField(default=dict, blank=True)

    objects = ImmutableQuerySet.as_manager()

    class Meta:
        # The table keeps the name it had in benchruns (the append-only triggers name it).
        db_table = "benchruns_rawfile"
        ordering = ["uploaded_at"]
        verbose_name = _("raw file")
        verbose_name_plural = _("raw files")

    def __str__(self) -> str:
        return f"{self.original_name} ({self.sha256[:12]})"

    def expected_mac(self) -> str:
        """The ``content_mac`` this row's ``sha256`` and ``size`` call for."""
        return content_mac(self.audit_label, self.sha256, f"size={self.size}")

    def save(self, *args, **kwargs):
        if self.pk and not self._state.adding:
            raise ValidationError(_("Raw files are kept unchanged."), code="immutable")
        self.content_mac = self.expected_mac()
        super().save(*args, **kwargs)

    def delete(self, *args, **kwargs):
        raise ValidationError(_("Raw files are kept unchanged."), code="immutable")
