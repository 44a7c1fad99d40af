"""Bench runs, the raw files behind them, their analysis results and deterministic series.

Raw files and results are immutable once written: they are what certificates rest on.
"""

from __future__ import annotations

from django.conf import settings
from django.core.exceptions import ValidationError
from django.core.validators import MaxValueValidator, MinValueValidator
from django.db import models
from django.utils.translation import gettext_lazy as _

from dynerr_web.benches.models import Bench
from dynerr_web.core.jobs import Status, stalled_state  # re-exported: old imports keep working
from dynerr_web.devices.models import Device
from dynerr_web.seastates.models import BenchProgram, SeaStateProfile


class Method(models.TextChoices):
    SPECTRAL = "spectral", _("spectral (polyharmonic)")
    DETERMINISTIC = "deterministic", _("deterministic (harmonic)")


class ImmutableQuerySet(models.QuerySet):
    """Refuses ``update()``, ``bulk_update()``, ``delete()`` and ``bulk_create()``: they write
    rows without ``save()`` / ``delete()`` (which refuse changes) and without the audit
    signals."""

    def update(self, **kwargs):
        raise ValidationError(_("%(model)s rows are kept unchanged; update() is refused.")
                              % {"model": self.model._meta.verbose_name}, code="immutable")

    def bulk_update(self, objs, fields, batch_size=None):
        # Refused here, before bulk_update opens its transaction around update().
        return self.update()

    def delete(self):
        raise ValidationError(_("%(model)s rows are kept unchanged; delete() is refused.")
                              % {"model": self.model._meta.verbose_name}, code="immutable")

    def bulk_create(self, objs, *args, **kwargs):
        raise ValidationError(
            _(
                "%(model)s rows are made one by one with save(), so each "
                "leaves an audit entry; bulk_create() is refused."
            )
            % {"model": self.model._meta.verbose_name},
            code="bulk_create_refused",
        )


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

    file = models.FileField(upload_to=raw_file_path, max_length=300)
    original_name = models.CharField(max_length=255)
    size = models.BigIntegerField()
    sha256 = models.CharField(max_length=64, db_index=True)
    role = models.CharField(max_length=20, choices=Role.choices)
    uploaded_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, null=True, on_delete=models.PROTECT, related_name="+"
    )
    uploaded_at = models.DateTimeField(auto_now_add=True)
    # What the reader detected (format, columns, units, rate, rejected lines…).
    summary = models.JSONField(default=dict, blank=True)

    objects = ImmutableQuerySet.as_manager()

    class Meta:
        ordering = ["uploaded_at"]
        verbose_name = _("raw file")
        verbose_name_plural = _("raw files")

    def __str__(self) -> str:
        return f"{self.original_name} ({self.sha256[:12]})"

    def save(self, *args, **kwargs):
        if self.pk and not self._state.adding:
            raise ValidationError(_("Raw files are kept unchanged."), code="immutable")
        super().save(*args, **kwargs)

    def delete(self, *args, **kwargs):
        raise ValidationError(_("Raw files are kept unchanged."), code="immutable")


class BenchRun(models.Model):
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
    raw_files = models.ManyToManyField(RawFile, related_name="bench_runs", blank=True)
    # What the analysis was asked to do (method, max lag, band, latency compensation…).
    params = models.JSONField(_("analysis parameters"), default=dict, blank=True)
    status = models.CharField(
        _("status"), max_length=10, choices=Status.choices, default=Status.QUEUED, db_index=True
    )
    error = models.TextField(_("error"), blank=True)
    attempts = models.PositiveIntegerField(default=0)
    queued_at = models.DateTimeField(null=True, blank=True)
    started_at = models.DateTimeField(null=True, blank=True)
    # Written by the worker every DYNERR_HEARTBEAT_SECONDS while it analyses the run; a
    # "running" run whose heartbeat is older than DYNERR_STALE_RUN_SECONDS has lost its worker.
    heartbeat_at = models.DateTimeField(null=True, blank=True)
    finished_at = models.DateTimeField(null=True, blank=True)
    bench_in_calibration = models.BooleanField(_("bench in calibration"), null=True)
    motion_valid = models.BooleanField(_("bench motion within tolerance"), null=True)
    # Environmental conditions during the run (entered with the upload or recorded by an
    # operator); checked against the device model's limits (benchruns.environment).
    ambient_temperature_c = models.FloatField(
        _("ambient temperature, °C"), null=True, blank=True,
        validators=[MinValueValidator(-80.0), MaxValueValidator(100.0)])
    relative_humidity_pct = models.FloatField(
        _("relative humidity, %"), null=True, blank=True,
        validators=[MinValueValidator(0.0), MaxValueValidator(100.0)])
    supply_voltage_v = models.FloatField(
        _("supply voltage, V"), null=True, blank=True,
        validators=[MinValueValidator(0.0), MaxValueValidator(1000.0)])
    # Conditions read from the log's own columns (analysis.environment), per quantity:
    # {column, n, n_missing, mean, min, max}; the field above then holds the mean, and the
    # limits are checked on min and max.
    environment_log = models.JSONField(default=dict, blank=True)
    # Denormalised from the result for fast SQL aggregation on the dashboards.
    sigma_deg = models.FloatField(null=True, blank=True, db_index=True)
    mean_deg = models.FloatField(null=True, blank=True)
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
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

    @property
    def stalled(self) -> str:
        """``""``, or why the run is stuck: ``"worker_lost"`` (running, no heartbeat for
        ``DYNERR_STALE_RUN_SECONDS``) or ``"not_picked_up"`` (queued for longer than
        ``DYNERR_QUEUED_RESEND_SECONDS``). The sweep re-queues / re-sends such work."""
        return stalled_state(self, queued_field="queued_at")


