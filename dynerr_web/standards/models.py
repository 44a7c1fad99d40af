"""Reference standards as assets: each bench's reference sensor (and any other measuring
instrument used), its calibration certificates over time, the run → reference link frozen at
test time, and the impact reviews of a reference found out of tolerance (ISO/IEC 17025
§6.4, §6.5 and §7.10: reverse traceability)."""

from __future__ import annotations

import datetime as dt

from django.conf import settings
from django.db import models
from django.utils.translation import gettext_lazy as _

from dynerr_web.benches.models import Bench
from dynerr_web.benchruns.models import BenchRun
from dynerr_web.certificates.models import Certificate


class ReferenceStandard(models.Model):
    """One measuring instrument of the lab, identified by its serial number."""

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
    file = models.FileField(upload_to=calibration_file_path, max_length=300, blank=True)
    file_name = models.CharField(max_length=255, blank=True)
    file_size = models.BigIntegerField(null=True, blank=True)
    file_sha256 = models.CharField(max_length=64, blank=True, db_index=True)
    recorded_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.PROTECT, related_name="+"
    )
    recorded_at = models.DateTimeField(auto_now_add=True)

    class Meta:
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


class RunReference(models.Model):
    """The reference unit and calibration certificate a run was made with, frozen when the
    run is created (later certificates do not change it)."""

    run = models.ForeignKey(BenchRun, on_delete=models.PROTECT, related_name="reference_links")
    standard = models.ForeignKey(
        ReferenceStandard, on_delete=models.PROTECT, related_name="run_links"
    )
    calibration = models.ForeignKey(
        StandardCalibration,
        null=True,
        blank=True,
        on_delete=models.PROTECT,
        related_name="run_links",
    )
    in_calibration = models.BooleanField()
    frozen_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        ordering = ["run", "standard"]
        constraints = [
            models.UniqueConstraint(fields=["run", "standard"], name="uniq_run_reference")
        ]
        indexes = [models.Index(fields=["standard", "run"])]

    def __str__(self) -> str:
        return f"run {self.run_id} → {self.standard_id}"


class ImpactReview(models.Model):
    """The review of one certificate a reference found out of tolerance supported."""

    class Decision(models.TextChoices):
        NO_EFFECT = "no_effect", _("no effect on the result")
        RETEST = "retest", _("re-test the device")
        REVOKE = "revoke", _("revoke the certificate")

    standard = models.ForeignKey(
        ReferenceStandard, on_delete=models.PROTECT, related_name="impact_reviews"
    )
    certificate = models.ForeignKey(
        Certificate, on_delete=models.PROTECT, related_name="impact_reviews"
    )
    out_of_tolerance_since = models.DateField()
    decision = models.CharField(_("decision"), max_length=12, choices=Decision.choices)
    reason = models.TextField(_("reason"))
    reviewer = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.PROTECT, related_name="+"
    )
    signed_name = models.CharField(max_length=200)
    signed_at = models.DateTimeField()

    class Meta:
        ordering = ["-signed_at"]
        constraints = [
            models.UniqueConstraint(
                fields=["standard", "certificate", "out_of_tolerance_since"],
                name="uniq_impact_review",
            )
        ]
        verbose_name = _("impact review")
        verbose_name_plural = _("impact reviews")

    def __str__(self) -> str:
        return f"{self.standard_id} · {self.certificate_id} · {self.decision}"


class ReminderSent(models.Model):
    """One calibration reminder e-mail: which item, which due date, which stage (the lead
    days it was sent for), to whom. Unique per item, due date and stage, and per item and day,
    so the daily task never sends the same reminder twice."""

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
