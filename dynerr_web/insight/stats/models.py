"""The statistics app's one table: the counting runs, flattened, kept by ``maintenance``.

The dashboards read every counting run of a filter; joining runs, devices, certificates and
ranking them at each request made the page grow with the data (519 ms at 10 000 devices /
50 000 runs). :class:`CountingRun` holds one row per counting run (see
:mod:`dynerr_web.insight.stats.selectors` for which runs count) with the columns the figures group
and filter on, whether an issued certificate rests on it and the device's *deciding* run over
all its counting runs. It is derived data: :mod:`dynerr_web.insight.stats.maintenance` rewrites a
device's rows whenever one of its runs, its certificates or the device itself is saved or
deleted (signals registered in :class:`~dynerr_web.insight.apps.InsightConfig`), in the same
transaction, so the table always equals a from-scratch computation (``rebuild()``).
"""

from django.conf import settings
from django.db import models
from django.utils.translation import gettext_lazy as _

from dynerr_web.core.jobs import AnalysisJob
from dynerr_web.lab.benches.models import Bench
from dynerr_web.lab.seastates.models import SeaStateProfile
from dynerr_web.registry.models import Device, DeviceModel, ProductionBatch
from dynerr_web.testing.benchruns.models import BenchRun


class CountingRun(models.Model):
    """One counting run with its device's model and batch (derived; never edit by hand)."""

    audit_label = "stats.countingrun"  # the label the audit trail stores (kept)

    run = models.OneToOneField(
        BenchRun, primary_key=True, on_delete=models.CASCADE, related_name="+"
    )
    device = models.ForeignKey(Device, on_delete=models.CASCADE, related_name="+")
    device_model = models.ForeignKey(DeviceModel, on_delete=models.CASCADE, related_name="+")
    batch = models.ForeignKey(
        ProductionBatch, null=True, on_delete=models.CASCADE, related_name="+"
    )
    profile = models.ForeignKey(
        SeaStateProfile, null=True, on_delete=models.CASCADE, related_name="+"
    )
    bench = models.ForeignKey(Bench, on_delete=models.CASCADE, related_name="+")
    operator = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.CASCADE, related_name="+"
    )
    tested_at = models.DateTimeField()
    sigma_deg = models.FloatField()
    mean_deg = models.FloatField(null=True)
    #: An issued certificate rests on the run (a run has at most one).
    certified = models.BooleanField(default=False)
    #: That certificate's verdict ("" when none).
    certificate_verdict = models.CharField(max_length=20, blank=True)
    #: The device's deciding run over all its counting runs (certified first, then latest).
    deciding = models.BooleanField(default=False)
    #: The run's verdict in the statistics: ``pass``, ``fail`` or ``no_tolerance`` — the issued
    #: certificate's, else the run's standing against the applicable tolerance
    #: (``certificates.standing``: the one definition of "passed", conditions included).
    verdict = models.CharField(max_length=20, default="")

    class Meta:
        db_table = "stats_countingrun"
        indexes = [
            models.Index(fields=["device_model", "profile"], name="stats_cr_model_profile"),
            models.Index(fields=["tested_at"], name="stats_cr_tested_at"),
            models.Index(fields=["device", "deciding"], name="stats_cr_device_deciding"),
            # The deciding rows with every column the dashboards read: an index-only scan of
            # one row per device instead of a scan of every counting run (1 M runs: 590 →
            # 12 ms).
            models.Index(
                fields=[
                    "device_model",
                    "profile",
                    "batch",
                    "device",
                    "run",
                    "bench",
                    "tested_at",
                    "sigma_deg",
                    "mean_deg",
                    "certified",
                    "certificate_verdict",
                    "verdict",
                ],
                condition=models.Q(deciding=True),
                name="stats_cr_deciding_rows",
            ),
        ]

    def __str__(self) -> str:
        return f"counting run {self.run_id}"


class RunTally(models.Model):
    """The runs of one device model, batch, profile and bench, counted (derived; never edit).

    Two kinds of figure, each exactly what a scan of the runs gives: the runs by state (all methods:
    the dashboard's run counts) and the counting runs with their verdicts and σ sums (the
    bench-by-bench comparison). :mod:`dynerr_web.insight.stats.maintenance` rewrites the rows of a
    batch whenever :class:`CountingRun` is rewritten for one of its devices, and the rows of a
    device model when one of its tolerances changes, so the table always equals
    ``computed_tallies()``. The dashboards read it when the filter restricts only what the key holds
    (model, batch, profile, bench); an operator or a date range reads the runs.
    """

    audit_label = "stats.runtally"  # the label the audit trail stores (kept)

    device_model = models.ForeignKey(DeviceModel, on_delete=models.CASCADE, related_name="+")
    batch = models.ForeignKey(
        ProductionBatch, null=True, on_delete=models.CASCADE, related_name="+"
    )
    profile = models.ForeignKey(
        SeaStateProfile, null=True, on_delete=models.CASCADE, related_name="+"
    )
    bench = models.ForeignKey(Bench, on_delete=models.CASCADE, related_name="+")
    #: Runs by state (``selectors.RunCounts``).
    runs = models.IntegerField(default=0)
    counting = models.IntegerField(default=0)
    excluded = models.IntegerField(default=0)
    in_progress = models.IntegerField(default=0)
    failed_analysis = models.IntegerField(default=0)
    #: The counting runs by verdict, and Σσ, Σσ², min σ, max σ over them (None without one).
    passed = models.IntegerField(default=0)
    failed = models.IntegerField(default=0)
    no_tolerance = models.IntegerField(default=0)
    sigma_sum = models.FloatField(null=True)
    sigma_sq_sum = models.FloatField(null=True)
    sigma_min = models.FloatField(null=True)
    sigma_max = models.FloatField(null=True)

    class Meta:
        db_table = "stats_runtally"
        indexes = [
            models.Index(
                fields=["device_model", "profile", "bench"], name="stats_rt_model_profile_bench"
            ),
        ]

    def __str__(self) -> str:
        return f"runs of {self.device_model_id}/{self.batch_id}/{self.profile_id}/{self.bench_id}"