class SharedLogJustification(models.Model):
    """A QA lead's reason why a run may be certified although its log is also another run's.

    It covers the runs named in ``other_run_ids`` when it was recorded; a later run sharing
    the log needs a new justification.
    """

    run = models.ForeignKey(BenchRun, on_delete=models.PROTECT,
                            related_name="shared_log_justifications")
    other_run_ids = models.JSONField(default=list)
    reason = models.TextField(_("reason"))
    recorded_by = models.ForeignKey(settings.AUTH_USER_MODEL, on_delete=models.PROTECT,
                                    related_name="+")
    recorded_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        ordering = ["-recorded_at", "-pk"]
        verbose_name = _("shared-log justification")
        verbose_name_plural = _("shared-log justifications")

    def __str__(self) -> str:
        return f"run {self.run_id} shares its log with {self.other_run_ids}"


class AnalysisResult(models.Model):
    """The immutable outcome of analysing one run (written once, in one transaction)."""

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
    created_at = models.DateTimeField(auto_now_add=True)

    objects = ImmutableQuerySet.as_manager()

    class Meta:
        verbose_name = _("analysis result")
        verbose_name_plural = _("analysis results")

    def __str__(self) -> str:
        return f"result of run {self.run_id}: σ={self.sigma_deg:.3f}°"

    def save(self, *args, **kwargs):
        if self.pk and not self._state.adding:
            raise ValidationError(_("Analysis results are immutable."), code="immutable")
        super().save(*args, **kwargs)

    def delete(self, *args, **kwargs):
        raise ValidationError(_("Analysis results are immutable."), code="immutable")


class DeterministicSeries(models.Model):
    """The classic test: one harmonic run per amplitude × period cell."""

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
    status = models.CharField(max_length=10, choices=Status.choices, default=Status.QUEUED)
    error = models.TextField(blank=True)
    attempts = models.PositiveIntegerField(default=0)
    started_at = models.DateTimeField(null=True, blank=True)
    heartbeat_at = models.DateTimeField(null=True, blank=True)
    finished_at = models.DateTimeField(null=True, blank=True)
    analysis_version = models.CharField(max_length=40, blank=True)
    # analysis.deterministic table: amplitudes, periods, cells, worst cell.
    table = models.JSONField(null=True, blank=True)
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        ordering = ["-tested_at"]
        verbose_name = _("deterministic series")
        verbose_name_plural = _("deterministic series")

    def __str__(self) -> str:
        return f"series {self.pk} · {self.device}"

    @property
    def stalled(self) -> str:
        """As :attr:`BenchRun.stalled` (queued since ``created_at``)."""
        return stalled_state(self, queued_field="created_at")


class HarmonicRun(models.Model):
    series = models.ForeignKey(DeterministicSeries, on_delete=models.PROTECT, related_name="runs")
    amplitude_deg = models.FloatField(_("amplitude, °"))
    period_s = models.FloatField(_("period, s"))
    raw_file = models.ForeignKey(RawFile, on_delete=models.PROTECT, related_name="harmonic_runs")
    rms_error_deg = models.FloatField(null=True, blank=True)
    gain = models.FloatField(null=True, blank=True)
    phase_lag_deg = models.FloatField(null=True, blank=True)

    class Meta:
        ordering = ["amplitude_deg", "period_s"]
        constraints = [
            models.UniqueConstraint(
                fields=["series", "amplitude_deg", "period_s"], name="uniq_harmonic_cell"
            ),
        ]

    def __str__(self) -> str:
        return f"±{self.amplitude_deg:g}° T={self.period_s:g} s"
