"""The raw files: uploaded logs kept byte for byte, with their SHA-256.

The model moved here from ``benchruns`` without touching the data: its table is still
``benchruns_rawfile`` (migration ``rawfiles.0001`` is state-only), and audit entries still
name it ``benchruns.rawfile`` (:attr:`RawFile.audit_label`), so a file's history stays one.
"""

from __future__ import annotations

from django.conf import settings
from django.core.exceptions import ValidationError
from django.db import models
from django.utils import timezone
from django.utils.translation import gettext_lazy as _

from dynerr_web.core.contentmac import content_mac
from dynerr_web.core.immutable import ImmutableQuerySet

__all__ = ["RawFile", "RawFileLink", "raw_file_path"]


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
    # The name and role of the upload that first stored these bytes. A run or a sea trial
    # names its files by its own link rows (:class:`RawFileLink`), never by these.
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


class RawFileLink(models.Model):
    """What one run, or one sea trial, calls a stored file: its own name and role.

    Raw files are content-addressed (one :class:`RawFile` per content), but a run's files are
    its own: the same bytes may be the bench log of several runs and a sea trial's reference
    log at once, each with the name it was uploaded under and the role it plays there. The
    concrete links (``benchruns.BenchRunRawFile``, ``references.SeaTrialRawFile``) are the
    ``through`` tables of the owners' ``raw_files`` and add the owner and ``raw_file`` keys.

    A link written without a name or role (``raw_files.add(raw)`` without
    ``through_defaults``) shows the file's first name and role (:attr:`name`,
    :attr:`file_role`).
    """

    role = models.CharField(max_length=20, choices=RawFile.Role.choices, blank=True, default="")
    original_name = models.CharField(max_length=255, blank=True, default="")
    uploaded_at = models.DateTimeField(default=timezone.now)
    uploaded_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.PROTECT, related_name="+"
    )

    # declared by each concrete link (its column is rawfile_id, its related name the owner's)
    raw_file: models.ForeignKey[RawFile, RawFile]

    class Meta:
        abstract = True

    def __str__(self) -> str:
        return f"{self.name} ({self.sha256[:12]})"

    @property
    def name(self) -> str:
        """The name this owner uploaded the file under."""
        return self.original_name or self.raw_file.original_name

    @property
    def file_role(self) -> str:
        """The role the file plays for this owner (a :class:`RawFile.Role` value)."""
        return self.role or self.raw_file.role

    def get_file_role_display(self) -> str:
        return str(RawFile.Role(self.file_role).label)

    @property
    def size(self) -> int:
        return self.raw_file.size

    @property
    def sha256(self) -> str:
        return self.raw_file.sha256

    @property
    def summary(self) -> dict:
        return self.raw_file.summary
