"""Bench runs, their analysis results and deterministic series (the raw files behind them are
:mod:`dynerr_web.rawfiles`).

Results, like raw files, are immutable once written: they are what certificates rest on.
"""

from __future__ import annotations

from django.conf import settings
from django.core.exceptions import ValidationError
from django.core.validators import MaxValueValidator, MinValueValidator
from django.db import models
from django.urls import reverse
from django.utils.translation import gettext_lazy as _

from dynerr_web.core.contentmac import content_mac
from dynerr_web.core.immutable import ImmutableQuerySet
from dynerr_web.core.jobs import AnalysisJob, Status, stalled_state  # noqa: F401  (re-exported)
from dynerr_web.lab.benches.models import Bench
from dynerr_web.lab.seastates.models import BenchProgram, SeaStateProfile
from dynerr_web.lab.standards.models import ReferenceStandard, StandardCalibration
from dynerr_web.rawfiles.models import RawFile, RawFileLink
from dynerr_web.registry.models import Device


class Method(models.TextChoices):
    SPECTRAL = "spectral", _("spectral (polyharmonic)")
    DETERMINISTIC = "deterministic", _("deterministic (harmonic)")


class BenchRun(AnalysisJob):
    audit_label = "benchruns.benchrun"  # the label the audit trail stores (kept)

    queued_field = "queued_at"

    device = models.ForeignKey(
        Device, on_delete=models.PROTECT, related_name="bench_runs", verbose_name=_("device")
    )
    bench = models.ForeignKey(
        Bench, on_delete=models.PROTECT, related_name="bench_runs", verbose_name=_("bench")
    )
    program = models.ForeignKey(
        BenchProgram,
        null=True,
        blank=True,
        on_delete=models.PROTECT,
        related_name="bench_runs",
        verbose_name=_("program"),
    )
    profile = models.ForeignKey(
        SeaStateProfile,
        null=True,
        blank=True,
        on_delete=models.PROTECT,
        related_name="bench_runs",
        verbose_name=_("profile"),
    )
    method = models.CharField(
        _("method"), max_length=20, choices=Method.choices, default=Method.SPECTRAL
    )
    heading = models.BooleanField(_("heading (wraps at 360°)"), default=False)
    operator = models.ForeignKey(
        settings.AUTH_USER_MODEL,
        on_delete=models.PROTECT,
        related_name="bench_runs",
        verbose_name=_("operator"),
    )
    tested_at = models.DateTimeField(_("tested at"), db_index=True)
    # Each file with the name and role it has for this run (BenchRunRawFile, not RawFile).
    raw_files: models.ManyToManyField[RawFile, BenchRunRawFile] = models.ManyToManyField(
        "rawfiles.RawFile", through="BenchRunRawFile", related_name="bench_runs", blank=True
    )
    # What the analysis was asked to do (method, max lag, band, latency compensation…).
    params = models.JSONField(_("analysis parameters"), default=dict, blank=True)
    # The job fields (error, attempts, started_at, heartbeat_at, finished_at) come from
    # AnalysisJob; a run's status is also indexed on its own (the run lists filter by it).
    status = models.CharField(
        _("status"), max_length=10, choices=Status.choices, default=Status.QUEUED, db_index=True
    )
    queued_at = models.DateTimeField(null=True, blank=True)
    bench_in_calibration = models.BooleanField(_("bench in calibration"), null=True)
    motion_valid = models.BooleanField(_("bench motion within tolerance"), null=True)
    # Environmental conditions during the run (entered with the upload or recorded by an
    # operator); checked against the device model's limits (benchruns.environment).
    ambient_temperature_c = models.FloatField(
        _("ambient temperature, °C"),
        null=True,
        blank=True,
        validators=[MinValueValidator(-80.0), MaxValueValidator(100.0)],
    )
    relative_humidity_pct = models.FloatField(
        _("relative humidity, %"),
        null=True,
        blank=True,
        validators=[MinValueValidator(0.0), MaxValueValidator(100.0)],
    )
    supply_voltage_v = models.FloatField(
        _("supply voltage, V"),
        null=True,
        blank=True,
        validators=[MinValueValidator(0.0), MaxValueValidator(1000.0)],
    )
    # Conditions read from the log's own columns (analysis.environment), per quantity:
    # {column, n, n_missing, mean, min, max}; the field above then holds the mean, and the
    # limits are checked on min and max.
    environment_log = models.JSONField(default=dict, blank=True)
    # Denormalised from the result for fast SQL aggregation on the dashboards.
    sigma_deg = models.FloatField(null=True, blank=True, db_index=True)
    mean_deg = models.FloatField(null=True, blank=True)
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        db_table = "benchruns_benchrun"
        ordering = ["-tested_at"]
        indexes = [
            models.Index(fields=["device", "-tested_at"]),
            models.Index(fields=["bench", "tested_at"]),
            models.Index(fields=["operator", "tested_at"]),
            models.Index(fields=["status", "started_at"]),
        ]
        verbose_name = _("bench run")
        verbose_name_plural = _("bench runs")

    def __str__(self) -> str:
        return f"run {self.pk} · {self.device}"

    def event_payload(self) -> tuple[str, dict]:
        """``("bench_run", data)``: the object of an event about this run (``core.events``)."""
        site = settings.SITE_URL.rstrip("/")
        return "bench_run", {
            "id": self.pk,
            "status": self.status,
            "device": str(self.device),
            "device_serial": self.device.serial,
            "bench": self.bench.code,
            "tested_at": self.tested_at.isoformat(),
            "sigma_deg": self.sigma_deg,
            "error": self.error or None,
            "url": site + reverse("benchruns:run_detail", args=[self.pk]),
        }


