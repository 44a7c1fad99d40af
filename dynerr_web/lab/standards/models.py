"""Reference standards as assets: each bench's reference sensor (and any other measuring
instrument used), its calibration certificates over time. The run → reference link frozen at
test time (``testing``: ``RunReference``) and the impact reviews of a reference found out of
tolerance (``certification``: ``ImpactReview``) live with what they link (ISO/IEC 17025 §6.4,
§6.5 and §7.10: reverse traceability)."""

from __future__ import annotations

import datetime as dt

from django.conf import settings
from django.db import models
from django.utils.translation import gettext_lazy as _

from dynerr_web.lab.benches.models import Bench


class ReferenceStandard(models.Model):
    """One measuring instrument of the lab, identified by its serial number."""

    audit_label = "standards.referencestandard"  # the label the audit trail stores (kept)

    class Kind(models.TextChoices):
        BENCH_REFERENCE = "bench_reference", _("bench reference sensor")
        INSTRUMENT = "instrument", _("other measuring instrument")

    code = models.SlugField(_("code"), max_length=60, unique=True)
    name = models.CharField(_("name"), max_length=200)
    manufacturer = models.CharField(_("manufacturer"), max_length=120, blank=True)
    model_name = models.CharField(_("model"), max_length=120, blank=True)
    serial = models.CharField(_("serial number"), max_length=100, blank=True)
    kind = models.CharField(
        _("kind"), max_length=20, choices=Kind.choices, default=Kind.BENCH_REFERENCE
    )
    bench = models.ForeignKey(
        Bench,
        null=True,
        blank=True,
        on_delete=models.PROTECT,
        related_name="standards",
        verbose_name=_("bench"),
    )
    active = models.BooleanField(_("in use"), default=True)
    # Reverse traceability: the day since which the reference was out of tolerance.
    out_of_tolerance_since = models.DateField(_("out of tolerance since"), null=True, blank=True)
    out_of_tolerance_reason = models.TextField(_("why out of tolerance"), blank=True)
    out_of_tolerance_marked_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.PROTECT, related_name="+"
    )
    out_of_tolerance_marked_at = models.DateTimeField(null=True, blank=True)
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        db_table = "standards_referencestandard"
        ordering = ["code"]
        verbose_name = _("reference standard")
        verbose_name_plural = _("reference standards")

    def __str__(self) -> str:
        return f"{self.code} ({self.serial})" if self.serial else self.code


def calibration_file_path(instance: StandardCalibration, filename: str) -> str:
    # Content-addressed like raw logs: the path names the hash.
    return f"calibrations/{instance.file_sha256[:2]}/{instance.file_sha256}/{filename}"


class StandardCalibration(models.Model):
    """One calibration certificate of a reference standard (kept unchanged once recorded)."""

    audit_label = "standards.standardcalibration"  # the label the audit trail stores (kept)

    standard = models.ForeignKey(
        ReferenceStandard,
        on_delete=models.PROTECT,
        related_name="calibrations",
        verbose_name=_("standard"),
    )
    certificate_number = models.CharField(_("certificate number"), max_length=100, blank=True)
    issuer = models.CharField(_("issued by"), max_length=200, blank=True)
    # None only for calibrations migrated from a bench that did not state the date.
    calibrated_on = models.DateField(_("calibrated on"), null=True, blank=True)
    due_on = models.DateField(_("calibration due"))
    uncertainty_deg = models.FloatField(_("expanded uncertainty, °"), null=True, blank=True)
    uncertainty_k = models.FloatField(_("coverage factor k"), default=2.0)
    # The angle result the certificate states with U (filled by a DCC import; a manual record
    # leaves it empty).
    value_deg = models.FloatField(_("stated value, °"), null=True, blank=True)
    value_quantity = models.CharField(_("stated quantity"), max_length=200, blank=True)
    file = models.FileField(upload_to=calibration_file_path, max_length=300, blank=True)
    file_name = models.CharField(max_length=255, blank=True)
    file_size = models.BigIntegerField(null=True, blank=True)
    file_sha256 = models.CharField(max_length=64, blank=True, db_index=True)
    recorded_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.PROTECT, related_name="+"
    )
    recorded_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        db_table = "standards_standardcalibration"
        ordering = ["standard", "-due_on"]
        verbose_name = _("calibration certificate")
        verbose_name_plural = _("calibration certificates")

    def __str__(self) -> str:
        return f"{self.standard.code} · {self.certificate_number or '—'} · {self.due_on}"

    def covers(self, on: dt.date) -> bool:
        """True when ``on`` lies within [calibrated_on, due_on]."""
        if self.calibrated_on and on < self.calibrated_on:
            return False
        return on <= self.due_on


class ReminderSent(models.Model):
    """One calibration reminder e-mail: which item, which due date, which stage (the lead
    days it was sent for), to whom. Unique per item, due date and stage, and per item and day,
    so the daily task never sends the same reminder twice."""

    audit_label = "standards.remindersent"  # the label the audit trail stores (kept)

    class Kind(models.TextChoices):
        BENCH = "bench", _("bench")
        STANDARD = "standard", _("reference standard")

    kind = models.CharField(max_length=10, choices=Kind.choices)
    object_pk = models.PositiveIntegerField()
    label = models.CharField(max_length=200)
    due_on = models.DateField()
    lead_days = models.PositiveIntegerField()
    sent_on = models.DateField()
    sent_at = models.DateTimeField(auto_now_add=True)
    recipients = models.TextField()

    class Meta:
        db_table = "standards_remindersent"
        ordering = ["-sent_at"]
        constraints = [
            models.UniqueConstraint(
                fields=["kind", "object_pk", "due_on", "lead_days"], name="uniq_reminder_stage"
            ),
            models.UniqueConstraint(
                fields=["kind", "object_pk", "sent_on"], name="uniq_reminder_day"
            ),
        ]
        verbose_name = _("reminder sent")
        verbose_name_plural = _("reminders sent")

    def __str__(self) -> str:
        return f"{self.kind} {self.label} due {self.due_on} ({self.lead_days} d)"