class Disposition(models.TextChoices):
    OPEN = "open", _("open")
    USE_AS_IS = "use_as_is", _("use as is")
    REWORK = "rework", _("rework")
    SCRAP = "scrap", _("scrap")
    RETEST = "retest", _("retest")


class NonConformance(models.Model):
    """A batch out of statistical control: a run rule fired on its devices' σ (audited).

    One per batch, rule and first signalling run (``stats.services.nonconformance_open`` is
    idempotent); QA leads record the disposition with who, when and why.
    """

    audit_label = "stats.nonconformance"  # the label the audit trail stores (kept)

    batch = models.ForeignKey(
        ProductionBatch,
        on_delete=models.PROTECT,
        related_name="nonconformances",
        verbose_name=_("batch"),
    )
    rule = models.CharField(_("rule"), max_length=8)
    first_run = models.ForeignKey(
        BenchRun, on_delete=models.PROTECT, related_name="+", verbose_name=_("first signalling run")
    )
    #: The signalling runs of the batch: [{"run_id", "seq", "serial", "sigma_deg"}, ...].
    points = models.JSONField(_("points"), default=list)
    description = models.TextField(_("description"))
    opened_at = models.DateTimeField(_("opened at"), auto_now_add=True)
    #: Empty: opened by the system when the control chart was checked.
    opened_by = models.ForeignKey(
        settings.AUTH_USER_MODEL,
        null=True,
        blank=True,
        on_delete=models.PROTECT,
        related_name="+",
        verbose_name=_("opened by"),
    )
    disposition = models.CharField(
        _("disposition"), max_length=12, choices=Disposition.choices, default=Disposition.OPEN
    )
    disposition_by = models.ForeignKey(
        settings.AUTH_USER_MODEL,
        null=True,
        blank=True,
        on_delete=models.PROTECT,
        related_name="+",
        verbose_name=_("disposition by"),
    )
    disposition_at = models.DateTimeField(_("disposition at"), null=True, blank=True)
    disposition_reason = models.TextField(_("reason for the disposition"), blank=True)

    @property
    def rule_label(self) -> str:
        """The rule as the pages show it: a run-rule code (WE1, …) as it is, a non-conformance
        opened by hand ("manual") in the active language."""
        return str(_("opened by hand")) if self.rule == "manual" else self.rule

    class Meta:
        db_table = "stats_nonconformance"
        ordering = ["-opened_at", "-id"]
        constraints = [
            models.UniqueConstraint(
                fields=["batch", "rule", "first_run"], name="uniq_nonconformance_signal"
            )
        ]
        verbose_name = _("non-conformance")
        verbose_name_plural = _("non-conformances")

    def __str__(self) -> str:
        return f"NC {self.batch_id}/{self.rule}/{self.first_run_id}"


def _export_path(instance, filename: str) -> str:
    return f"exports/stats/{filename}"


class StatsExport(AnalysisJob):
    """A whole dashboard's tables for one filter, written by a worker (``stats.export``).

    A dashboard at a million runs takes tens of seconds to write as XLSX: inside the request
    that held a web worker and gave no sign of life. The request records the filter (as the
    query string the dashboard had) and the format; the worker computes the same
    ``exports.dashboard_tables`` the synchronous export gives, writes the file and its
    SHA-256; the export's page shows the step reached and offers the download.
    """

    queued_field = "created_at"

    class Format(models.TextChoices):
        CSV = "csv", "CSV"
        XLSX = "xlsx", "XLSX"

    requested_by = models.ForeignKey(
        settings.AUTH_USER_MODEL,
        on_delete=models.PROTECT,
        related_name="+",
        verbose_name=_("requested by"),
    )
    created_at = models.DateTimeField(_("requested at"), auto_now_add=True)
    fmt = models.CharField(_("format"), max_length=4, choices=Format.choices)
    #: The language of the request: the file's headings are written in it.
    language = models.CharField(_("language"), max_length=16, default="en")
    #: The dashboard's query string (its filter), as the request had it.
    query = models.TextField(_("filter"), blank=True)
    #: The filter in words, as the file's first table names it.
    labels = models.JSONField(_("filter labels"), default=dict)
    #: Steps done of ``steps`` (the dashboard, the device rows, the file).
    step = models.PositiveSmallIntegerField(_("step"), default=0)
    steps = models.PositiveSmallIntegerField(_("steps"), default=3)
    rows = models.PositiveIntegerField(_("rows"), null=True, blank=True)
    file = models.FileField(_("file"), upload_to=_export_path, blank=True)
    sha256 = models.CharField(_("file SHA-256"), max_length=64, blank=True)
    size_bytes = models.PositiveBigIntegerField(_("size, bytes"), null=True, blank=True)

    class Meta:
        db_table = "stats_export"
        ordering = ["-created_at", "-id"]
        verbose_name = _("statistics export")
        verbose_name_plural = _("statistics exports")

    @property
    def progress(self) -> float:
        """Share of the steps done, 0…1."""
        return min(1.0, self.step / self.steps) if self.steps else 0.0