class BenchRunRawFile(RawFileLink):
    """A run's raw file with its own name and role (the table of the former automatic
    many-to-many ``raw_files``, with the link's columns added)."""

    audit_label = "benchruns.benchrunrawfile"  # the label the audit trail stores (kept)

    run = models.ForeignKey(
        BenchRun, on_delete=models.CASCADE, db_column="benchrun_id", related_name="file_links"
    )
    raw_file = models.ForeignKey(
        RawFile, on_delete=models.CASCADE, db_column="rawfile_id", related_name="bench_run_links"
    )

    class Meta:
        db_table = "benchruns_benchrun_raw_files"
        unique_together = [("run", "raw_file")]
        ordering = ["pk"]
        verbose_name = _("raw file of a run")
        verbose_name_plural = _("raw files of runs")


class SharedLogJustification(models.Model):
    """A QA lead's reason why a run may be certified although its log is also another run's.

    It covers the runs named in ``other_run_ids`` when it was recorded; a later run sharing
    the log needs a new justification.
    """

    audit_label = "benchruns.sharedlogjustification"  # the label the audit trail stores (kept)

    run = models.ForeignKey(
        BenchRun, on_delete=models.PROTECT, related_name="shared_log_justifications"
    )
    other_run_ids = models.JSONField(default=list)
    reason = models.TextField(_("reason"))
    recorded_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.PROTECT, related_name="+"
    )
    recorded_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        db_table = "benchruns_sharedlogjustification"
        ordering = ["-recorded_at", "-pk"]
        verbose_name = _("shared-log justification")
        verbose_name_plural = _("shared-log justifications")

    def __str__(self) -> str:
        return f"run {self.run_id} shares its log with {self.other_run_ids}"


class AnalysisResult(models.Model):
    """The immutable outcome of analysing one run (written once, in one transaction)."""

    audit_label = "benchruns.analysisresult"  # the label the audit trail stores (kept)

    run = models.OneToOneField(BenchRun, on_delete=models.PROTECT, related_name="result")
    analysis_version = models.CharField(max_length=40)
    params = models.JSONField(default=dict)
    sigma_deg = models.FloatField()
    mean_deg = models.FloatField()
    rms_deg = models.FloatField()
    sigma_time_deg = models.FloatField()
    sigma_ci_low_deg = models.FloatField()
    sigma_ci_high_deg = models.FloatField()
    dof = models.FloatField()
    n = models.PositiveIntegerField()
    fs_hz = models.FloatField()
    duration_s = models.FloatField()
    # analysis Evaluation.to_dict(arrays=False): bands, findings, latency, response summary…
    summary = models.JSONField()
    # Display-sized curves (log-binned PSD, min/max-decimated series, correlation, H, motion).
    curves = models.JSONField(default=dict)
    motion_check = models.JSONField(null=True, blank=True)
    content_sha256 = models.CharField(max_length=64)
    # HMAC of the run and content_sha256 under a key the database never holds
    # (core.contentmac): a row rewritten with a recomputed plain hash fails it. Written by
    # save(); filled for older rows by migration benchruns 0007.
    content_mac = models.CharField(max_length=64, blank=True, default="")
    created_at = models.DateTimeField(auto_now_add=True)

    objects = ImmutableQuerySet.as_manager()
    MAC_KIND = "benchruns.analysisresult"

    class Meta:
        db_table = "benchruns_analysisresult"
        verbose_name = _("analysis result")
        verbose_name_plural = _("analysis results")

    def __str__(self) -> str:
        return f"result of run {self.run_id}: σ={self.sigma_deg:.3f}°"

    def expected_mac(self) -> str:
        """The ``content_mac`` this row's run and ``content_sha256`` call for."""
        return content_mac(self.MAC_KIND, f"run={self.run_id}", self.content_sha256)

    def save(self, *args, **kwargs):
        if self.pk and not self._state.adding:
            raise ValidationError(_("Analysis results are immutable."), code="immutable")
        self.content_mac = self.expected_mac()
        super().save(*args, **kwargs)

    def delete(self, *args, **kwargs):
        raise ValidationError(_("Analysis results are immutable."), code="immutable")


class DeterministicSeries(AnalysisJob):
    """The classic test: one harmonic run per amplitude × period cell."""

    audit_label = "benchruns.deterministicseries"  # the label the audit trail stores (kept)

    device = models.ForeignKey(
        Device,
        on_delete=models.PROTECT,
        related_name="deterministic_series",
        verbose_name=_("device"),
    )
    bench = models.ForeignKey(
        Bench,
        on_delete=models.PROTECT,
        related_name="deterministic_series",
        verbose_name=_("bench"),
    )
    operator = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.PROTECT, related_name="deterministic_series"
    )
    tested_at = models.DateTimeField(_("tested at"))
    heading = models.BooleanField(default=False)
    # The job fields (status, error, attempts, started/heartbeat/finished) from AnalysisJob.
    analysis_version = models.CharField(max_length=40, blank=True)
    # analysis.deterministic table: amplitudes, periods, cells, worst cell.
    table = models.JSONField(null=True, blank=True)
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        db_table = "benchruns_deterministicseries"
        ordering = ["-tested_at"]
        verbose_name = _("deterministic series")
        verbose_name_plural = _("deterministic series")

    def __str__(self) -> str:
        return f"series {self.pk} · {self.device}"


class HarmonicRun(models.Model):
    audit_label = "benchruns.harmonicrun"  # the label the audit trail stores (kept)

    series = models.ForeignKey(DeterministicSeries, on_delete=models.PROTECT, related_name="runs")
    amplitude_deg = models.FloatField(_("amplitude, °"))
    period_s = models.FloatField(_("period, s"))
    raw_file = models.ForeignKey(
        "rawfiles.RawFile", on_delete=models.PROTECT, related_name="harmonic_runs"
    )
    # The name this cell's log was uploaded under (the bytes may be stored under another's).
    file_name = models.CharField(max_length=255, blank=True, default="")
    rms_error_deg = models.FloatField(null=True, blank=True)
    gain = models.FloatField(null=True, blank=True)
    phase_lag_deg = models.FloatField(null=True, blank=True)

    class Meta:
        db_table = "benchruns_harmonicrun"
        ordering = ["amplitude_deg", "period_s"]
        constraints = [
            models.UniqueConstraint(
                fields=["series", "amplitude_deg", "period_s"], name="uniq_harmonic_cell"
            ),
        ]

    def __str__(self) -> str:
        return f"±{self.amplitude_deg:g}° T={self.period_s:g} s"

    @property
    def name(self) -> str:
        """The name of this cell's log as uploaded for it."""
        return self.file_name or self.raw_file.original_name


class RunReference(models.Model):
    """The reference unit and calibration certificate a run was made with, frozen when the
    run is created (later certificates do not change it)."""

    audit_label = "standards.runreference"  # the label the audit trail stores (kept)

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
        db_table = "standards_runreference"
        ordering = ["run", "standard"]
        constraints = [
            models.UniqueConstraint(fields=["run", "standard"], name="uniq_run_reference")
        ]
        indexes = [models.Index(fields=["standard", "run"])]

    def __str__(self) -> str:
        return f"run {self.run_id} → {self.standard_id}"
