"""Production-batch statistics, computed in the database.

Every figure is an SQL aggregate over the runs a :class:`~dynerr_web.stats.filters.StatsFilter`
selects; Python only turns a handful of aggregated rows into results. The number of queries of
each selector is fixed, whatever the number of devices and runs, and the runs are read once per
page: one statement (:func:`_pass`) over the maintained
:class:`~dynerr_web.stats.models.CountingRun` rows feeds every figure, its branches named
query parts (:func:`_parts`) each with its own row type. A new statistic is one part, one
``_…_from`` building its result dataclass, one serializer field and one template block.

Figures over *every* run rather than one per device — the runs by state and the bench-by-bench
comparison — come from the maintained :class:`~dynerr_web.stats.models.RunTally` rows (one per
device model, batch, profile and bench) whenever the filter restricts nothing else
(:func:`_tallied`); an operator or a date range reads the runs themselves. Both give the same
counts (``tests/web/stats/test_tallies.py`` compares them after every kind of write).

Which runs count
----------------
A run *counts* when it is a spectral run whose analysis is done (``status = done``,
``method = spectral``, ``sigma_deg`` set) and it could support a verdict: the bench was not out
of calibration and the motion was not outside its tolerance (``bench_in_calibration`` and
``motion_valid`` not false). A run an issued certificate rests on always counts.

Verdict of a device
-------------------
Each device has one *deciding run*: among its counting runs inside the filter, the one an issued
certificate rests on if any, else the latest (``tested_at``, then id). Its verdict is

1. the certificate's verdict when an issued certificate rests on that run (a run has at most
   one: ``uniq_issued_cert_per_run``) — ``pass`` and ``conditional_pass`` count as passed,
   ``fail`` and ``conditional_fail`` as failed; a revoked certificate does not count;
2. otherwise the run's standing against the applicable tolerance — the newest active
   :class:`~dynerr_web.certificates.models.Tolerance` of the device model and the run's profile
   — by the one definition of "passed" (:mod:`dynerr_web.certificates.standing`): passed when
   the decision a certificate prepared now would freeze passes (the tolerance's decision rule
   on ``k·σ``, the uncertainty budget, the mean and band limits) *and* no certification
   condition of the run fails (record length, motion, environment, calibration, …); failed
   otherwise. It is computed in Python when the row is maintained
   (:attr:`~dynerr_web.stats.models.CountingRun.verdict`), never re-derived in SQL;
3. ``no_tolerance`` when no tolerance applies (not counted in the pass rate).

A device with no counting run is *pending*. The pass rate is ``passed / (passed + failed)``.

Statistical methods
-------------------
- Individuals and moving-range chart over the deciding runs in test order: centre ``X̄``,
  limits ``X̄ ± E2·MR̄`` with ``E2 = 3/d2 = 2.66``; moving-range chart ``UCL = D4·MR̄`` with
  ``D4 = 3.267`` (``d2 = 1.128``, ``D4`` for subgroups of 2) [1]_.
- One-sided capability against the upper σ limit ``L``: ``Ĉpk = (L − x̄)/(3·s)`` with
  ``x̄, s`` the mean and sample standard deviation of the devices' σ, and Bissell's
  approximate confidence interval ``Ĉpk·(1 ± z·√(1/(9·n·Ĉpk²) + 1/(2·(n − 1))))`` [2]_.

References
----------
.. [1] D. C. Montgomery, *Introduction to Statistical Quality Control*, 7th ed., Wiley, 2013,
   §6.4 (control charts for individual measurements) and Appendix Table VI (d2, D4).
.. [2] A. F. Bissell, "How reliable is your capability index?", *Applied Statistics* 39 (3),
   1990, pp. 331–340.
"""

from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass, field, replace
from statistics import NormalDist
from typing import NamedTuple

import numpy as np
from django.db import connection
from django.db.models import (
    Avg,
    BooleanField,
    Case,
    Count,
    Exists,
    ExpressionWrapper,
    F,
    FilteredRelation,
    FloatField,
    Max,
    Min,
    OuterRef,
    Q,
    QuerySet,
    Subquery,
    Sum,
    Value,
    When,
    Window,
)
from django.db.models.fields.json import KeyTextTransform, KeyTransform
from django.db.models.functions import Abs, Cast, Coalesce, RowNumber
from django.shortcuts import get_object_or_404
from django.utils.translation import gettext_lazy as _

from analysis.control import D2, RULE_TEXT, run_rules
from dynerr_web.benches.models import Bench
from dynerr_web.benchruns.models import AnalysisResult, BenchRun, Method, Status
from dynerr_web.certificates.models import Certificate, Tolerance, Verdict
from dynerr_web.certificates.standing import PASSING_VERDICTS
from dynerr_web.core.findings import finding_texts
from dynerr_web.devices.models import ControlRules, Device, DeviceModel, ProductionBatch
from dynerr_web.references.models import SeaTrialReference
from dynerr_web.seastates.models import SeaStateProfile

from .filters import StatsFilter
from .models import CountingRun, RunTally

__all__ = [
    "D4",
    "E2",
    "FAILURE_CATEGORIES",
    "FINDING_SHARE",
    "BatchBox",
    "BatchDetail",
    "BatchDevice",
    "BatchRow",
    "BenchRow",
    "Capability",
    "ControlChart",
    "ControlPoint",
    "ControlSignal",
    "Dashboard",
    "DeviceCertificate",
    "DeviceHistory",
    "DeviceRun",
    "FailureCategory",
    "GroupStats",
    "Histogram",
    "RunCounts",
    "SeaTrialRow",
    "Summary",
    "ToleranceMap",
    "batch_boxes",
    "batch_detail",
    "batch_rows",
    "bench_comparison",
    "bissell_interval",
    "capability",
    "control_chart",
    "counting_runs",
    "dashboard",
    "deciding_runs",
    "device_history",
    "device_rows",
    "failure_categories",
    "histogram",
    "nice_bin_width",
    "nonconformance",
    "nonconformances",
    "sea_trial_comparison",
    "summary",
    "tolerance_map",
]

#: I-MR chart factors for moving ranges of two: E2 = 3/d2, d2 = 1.128; D4 = 3.267 ([1]).
E2 = 2.66
D4 = 3.267
#: Share of the error variance above which a band explains a failure; the same 20 % share above
#: which ``analysis.spectral`` names a band in its findings.
FINDING_SHARE = 0.2
#: Default number of points the control chart draws (its limits use every point).
CONTROL_POINTS = 500
#: Batches drawn as boxes (the most recently tested ones).
BOX_BATCHES = 24
#: Default confidence of the capability interval.
CONFIDENCE = 0.95

#: Fraction of a bin by which σ/w is raised before the floor (see :func:`histogram`).
_EDGE_NUDGE = 1e-9

PASS, FAIL, NO_TOLERANCE = "pass", "fail", "no_tolerance"
_PASSING = tuple(Verdict(v) for v in PASSING_VERDICTS)
_FAILING = tuple(v for v in Verdict if v not in _PASSING)

FAILURE_CATEGORIES = {
    "drift": _("low-frequency drift"),
    "noise": _("high-frequency noise"),
    "motion": _("error in the motion band"),
    "mean": _("systematic (mean) error"),
    "unclassified": _("unclassified (no band split stored)"),
}


# --------------------------------------------------------------------------------------------
# result types


@dataclass(frozen=True)
class GroupStats:
    """Deciding runs of one device model under one profile."""

    device_model_id: int
    device_model: str
    profile_id: int | None
    profile: str
    n: int
    passed: int
    failed: int
    no_tolerance: int
    mean_sigma: float | None
    sd_sigma: float | None
    min_sigma: float | None
    max_sigma: float | None
    sigma_limit: float | None
    mean_limit: float | None
    #: The tolerance's limit L on k·σ, deg, and its factor k (σ limit = L/k); None without one.
    limit_deg: float | None = None
    sigma_factor: float | None = None

    @property
    def key(self) -> tuple[int, int | None]:
        return (self.device_model_id, self.profile_id)

    @property
    def label(self) -> str:
        return f"{self.device_model} · {self.profile}"

    @property
    def pass_rate(self) -> float | None:
        return _rate(self.passed, self.failed)


@dataclass(frozen=True)
class RunCounts:
    """Runs inside the filter by state (all methods)."""

    total: int
    counting: int
    excluded: int
    in_progress: int
    failed_analysis: int


@dataclass(frozen=True)
class Summary:
    """Devices tested, passed, failed and pending, and the groups behind them."""

    devices: int
    tested: int
    passed: int
    failed: int
    no_tolerance: int
    pending: int
    runs: RunCounts
    groups: tuple[GroupStats, ...]

    @property
    def pass_rate(self) -> float | None:
        return _rate(self.passed, self.failed)


@dataclass(frozen=True)
class Capability:
    """One-sided Cpk of a group against its σ limit, with Bissell's interval ([2])."""

    device_model_id: int
    device_model: str
    profile_id: int | None
    profile: str
    n: int
    mean_sigma: float | None
    sd_sigma: float | None
    sigma_limit: float | None
    cpk: float | None
    cpk_low: float | None
    cpk_high: float | None
    confidence: float

    @property
    def label(self) -> str:
        return f"{self.device_model} · {self.profile}"


@dataclass(frozen=True)
class Histogram:
    """Counts of device σ in bins ``[edges[i], edges[i+1])`` of one group, by verdict."""

    group: GroupStats | None
    width: float | None
    edges: tuple[float, ...]
    counts: tuple[int, ...]
    passed: tuple[int, ...]
    failed: tuple[int, ...]

    @property
    def n(self) -> int:
        return sum(self.counts)


@dataclass(frozen=True)
class ControlPoint:
    seq: int
    run_id: int
    device_id: int
    serial: str
    batch: str
    tested_at: dt.datetime
    sigma: float
    moving_range: float | None
    beyond_x: bool
    beyond_mr: bool
    #: Codes of the run rules this point is part of a signal of (``"WE2"``, ``"N3"``…).
    rules: tuple[str, ...] = ()


@dataclass(frozen=True)
class ControlSignal:
    """One run-rule signal on the drawn points (:func:`analysis.control.run_rules`)."""

    rule: str
    first_seq: int
    last_seq: int
    seqs: tuple[int, ...]
    run_ids: tuple[int, ...]

    @property
    def text(self) -> str:
        return RULE_TEXT[self.rule]


@dataclass(frozen=True)
class ControlChart:
    """Individuals and moving-range chart of device σ in test order ([1] §6.4).

    ``rule_set`` is the focus model's ``control_rules``; the warning limits are
    ``X̄ ± 2σ̂`` with ``σ̂ = MR̄ / d2`` (d2 = 1.128), and ``signals`` the run rules that fire
    on the drawn points (the last ``points``; the limits use every point).
    """

    group: GroupStats | None
    n: int
    xbar: float | None
    mr_bar: float | None
    ucl_x: float | None
    lcl_x: float | None
    ucl_mr: float | None
    beyond_x: int
    beyond_mr: int
    points: tuple[ControlPoint, ...]
    rule_set: str = "none"
    sigma: float | None = None
    ucl_warning: float | None = None
    lcl_warning: float | None = None
    signals: tuple[ControlSignal, ...] = ()

    @property
    def rule_set_label(self) -> str:
        """The run-rule set by its label in the active language (``western_electric`` →
        "Western Electric rules 1–4")."""
        try:
            return str(ControlRules(self.rule_set).label)
        except ValueError:
            return self.rule_set


@dataclass(frozen=True)
class BatchBox:
    """Quartiles of device σ in one batch (linear interpolation; Tukey 1.5·IQR whiskers)."""

    batch_id: int
    batch: str
    n: int
    minimum: float
    q1: float
    median: float
    q3: float
    maximum: float
    lower_whisker: float
    upper_whisker: float
    mean: float


@dataclass(frozen=True)
class BatchRow:
    batch_id: int
    batch: str
    device_model: str
    produced_on: dt.date | None
    devices: int
    tested: int
    passed: int
    failed: int
    no_tolerance: int
    mean_sigma: float | None
    sd_sigma: float | None
    max_sigma: float | None

    @property
    def pending(self) -> int:
        return self.devices - self.tested

    @property
    def pass_rate(self) -> float | None:
        return _rate(self.passed, self.failed)


@dataclass(frozen=True)
class BenchRow:
    """Counting runs of one model and profile on one bench (every run, not only deciding)."""

    device_model_id: int
    device_model: str
    profile_id: int | None
    profile: str
    bench_id: int
    bench: str
    runs: int
    mean_sigma: float | None
    sd_sigma: float | None
    passed: int
    failed: int
    delta_pct: float | None
    sea_sigma: float | None

    @property
    def pass_rate(self) -> float | None:
        return _rate(self.passed, self.failed)


@dataclass(frozen=True)
class SeaTrialRow:
    """Bench σ (deciding runs) against sea-trial σ for one model and profile."""

    device_model_id: int
    device_model: str
    profile_id: int | None
    profile: str
    bench_n: int
    bench_sigma: float | None
    sea_n: int
    sea_sigma: float | None

    @property
    def ratio(self) -> float | None:
        if self.bench_sigma is None or not self.sea_sigma:
            return None
        return self.bench_sigma / self.sea_sigma


@dataclass(frozen=True)
class FailureCategory:
    key: str
    label: str
    n: int
    share: float
    mean_sigma: float | None
    example_run_id: int
    example_serial: str
    example_sigma: float
    example_findings: tuple[str, ...]


@dataclass(frozen=True)
class Dashboard:
    filter: StatsFilter
    summary: Summary
    focus: GroupStats | None
    capability: tuple[Capability, ...]
    histogram: Histogram
    control: ControlChart
    boxes: tuple[BatchBox, ...]
    batches: tuple[BatchRow, ...]
    benches: tuple[BenchRow, ...]
    sea_trials: tuple[SeaTrialRow, ...]
    failures: tuple[FailureCategory, ...]


@dataclass(frozen=True)
class BatchDevice:
    device_id: int
    serial: str
    runs: int
    run_id: int | None
    tested_at: dt.datetime | None
    bench: str
    operator: str
    profile: str
    sigma: float | None
    mean: float | None
    sigma_limit: float | None
    verdict: str | None
    verdict_source: str | None
    certificate_id: int | None
    certificate_number: str
    certificate_verdict: str


@dataclass(frozen=True)
class BatchDetail:
    batch: ProductionBatch
    summary: Summary
    devices: tuple[BatchDevice, ...]


@dataclass(frozen=True)
class DeviceRun:
    run_id: int
    tested_at: dt.datetime
    bench: str
    operator: str
    profile: str
    method: str
    status: str
    sigma: float | None
    mean: float | None
    motion_valid: bool | None
    bench_in_calibration: bool | None
    counts: bool
    deciding: bool
    sigma_limit: float | None
    verdict: str | None

    @property
    def method_label(self) -> str:
        return str(Method(self.method).label) if self.method in Method.values else self.method


@dataclass(frozen=True)
class DeviceCertificate:
    certificate_id: int
    number: str
    state: str
    verdict: str
    run_id: int
    tolerance: str
    issued_at: dt.datetime | None
    revoked_at: dt.datetime | None

    @property
    def state_label(self) -> str:
        states = Certificate.State
        return str(states(self.state).label) if self.state in states.values else self.state


@dataclass(frozen=True)
class DeviceHistory:
    device: Device
    runs: tuple[DeviceRun, ...]
    certificates: tuple[DeviceCertificate, ...]
    verdict: str | None


# --------------------------------------------------------------------------------------------
# tolerances and verdicts


@dataclass(frozen=True)
class ToleranceMap:
    """The applicable tolerance per (device model id, profile id).

    ``limits`` maps each pair to ``(tolerance id, σ limit, |mean| limit)``; the σ limit is the
    limit on σ itself, ``sigma_limit_deg / sigma_factor`` (a tolerance bounds k·σ), the mean
    limit None when the tolerance has none.
    """

    limits: dict[tuple[int, int], tuple[int, float, float | None]]
    #: ``(L, k)`` of each pair's tolerance: the limit on k·σ, deg, and the factor k.
    factors: dict[tuple[int, int], tuple[float, float]] = field(default_factory=dict)

    def factor(self, model_id: int, profile_id: int | None) -> tuple[float | None, float | None]:
        return self.factors.get((model_id, profile_id), (None, None))

    @property
    def ids(self) -> list[int]:
        return [v[0] for v in self.limits.values()]

    def sigma(self, model_id: int, profile_id: int | None) -> float | None:
        v = self.limits.get((model_id, profile_id))
        return None if v is None else v[1]

    def mean(self, model_id: int, profile_id: int | None) -> float | None:
        v = self.limits.get((model_id, profile_id))
        return None if v is None else v[2]


def tolerance_map(f: StatsFilter | None = None) -> ToleranceMap:
    """The newest active tolerance of each (device model, profile) the filter can reach."""
    qs = Tolerance.objects.filter(active=True, sigma_factor__gt=0)
    if f is not None and f.device_model is not None:
        qs = qs.filter(device_model_id=f.device_model)
    if f is not None and f.profile is not None:
        qs = qs.filter(profile_id=f.profile)
    rows = qs.order_by("device_model_id", "profile_id", "-created_at", "-id").values_list(
        "id", "device_model_id", "profile_id", "sigma_limit_deg", "sigma_factor", "mean_limit_deg"
    )
    limits: dict[tuple[int, int], tuple[int, float, float | None]] = {}
    factors: dict[tuple[int, int], tuple[float, float]] = {}
    for tol_id, model_id, profile_id, s_lim, k, m_lim in rows:  # one row per tolerance
        limits.setdefault((model_id, profile_id), (tol_id, s_lim / k, m_lim))
        factors.setdefault((model_id, profile_id), (s_lim, k))
    return ToleranceMap(limits, factors)


def _issued_run_ids(verdicts=None):
    qs = Certificate.objects.filter(state=Certificate.State.ISSUED)
    if verdicts is not None:
        qs = qs.filter(verdict__in=verdicts)
    return qs.values("run_id")


def _with_limits(qs: QuerySet, tol: ToleranceMap, *, model: str) -> tuple[QuerySet, Q]:
    """Annotate rows with their tolerance's ``sigma_limit`` (σ limit = L/k, the certificate's
    ``k·σ ≤ L``), ``mean_limit`` and ``abs_mean``; return them with the "within" condition.

    The applicable tolerance is joined (one LEFT JOIN restricted to the ids of `tol`, one per
    model and profile); `model` is the path of the row's device model (``device__device_model``
    on bench runs, ``device_model`` on :class:`~dynerr_web.stats.models.CountingRun`).
    """
    if tol.ids:
        qs = qs.annotate(
            _tol=FilteredRelation(
                "profile__tolerances",
                condition=Q(profile__tolerances__id__in=tol.ids)
                & Q(profile__tolerances__device_model=F(model)),
            )
        )
        qs = qs.annotate(
            sigma_limit=ExpressionWrapper(
                F("_tol__sigma_limit_deg") / F("_tol__sigma_factor"), output_field=FloatField()
            ),
            mean_limit=F("_tol__mean_limit_deg"),
        )
    else:
        # Typed: an untyped NULL column of a WITH query is text to PostgreSQL.
        none = Cast(Value(None), FloatField())
        qs = qs.annotate(sigma_limit=none, mean_limit=none)
    qs = qs.annotate(abs_mean=Abs("mean_deg"))
    within = Q(sigma_deg__lte=F("sigma_limit")) & (
        Q(mean_limit__isnull=True) | Q(abs_mean__lte=F("mean_limit"))
    )
    return qs, within


def _with_verdict(qs: QuerySet, tol: ToleranceMap) -> QuerySet:
    """Annotate runs with ``sigma_limit``, ``mean_limit``, ``verdict`` and ``verdict_source``.

    The verdict is the maintained one (:attr:`CountingRun.verdict
    <dynerr_web.stats.models.CountingRun.verdict>`: the certificate's, else the run's standing
    against its tolerance, ``dynerr_web.certificates.standing``); None for a run that does not
    count. The applicable tolerance is joined for the limits (one LEFT JOIN restricted to the
    ids of `tol`, one per model and profile).
    """
    qs, _within = _with_limits(qs, tol, model="device__device_model")
    certified = Q(pk__in=_issued_run_ids(_PASSING + _FAILING))
    return qs.annotate(
        verdict=Subquery(CountingRun.objects.filter(run_id=OuterRef("pk")).values("verdict")[:1]),
        verdict_source=Case(
            When(certified, then=Value("certificate")),
            When(sigma_limit__isnull=True, then=Value(None)),
            default=Value("tolerance"),
        ),
    )


def _done_q() -> Q:
    return Q(status=Status.DONE, method=Method.SPECTRAL, sigma_deg__isnull=False)


def _counting_q() -> Q:
    valid = ~Q(motion_valid=False) & ~Q(bench_in_calibration=False)
    return _done_q() & (valid | Q(pk__in=_issued_run_ids()))


def counting_runs(f: StatsFilter, tol: ToleranceMap | None = None) -> QuerySet[BenchRun]:
    """Every run that counts (see the module notes) inside the filter, with its verdict."""
    tol = tolerance_map(f) if tol is None else tol
    return _with_verdict(BenchRun.objects.filter(_counting_q() & f.runs_q()).order_by(), tol)


def _rank() -> Window:
    """Rank 1 = a device's deciding run: certified first (annotation ``certified``), then the
    latest."""
    return Window(
        RowNumber(),
        partition_by=[F("device_id")],
        order_by=[F("certified").desc(), F("tested_at").desc(), F("id").desc()],
    )


def _certified() -> ExpressionWrapper:
    return ExpressionWrapper(Q(pk__in=_issued_run_ids()), output_field=BooleanField())


#: Columns of :func:`_counting_rows` (CountingRun field or annotation) and their names in
#: the statements below.
_COUNTING_COLUMNS = (
    ("run_id", "id"),
    ("device_id", "device_id"),
    ("device_model_id", "model"),
    ("batch_id", "batch"),
    ("profile_id", "profile_id"),
    ("bench_id", "bench_id"),
    ("tested_at", "tested_at"),
    ("sigma_deg", "sigma"),
    ("sigma_limit", "sigma_limit"),
    ("mean_limit", "mean_limit"),
    ("abs_mean", "abs_mean"),
    ("verdict", "verdict"),
)


def _verdict_rows(f: StatsFilter, tol: ToleranceMap) -> QuerySet:
    """The counting runs of the filter, read from the maintained
    :class:`~dynerr_web.stats.models.CountingRun` rows (one table, no join but the
    tolerance), each with its limits and its maintained verdict."""
    qs = CountingRun.objects.filter(f.device_q() & f.run_q()).order_by()
    qs, _within = _with_limits(qs, tol, model="device_model")
    return qs


def _counting_rows(f: StatsFilter, tol: ToleranceMap) -> QuerySet:
    """Every counting run of the filter as plain columns :data:`_COUNTING_COLUMNS`."""
    return _verdict_rows(f, tol).values(*(src for src, _name in _COUNTING_COLUMNS))


def _deciding_rows(f: StatsFilter, tol: ToleranceMap) -> tuple[QuerySet, bool]:
    """The deciding runs of the filter as plain columns :data:`_COUNTING_COLUMNS`, and
    whether the caller must keep ``rank = 1``.

    Without run restrictions the deciding run is the maintained one (``deciding``, read
    through its index); with them it is ranked among the device's runs inside the filter
    (``rank``, 1 = deciding): keeping the rank-1 rows must happen after the ranking, which an
    ORM ``filter()``/``values()`` cannot express, so the statement does it.
    """
    qs = _verdict_rows(f, tol)
    cols = [src for src, _name in _COUNTING_COLUMNS]
    if not f.has_run_filters:
        return qs.filter(deciding=True).values(*cols), False
    rank = Window(
        RowNumber(),
        partition_by=[F("device_id")],
        order_by=[F("certified").desc(), F("tested_at").desc(), F("run_id").desc()],
    )
    return qs.annotate(rank=rank).values(*cols, "rank"), True


def deciding_runs(
    f: StatsFilter, tol: ToleranceMap | None = None, *, devices: Q | None = None
) -> QuerySet[BenchRun]:
    """One run per device: the one its verdict rests on (see the module notes), annotated
    with ``sigma_limit``, ``mean_limit``, ``verdict`` and ``verdict_source``.

    For pages about a few devices; `devices` narrows the devices (a ``Q`` on BenchRun, e.g.
    ``Q(device=d)``) before the ranking. The dashboards aggregate :func:`_counting_rows`.
    """
    tol = tolerance_map(f) if tol is None else tol
    ranked = (
        BenchRun.objects.filter(_counting_q() & f.runs_q() & (devices or Q()))
        .order_by()
        .annotate(certified=_certified())
        .annotate(rank=_rank())
        .filter(rank=1)
        .values("pk")
    )
    return _with_verdict(BenchRun.objects.filter(pk__in=ranked).order_by(), tol)


def device_rows(f: StatsFilter) -> list[dict]:
    """Every tested device of the filter with its deciding run, for the export's device sheet.

    One statement; each row has ``serial``, ``batch``, ``device_model``, ``profile``,
    ``run_id``, ``tested_at``, ``bench``, ``sigma``, ``mean``, ``sigma_limit`` and ``verdict``.
    """
    rows = (
        deciding_runs(f)
        .values(
            "id",
            "device__serial",
            "device__batch__code",
            "device__device_model__name",
            "device__device_model__manufacturer",
            "profile__name",
            "profile__version",
            "tested_at",
            "bench__code",
            "sigma_deg",
            "mean_deg",
            "sigma_limit",
            "verdict",
        )
        .order_by("device__serial", "id")
    )
    return [
        {
            "serial": r["device__serial"],
            "batch": r["device__batch__code"] or "",
            "device_model": _model_label(
                r["device__device_model__manufacturer"], r["device__device_model__name"]
            ),
            "profile": _profile_label(r["profile__name"], r["profile__version"]),
            "run_id": r["id"],
            "tested_at": r["tested_at"],
            "bench": r["bench__code"] or "",
            "sigma": r["sigma_deg"],
            "mean": r["mean_deg"],
            "sigma_limit": r["sigma_limit"],
            "verdict": r["verdict"],
        }
        for r in rows
    ]


def _devices(f: StatsFilter) -> QuerySet[Device]:
    qs = Device.objects.filter(f.device_q()).order_by()
    if f.has_run_filters:
        # With run restrictions the population is the devices that have a run inside them.
        qs = qs.filter(Exists(BenchRun.objects.filter(f.run_q(), device=OuterRef("pk"))))
    return qs


# --------------------------------------------------------------------------------------------
# SQL over ORM queries
#
# The ORM builds every row-level query (filters, joins, tolerance, verdict, ranking); these
# helpers put its SQL, with its parameters kept apart, inside a WITH clause and aggregate it
# in plain SQL that PostgreSQL and SQLite both run. One statement then feeds several figures
# from a single pass over the runs. Nothing from a request is ever pasted into SQL text.


class _Statement:
    """SQL text and its parameters, assembled in the order they appear."""

    def __init__(self):
        self.parts: list[str] = []
        self.params: list = []

    def add(self, sql: str, *params) -> _Statement:
        self.parts.append(sql)
        self.params.extend(params)
        return self

    def add_query(self, qs: QuerySet) -> _Statement:
        sql, params = qs.query.sql_with_params()
        return self.add(sql, *params)

    def fetch(self) -> list[tuple]:
        with connection.cursor() as cur:
            cur.execute(" ".join(self.parts), tuple(self.params))
            return cur.fetchall()


def _compiled(model, expr) -> tuple[str, tuple]:
    """SQL of an ORM expression over `model`'s own table (columns named by the table)."""
    query = model.objects.all().query
    sql, params = query.get_compiler(connection=connection).compile(expr.resolve_expression(query))
    return sql, tuple(params)


def _band_fraction(band: str) -> tuple[str, tuple]:
    # analysis.spectral Evaluation.to_dict(): summary["bands"][band]["fraction"].
    return _compiled(
        AnalysisResult,
        Cast(
            KeyTextTransform("fraction", KeyTransform(band, KeyTransform("bands", "summary"))),
            FloatField(),
        ),
    )


def _verdict_sums() -> tuple[str, tuple]:
    """passed, failed, no tolerance, Σσ, Σσ², min σ, max σ of a group of counting rows."""
    return (
        "SUM(CASE WHEN verdict = %s THEN 1 ELSE 0 END),"
        " SUM(CASE WHEN verdict = %s THEN 1 ELSE 0 END),"
        " SUM(CASE WHEN verdict = %s THEN 1 ELSE 0 END),"
        " SUM(sigma), SUM(sigma * sigma), MIN(sigma), MAX(sigma)",
        (PASS, FAIL, NO_TOLERANCE),
    )


def _int(v) -> int:
    return 0 if v is None else int(v)


# --------------------------------------------------------------------------------------------
# the statement: every figure of the dashboard from one pass over the runs


#: Failure causes as small integers inside SQL (the statement's columns are numeric).
_CAUSES = ("mean", "drift", "noise", "motion", "unclassified")
#: Bin widths the histogram may take: 1, 2, 2.5 and 5 × 10^k degrees, 1e-6 … 5000°.
_WIDTHS = tuple(sorted(m * 10.0**k for k in range(-6, 4) for m in (1.0, 2.0, 2.5, 5.0)))


# The kinds of aggregated row the statement returns, one per query part (column names are the
# SELECT's, in its order; numbers come back as the database gives them: int, float, Decimal).


class _GroupSums(NamedTuple):
    """Deciding runs (part ``deciding``, ``key`` = batch) or every counting run (part
    ``bench``, ``key`` = bench) of one model, profile and key: count, verdicts, Σσ, Σσ²,
    min σ, max σ."""

    model: int
    profile_id: int | None
    key: int | None
    n: int
    passed: int
    failed: int
    no_tolerance: int
    s1: float
    s2: float
    lo: float
    hi: float


class _FailureRow(NamedTuple):
    """Failed deciding runs of one cause: their number, Σσ and the worst run."""

    cause: int
    run_id: int
    n: int
    s1: float
    sigma: float


class _PointRow(NamedTuple):
    """One of the last points of the focus group's I-MR chart, with the chart's centre lines
    and counts beyond the limits (over every point)."""

    seq: int
    run_id: int
    n: int
    beyond_x: int
    beyond_mr: int
    x: float
    mr: float | None
    xbar: float
    mr_bar: float | None


class _BinRow(NamedTuple):
    """One histogram bin of the focus group: index, devices, passed, failed, bin width."""

    bin: int
    n: int
    passed: int
    failed: int
    width: float


class _BoxRow(NamedTuple):
    """One device σ of one of the focus group's recent batches."""

    batch: int
    sigma: float


@dataclass(frozen=True)
class _Part:
    """One named branch of the statement: a SELECT over its CTEs giving `row`'s columns."""

    name: str
    row: type
    sql: str
    params: tuple = ()


def _sums_part(name: str, source: str, key: str) -> _Part:
    sums, params = _verdict_sums()
    return _Part(
        name,
        _GroupSums,
        f"SELECT model, profile_id, {key}, COUNT(*), {sums} FROM {source}"  # noqa: S608
        f" GROUP BY model, profile_id, {key}",
        params,
    )


def _failure_part() -> _Part:
    return _Part(
        "failure",
        _FailureRow,
        "SELECT cause, id, n, s1, sigma FROM ("
        " SELECT cause, id, sigma, COUNT(*) OVER (PARTITION BY cause) AS n,"
        " SUM(sigma) OVER (PARTITION BY cause) AS s1,"
        " ROW_NUMBER() OVER (PARTITION BY cause ORDER BY sigma DESC, id) AS w"
        " FROM fl) x WHERE w = 1",
    )


def _point_part(points: int) -> _Part:
    return _Part(
        "point",
        _PointRow,
        "SELECT seq, id, n, bx, bmr, x, mr, xbar, mrbar FROM s3 WHERE seq > n - %s",
        (max(int(points), 1),),
    )


def _bin_part() -> _Part:
    return _Part(
        "bin",
        _BinRow,
        "SELECT FLOOR(sigma / w + %s), COUNT(*),"
        " SUM(CASE WHEN verdict = %s THEN 1 ELSE 0 END),"
        " SUM(CASE WHEN verdict = %s THEN 1 ELSE 0 END), MAX(w)"
        " FROM fd CROSS JOIN wv GROUP BY 1",
        (_EDGE_NUDGE, PASS, FAIL),
    )


def _box_part(batches: int) -> _Part:
    return _Part(
        "box",
        _BoxRow,
        "SELECT batch, sigma FROM fd WHERE batch IN (SELECT batch FROM fd"
        " WHERE batch IS NOT NULL GROUP BY batch"
        " ORDER BY MAX(tested_at) DESC, batch DESC LIMIT %s)",
        (batches,),
    )


def _tallied(f: StatsFilter) -> bool:
    """Whether the maintained :class:`~dynerr_web.stats.models.RunTally` rows hold the
    figures of `f`: it restricts nothing but their key (model, batch, profile, bench)."""
    return f.operator is None and f.date_from is None and f.date_to is None


def _tallies(f: StatsFilter) -> QuerySet:
    return RunTally.objects.filter(f.device_q() & f.run_q()).order_by()


def _tally_bench_part(f: StatsFilter) -> _Part:
    """Part ``bench`` from the maintained tallies: the sums of their rows per model, profile
    and bench (the same rows as :func:`_sums_part` over ``c``, without reading the runs)."""
    qs = (
        _tallies(f)
        .values("device_model_id", "profile_id", "bench_id")
        .annotate(
            n=Sum("counting"),
            ok=Sum("passed"),
            bad=Sum("failed"),
            nt=Sum("no_tolerance"),
            s1=Sum("sigma_sum"),
            s2=Sum("sigma_sq_sum"),
            lo=Min("sigma_min"),
            hi=Max("sigma_max"),
        )
        .filter(n__gt=0)
    )
    sql, params = qs.query.sql_with_params()
    return _Part("bench", _GroupSums, sql, tuple(params))


def _parts(f: StatsFilter, *, batches: int, points: int) -> tuple[_Part, ...]:
    """The statement's parts; a new statistic is one more here (and its ``_…_from``)."""
    bench = _tally_bench_part(f) if _tallied(f) else _sums_part("bench", "c", "bench_id")
    return (
        _sums_part("deciding", "d", "batch"),
        bench,
        _failure_part(),
        _point_part(points),
        _bin_part(),
        _box_part(batches),
    )


@dataclass(frozen=True)
class _Pass:
    """The aggregated rows of :func:`_pass`, by part name (``p["bench"]``), each a named
    tuple of its part's row type."""

    rows: dict[str, tuple]

    def __getitem__(self, part: str) -> tuple:
        return self.rows.get(part, ())


def _pass(
    f: StatsFilter,
    tol: ToleranceMap,
    *,
    bins: int = 30,
    batches: int = BOX_BATCHES,
    points: int = CONTROL_POINTS,
) -> _Pass:
    """One SQL statement over the counting runs of the filter (see :class:`_Pass`).

    ``c`` is the ORM's query of the counting runs with their verdicts
    (:func:`_counting_rows`); ``d`` its deciding runs (:func:`_deciding_rows`). The rest is
    plain aggregation:

    - the *focus* group (``fg``) is the largest (model, profile) group of ``d`` — with the
      filter naming a model and a profile, that one — ties to the lower model and profile id;
    - failure causes (:func:`failure_categories` states the rule) come from the failed
      deciding runs joined to their analysis results;
    - the histogram bins the focus group's σ as ``FLOOR(σ/w + 1e-9)``: bin ``i`` holds
      ``i·w ≤ σ < (i+1)·w``, a σ within 1e-9 of a bin of an edge counting as on it (as
      ``numpy.histogram`` does); ``w`` is the smallest of :data:`_WIDTHS` not below
      (max(σ max, σ limit) − σ min)/`bins` (:func:`nice_bin_width`);
    - the I-MR chart orders the focus group by ``tested_at`` then id; ``LAG`` gives the
      moving ranges, windowed averages the centre lines ([1] §6.4), windowed sums the points
      beyond the limits over every run; the last `points` rows come back;
    - the boxes take the σ of the focus group's `batches` most recently tested batches.
    """
    ar = connection.ops.quote_name(AnalysisResult._meta.db_table)
    drift, motion, noise = (_band_fraction(b) for b in ("drift", "motion", "noise"))
    code = {k: i for i, k in enumerate(_CAUSES)}
    names = ", ".join(f"{src} AS {name}" for src, name in _COUNTING_COLUMNS)
    deciding, ranked = _deciding_rows(f, tol)
    # c (every counting run) is read by one part only, so the database streams it into that
    # aggregate; d (one row per device) is the one materialised. With the tallies holding
    # that part (:func:`_tallied`) the runs are not read at all.
    st = _Statement().add("WITH")
    if not _tallied(f):
        st.add(f"c AS (SELECT {names} FROM (").add_query(_counting_rows(f, tol))  # noqa: S608
        st.add(") c0),")
    st.add(f"d AS (SELECT {names} FROM (").add_query(deciding)  # noqa: S608
    st.add(f") c1{' WHERE rank = 1' if ranked else ''}),")
    # Failed deciding runs and their cause.
    st.add(
        "fl AS (SELECT d.id, d.sigma, CASE"
        " WHEN d.sigma_limit IS NOT NULL AND d.sigma <= d.sigma_limit"
        " AND d.mean_limit IS NOT NULL AND d.abs_mean > d.mean_limit THEN %s",
        code["mean"],
    )
    st.add(
        f"WHEN {drift[0]} >= %s AND {drift[0]} >= {noise[0]} THEN %s",
        *drift[1],
        FINDING_SHARE,
        *drift[1],
        *noise[1],
        code["drift"],
    )
    st.add(f"WHEN {noise[0]} >= %s THEN %s", *noise[1], FINDING_SHARE, code["noise"])
    st.add(f"WHEN {drift[0]} >= %s THEN %s", *drift[1], FINDING_SHARE, code["drift"])
    st.add(f"WHEN {motion[0]} IS NOT NULL THEN %s", *motion[1], code["motion"])
    st.add(
        f"ELSE %s END AS cause FROM d LEFT JOIN {ar} ON {ar}.run_id = d.id WHERE d.verdict = %s),",
        code["unclassified"],
        FAIL,
    )
    # The focus group, its runs in test order and its histogram width.
    st.add(
        "fg AS (SELECT model, profile_id, MIN(sigma) AS lo,"
        " CASE WHEN MAX(sigma_limit) > MAX(sigma) THEN MAX(sigma_limit) ELSE MAX(sigma) END"
        " AS hi FROM d GROUP BY model, profile_id"
        " ORDER BY COUNT(*) DESC, model, COALESCE(profile_id, 0) LIMIT 1),"
        " fd AS (SELECT d.* FROM d JOIN fg ON d.model = fg.model"
        " AND COALESCE(d.profile_id, 0) = COALESCE(fg.profile_id, 0)),"
    )
    ladder = " ".join("WHEN raw <= %s THEN %s" for _ in _WIDTHS)
    st.add(
        f"wv AS (SELECT CASE {ladder} ELSE raw END AS w FROM (SELECT"  # noqa: S608
        " CASE WHEN hi > lo THEN hi - lo WHEN hi <> 0 THEN ABS(hi) ELSE 1 END"
        " / %s * (1 - 1e-9) AS raw FROM fg) r),",
        *(v for w in _WIDTHS for v in (w, w)),
        float(bins),
    )
    st.add(
        "s1 AS (SELECT id, sigma AS x, ROW_NUMBER() OVER (ORDER BY tested_at, id) AS seq,"
        " ABS(sigma - LAG(sigma) OVER (ORDER BY tested_at, id)) AS mr FROM fd),"
        " s2 AS (SELECT s1.*, COUNT(*) OVER () AS n, AVG(x) OVER () AS xbar,"
        " AVG(mr) OVER () AS mrbar FROM s1),"
        " s3 AS (SELECT s2.*, SUM(CASE WHEN x > xbar + %s * mrbar OR x < xbar - %s * mrbar"
        " THEN 1 ELSE 0 END) OVER () AS bx,"
        " SUM(CASE WHEN mr > %s * mrbar THEN 1 ELSE 0 END) OVER () AS bmr FROM s2)",
        E2,
        E2,
        D4,
    )
    # The parts, one UNION ALL branch each, tagged by their index and padded with NULLs to
    # the widest; the first (widest) part's typed columns set the types of the UNION.
    parts = _parts(f, batches=batches, points=points)
    width = max(len(q.row._fields) for q in parts)
    assert len(parts[0].row._fields) == width
    for i, q in enumerate(parts):
        pad = ", NULL" * (width - len(q.row._fields))
        st.add(
            f"{'UNION ALL ' if i else ''}SELECT %s, x.*{pad} FROM ({q.sql}) x",  # noqa: S608
            i,
            *q.params,
        )
    rows: dict[str, list] = {}
    for r in st.fetch():  # aggregated rows: groups × batches, benches, causes, bins, points
        q = parts[int(r[0])]
        rows.setdefault(q.name, []).append(q.row(*r[1 : 1 + len(q.row._fields)]))
    return _Pass({k: tuple(v) for k, v in rows.items()})


def nice_bin_width(lo: float, hi: float, bins: int) -> float:
    """The histogram width rule of :func:`_pass`, in Python: the smallest 1, 2, 2.5 or
    5 × 10^k not below ``(hi − lo)/bins`` (``|hi|/bins`` when hi = lo, ``1/bins`` at 0)."""
    span = hi - lo if hi > lo else (abs(hi) if hi != 0 else 1.0)
    raw = span / bins * (1 - 1e-9)
    return next((w for w in _WIDTHS if raw <= w), raw)


@dataclass(frozen=True)
class _Labels:
    models: dict[int, str]
    profiles: dict[int, str]

    def model(self, model_id: int) -> str:
        return self.models.get(model_id, str(model_id))

    def profile(self, profile_id: int | None) -> str:
        if profile_id is None:
            return str(_("no profile"))
        return self.profiles.get(profile_id, str(profile_id))


def _labels(f: StatsFilter) -> _Labels:
    models = DeviceModel.objects.order_by()
    if f.device_model is not None:
        models = models.filter(pk=f.device_model)
    profiles = SeaStateProfile.objects.order_by()
    if f.profile is not None:
        profiles = profiles.filter(pk=f.profile)
    return _Labels(
        models={
            m: _model_label(mf, n) for m, mf, n in models.values_list("id", "manufacturer", "name")
        },
        profiles={
            p: _profile_label(n, v) for p, n, v in profiles.values_list("id", "name", "version")
        },
    )


def _sum_rows(rows: tuple[_GroupSums, ...], key) -> dict:
    """Add up aggregated :class:`_GroupSums` rows by key: [n, passed, failed, no tolerance,
    Σσ, Σσ², min, max]."""
    acc: dict = {}
    for r in rows:  # aggregated rows, not devices
        k = key(r)
        n, ok, bad, nt, s1, s2, lo, hi = (
            _int(r.n),
            _int(r.passed),
            _int(r.failed),
            _int(r.no_tolerance),
            r.s1 or 0.0,
            r.s2 or 0.0,
            r.lo,
            r.hi,
        )
        a = acc.get(k)
        if a is None:
            acc[k] = [n, ok, bad, nt, s1, s2, lo, hi]
        else:
            a[0] += n
            a[1] += ok
            a[2] += bad
            a[3] += nt
            a[4] += s1
            a[5] += s2
            a[6] = min(a[6], lo)
            a[7] = max(a[7], hi)
    return acc


def _groups_from(p: _Pass, tol: ToleranceMap, labels: _Labels) -> tuple[GroupStats, ...]:
    out = [
        GroupStats(
            device_model_id=m,
            device_model=labels.model(m),
            profile_id=pr,
            profile=labels.profile(pr),
            n=n,
            passed=ok,
            failed=bad,
            no_tolerance=nt,
            mean_sigma=s1 / n,
            sd_sigma=_sd(n, s1, s2),
            min_sigma=lo,
            max_sigma=hi,
            sigma_limit=tol.sigma(m, pr),
            mean_limit=tol.mean(m, pr),
            limit_deg=tol.factor(m, pr)[0],
            sigma_factor=tol.factor(m, pr)[1],
        )
        for (m, pr), (n, ok, bad, nt, s1, s2, lo, hi) in _sum_rows(
            p["deciding"], lambda r: (r.model, r.profile_id)
        ).items()
    ]
    out.sort(key=lambda g: (g.device_model, g.profile, g.device_model_id, g.profile_id or 0))
    return tuple(out)


#: The keys of a :func:`_device_counts` row.
_DEVICE_COUNT_KEYS = (
    "batch_id",
    "batch__code",
    "batch__produced_on",
    "batch__device_model__manufacturer",
    "batch__device_model__name",
    "n",
)


def _device_counts(f: StatsFilter) -> dict:
    """Devices in the population per batch (None for devices without a batch), with labels.

    The devices are counted per batch id first (one integer column) and the few batch rows
    joined to the counts, not every device to its batch and model (100 000 devices: the
    grouping on labels cost several times the count).
    """
    qn = connection.ops.quote_name
    batch, model = (qn(m._meta.db_table) for m in (ProductionBatch, DeviceModel))
    st = _Statement().add(
        "SELECT c.batch_id, b.code, b.produced_on, m.manufacturer, m.name, c.n FROM ("
    )
    st.add_query(_devices(f).values("batch_id").annotate(n=Count("id")).order_by())
    st.add(
        f") c LEFT JOIN {batch} b ON b.id = c.batch_id"
        f" LEFT JOIN {model} m ON m.id = b.device_model_id"
    )
    produced_on = ProductionBatch._meta.get_field("produced_on")
    out = {}
    for r in st.fetch():  # one row per batch
        row = dict(zip(_DEVICE_COUNT_KEYS, r, strict=True))
        # A date as the ORM gives it (SQLite returns the text).
        row["batch__produced_on"] = produced_on.to_python(row["batch__produced_on"])
        out[row["batch_id"]] = row
    return out


def _batches_from(p: _Pass, device_counts: dict) -> tuple[BatchRow, ...]:
    acc = _sum_rows(p["deciding"], lambda r: r.key)
    out = []
    for batch_id, d in device_counts.items():  # one row per batch
        if batch_id is None:
            continue
        n, ok, bad, nt, s1, s2, _lo, hi = acc.get(batch_id, (0, 0, 0, 0, 0.0, 0.0, None, None))
        out.append(
            BatchRow(
                batch_id=batch_id,
                batch=d["batch__code"],
                device_model=_model_label(
                    d["batch__device_model__manufacturer"], d["batch__device_model__name"]
                ),
                produced_on=d["batch__produced_on"],
                devices=d["n"],
                tested=n,
                passed=ok,
                failed=bad,
                no_tolerance=nt,
                mean_sigma=s1 / n if n else None,
                sd_sigma=_sd(n, s1, s2),
                max_sigma=hi,
            )
        )
    out.sort(key=lambda r: (r.produced_on or dt.date.min, r.batch), reverse=True)
    return tuple(out)


def _bench_codes(f: StatsFilter) -> dict[int, str]:
    qs = Bench.objects.order_by()
    if f.bench is not None:
        qs = qs.filter(pk=f.bench)
    return dict(qs.values_list("id", "code"))


def _benches_from(
    p: _Pass, labels: _Labels, sea: dict, bench_codes: dict[int, str]
) -> tuple[BenchRow, ...]:
    acc = _sum_rows(p["bench"], lambda r: (r.model, r.profile_id, r.key))
    weighted: dict = {}
    for (m, pr, _b), (n, _ok, _bad, _nt, s1, *_rest) in acc.items():
        s, k = weighted.get((m, pr), (0.0, 0))
        weighted[(m, pr)] = (s + s1, k + n)
    out = []
    for (m, pr, bench_id), (n, ok, bad, _nt, s1, s2, _lo, _hi) in acc.items():
        s, k = weighted[(m, pr)]
        overall, mean = s / k, s1 / n
        out.append(
            BenchRow(
                device_model_id=m,
                device_model=labels.model(m),
                profile_id=pr,
                profile=labels.profile(pr),
                bench_id=bench_id,
                bench=bench_codes.get(bench_id, str(bench_id)),
                runs=n,
                mean_sigma=mean,
                sd_sigma=_sd(n, s1, s2),
                passed=ok,
                failed=bad,
                delta_pct=100.0 * (mean / overall - 1.0) if overall else None,
                sea_sigma=sea.get((m, pr), (0, None))[1],
            )
        )
    out.sort(key=lambda b: (b.device_model, b.profile, b.bench))
    return tuple(out)


def _failures_from(p: _Pass) -> tuple[FailureCategory, ...]:
    rows = p["failure"]
    worst = [int(r.run_id) for r in rows]
    examples = {
        e["id"]: e
        for e in BenchRun.objects.filter(pk__in=worst or [0])
        .order_by()
        .values(
            "id",
            "device__serial",
            "result__summary__findings",
            "result__summary__finding_details",
        )
    }
    total = sum(_int(r.n) for r in rows)
    out = []
    for cause, run_id, n, s1, sigma in rows:  # one per cause
        key, n, e = _CAUSES[int(cause)], _int(n), examples.get(int(run_id), {})
        # worded by code in the active language (the English texts as fallback)
        findings = finding_texts(
            {
                "findings": e.get("result__summary__findings") or [],
                "finding_details": e.get("result__summary__finding_details") or [],
            }
        )
        out.append(
            FailureCategory(
                key=key,
                label=str(FAILURE_CATEGORIES[key]),
                n=n,
                share=n / total,
                mean_sigma=s1 / n,
                example_run_id=int(run_id),
                example_serial=e.get("device__serial", ""),
                example_sigma=float(sigma),
                example_findings=tuple(findings),
            )
        )
    out.sort(key=lambda c: (-c.n, c.key))
    return tuple(out)


def _focus_from(groups) -> GroupStats | None:
    """The focus group of :func:`_pass`, among the groups."""
    if not groups:
        return None
    return min(groups, key=lambda g: (-g.n, g.device_model_id, g.profile_id or 0))


def _histogram_from(group: GroupStats | None, p: _Pass) -> Histogram:
    rows = p["bin"]
    if group is None or not rows:
        return Histogram(group=group, width=None, edges=(), counts=(), passed=(), failed=())
    w = float(rows[0].width)
    by_bin = {int(r.bin): (int(r.n), int(r.passed), int(r.failed)) for r in rows}
    hi = max(group.max_sigma, group.sigma_limit or group.max_sigma)
    first = min(by_bin)
    last = max(max(by_bin), math.floor(hi / w + _EDGE_NUDGE))
    idx = range(first, last + 1)
    return Histogram(
        group=group,
        width=w,
        edges=tuple(round(i * w, 12) for i in range(first, last + 2)),
        counts=tuple(by_bin.get(i, (0, 0, 0))[0] for i in idx),
        passed=tuple(by_bin.get(i, (0, 0, 0))[1] for i in idx),
        failed=tuple(by_bin.get(i, (0, 0, 0))[2] for i in idx),
    )


def _boxes_from(p: _Pass, codes: dict[int, str]) -> tuple[BatchBox, ...]:
    values = np.array([(r.batch, r.sigma) for r in p["box"]], dtype=float).reshape(-1, 2)
    out = []
    for b in np.unique(values[:, 0]):  # one pass per batch (at most BOX_BATCHES), vectorised
        v = np.sort(values[values[:, 0] == b, 1])
        q1, med, q3 = np.percentile(v, [25, 50, 75])
        iqr = q3 - q1
        out.append(
            BatchBox(
                batch_id=int(b),
                batch=codes.get(int(b), str(int(b))),
                n=int(v.size),
                minimum=float(v[0]),
                q1=float(q1),
                median=float(med),
                q3=float(q3),
                maximum=float(v[-1]),
                lower_whisker=float(v[v >= q1 - 1.5 * iqr][0]),
                upper_whisker=float(v[v <= q3 + 1.5 * iqr][-1]),
                mean=float(v.mean()),
            )
        )
    out.sort(key=lambda x: x.batch)
    return tuple(out)


def _control_from(group: GroupStats | None, p: _Pass) -> ControlChart:
    rows = sorted(p["point"], key=lambda r: r.seq)  # at most `points` rows
    if group is None or not rows:
        return ControlChart(
            group=group,
            n=0,
            xbar=None,
            mr_bar=None,
            ucl_x=None,
            lcl_x=None,
            ucl_mr=None,
            beyond_x=0,
            beyond_mr=0,
            points=(),
        )
    n, beyond_x, beyond_mr, xbar, mr_bar = (
        rows[0].n,
        rows[0].beyond_x,
        rows[0].beyond_mr,
        rows[0].xbar,
        rows[0].mr_bar,
    )
    ucl_x = lcl_x = ucl_mr = None
    if mr_bar is not None:
        ucl_x, lcl_x, ucl_mr = xbar + E2 * mr_bar, xbar - E2 * mr_bar, D4 * mr_bar
    details = {
        r["id"]: r
        for r in BenchRun.objects.filter(pk__in=[int(r.run_id) for r in rows])
        .order_by()
        .values(
            "id",
            "device_id",
            "device__serial",
            "device__batch__code",
            "tested_at",
            "device__device_model__control_rules",
        )
    }
    pts = []
    for seq, run_id, _n, _bx, _bmr, x, mr, _xbar, _mr_bar in rows:
        d = details[int(run_id)]
        pts.append(
            ControlPoint(
                seq=int(seq),
                run_id=int(run_id),
                device_id=d["device_id"],
                serial=d["device__serial"],
                batch=d["device__batch__code"] or "",
                tested_at=d["tested_at"],
                sigma=float(x),
                moving_range=None if mr is None else float(mr),
                beyond_x=ucl_x is not None and not lcl_x <= x <= ucl_x,
                beyond_mr=mr is not None and ucl_mr is not None and mr > ucl_mr,
            )
        )
    rule_set = details[int(rows[0].run_id)]["device__device_model__control_rules"] or "none"
    sigma = warn_hi = warn_lo = None
    signals: tuple[ControlSignal, ...] = ()
    if mr_bar is not None and mr_bar > 0:
        rules = run_rules(
            [p.sigma for p in pts], centre=float(xbar), sigma=float(mr_bar) / D2, rule_set=rule_set
        )
        sigma, warn_hi, warn_lo = rules.sigma, rules.upper_warning, rules.lower_warning
        signals = tuple(
            ControlSignal(
                rule=r.rule,
                first_seq=pts[r.start].seq,
                last_seq=pts[r.stop].seq,
                seqs=tuple(pts[i].seq for i in r.points),
                run_ids=tuple(pts[i].run_id for i in r.points),
            )
            for r in rules.signals
        )
        marks: dict[int, list[str]] = {}
        for r in rules.signals:
            for i in r.points:
                marks.setdefault(i, []).append(r.rule)
        pts = [
            replace(p, rules=tuple(dict.fromkeys(marks[i]))) if i in marks else p
            for i, p in enumerate(pts)
        ]
    return ControlChart(
        group=group,
        n=int(n),
        xbar=float(xbar),
        mr_bar=None if mr_bar is None else float(mr_bar),
        ucl_x=ucl_x,
        lcl_x=lcl_x,
        ucl_mr=ucl_mr,
        beyond_x=_int(beyond_x),
        beyond_mr=_int(beyond_mr),
        points=tuple(pts),
        rule_set=rule_set,
        sigma=sigma,
        ucl_warning=warn_hi,
        lcl_warning=warn_lo,
        signals=signals,
    )


def _run_counts(f: StatsFilter) -> RunCounts:
    """Runs of the filter by state: one aggregate, no grouping (over the maintained tallies
    when they hold the filter's runs, :func:`_tallied`)."""
    if _tallied(f):
        a = _tallies(f).aggregate(
            **{
                name: Coalesce(Sum(col), 0)
                for name, col in (
                    ("total", "runs"),
                    ("counting", "counting"),
                    ("excluded", "excluded"),
                    ("in_progress", "in_progress"),
                    ("failed_analysis", "failed_analysis"),
                )
            }
        )
        return RunCounts(**a)
    a = (
        BenchRun.objects.filter(f.runs_q())
        .order_by()
        .aggregate(
            total=Count("id"),
            counting=Count("id", filter=_counting_q()),
            excluded=Count("id", filter=_done_q() & ~_counting_q()),
            in_progress=Count("id", filter=Q(status__in=[Status.QUEUED, Status.RUNNING])),
            failed_analysis=Count("id", filter=Q(status=Status.FAILED)),
        )
    )
    return RunCounts(**a)


def _summary_from(groups, device_counts, runs: RunCounts) -> Summary:
    devices = sum(r["n"] for r in device_counts.values())
    tested = sum(g.n for g in groups)
    return Summary(
        devices=devices,
        tested=tested,
        passed=sum(g.passed for g in groups),
        failed=sum(g.failed for g in groups),
        no_tolerance=sum(g.no_tolerance for g in groups),
        pending=devices - tested,
        runs=runs,
        groups=groups,
    )


def _sea_trials(f: StatsFilter) -> dict[tuple[int, int | None], tuple[int, float]]:
    qs = SeaTrialReference.objects.filter(status=Status.DONE, sigma_deg__isnull=False)
    if f.device_model is not None:
        qs = qs.filter(device_model_id=f.device_model)
    if f.profile is not None:
        qs = qs.filter(profile_id=f.profile)
    rows = (
        qs.values("device_model_id", "profile_id")
        .annotate(n=Count("id"), sigma=Avg("sigma_deg"))
        .order_by()
    )
    return {(r["device_model_id"], r["profile_id"]): (r["n"], r["sigma"]) for r in rows}


def _sea_from(groups, sea) -> tuple[SeaTrialRow, ...]:
    return tuple(
        SeaTrialRow(
            device_model_id=g.device_model_id,
            device_model=g.device_model,
            profile_id=g.profile_id,
            profile=g.profile,
            bench_n=g.n,
            bench_sigma=g.mean_sigma,
            sea_n=sea.get(g.key, (0, None))[0],
            sea_sigma=sea.get(g.key, (0, None))[1],
        )
        for g in groups
    )


def bissell_interval(
    cpk: float, n: int, confidence: float = CONFIDENCE
) -> tuple[float | None, float | None]:
    """Bissell's approximate two-sided confidence interval of Cpk ([2]).

    ``Ĉpk·(1 ± z·√(1/(9·n·Ĉpk²) + 1/(2·(n − 1))))``, ``z`` the standard normal quantile of
    ``(1 + confidence)/2``; the lower end alone is the one-sided bound at confidence
    ``(1 + confidence)/2``. Needs ``n ≥ 2`` and ``Ĉpk ≠ 0``; returns (None, None) otherwise.
    """
    if n < 2 or cpk == 0 or not math.isfinite(cpk):
        return None, None
    z = NormalDist().inv_cdf((1.0 + confidence) / 2.0)
    half = z * math.sqrt(1.0 / (9.0 * n * cpk * cpk) + 1.0 / (2.0 * (n - 1)))
    # |Ĉpk|: a line failing its limit (Ĉpk < 0) still gets low ≤ high.
    return cpk - abs(cpk) * half, cpk + abs(cpk) * half


def _capability(g: GroupStats, confidence: float) -> Capability:
    cpk = lo = hi = None
    if g.sigma_limit is not None and g.sd_sigma and g.n >= 2:
        cpk = (g.sigma_limit - g.mean_sigma) / (3.0 * g.sd_sigma)
        lo, hi = bissell_interval(cpk, g.n, confidence)
    return Capability(
        device_model_id=g.device_model_id,
        device_model=g.device_model,
        profile_id=g.profile_id,
        profile=g.profile,
        n=g.n,
        mean_sigma=g.mean_sigma,
        sd_sigma=g.sd_sigma,
        sigma_limit=g.sigma_limit,
        cpk=cpk,
        cpk_low=lo,
        cpk_high=hi,
        confidence=confidence,
    )


# --------------------------------------------------------------------------------------------
# public selectors


def summary(f: StatsFilter) -> Summary:
    """Devices tested, passed, failed and pending, and the per-(model, profile) groups."""
    tol = tolerance_map(f)
    groups = _groups_from(_pass(f, tol), tol, _labels(f))
    return _summary_from(groups, _device_counts(f), _run_counts(f))


def capability(f: StatsFilter, *, confidence: float = CONFIDENCE) -> tuple[Capability, ...]:
    """One-sided Cpk against the σ limit per (model, profile) group, with its interval."""
    tol = tolerance_map(f)
    return tuple(_capability(g, confidence) for g in _groups_from(_pass(f, tol), tol, _labels(f)))


def batch_rows(f: StatsFilter) -> tuple[BatchRow, ...]:
    """Devices, verdict counts and σ statistics per production batch, newest first."""
    return _batches_from(_pass(f, tolerance_map(f)), _device_counts(f))


def bench_comparison(f: StatsFilter) -> tuple[BenchRow, ...]:
    """Mean σ, runs and pass rate of every counting run (retests too), per model, profile and
    bench.

    ``delta_pct`` is the bench's mean σ against the run-weighted mean of all benches for the
    same model and profile, in percent: a bench drifting away shows here first.
    """
    return _benches_from(_pass(f, tolerance_map(f)), _labels(f), _sea_trials(f), _bench_codes(f))


def sea_trial_comparison(f: StatsFilter) -> tuple[SeaTrialRow, ...]:
    """Mean bench σ of the devices (deciding runs) against the mean sea-trial σ.

    Sea trials are matched on device model and profile only (they are not bench runs: the
    batch, bench, operator and date filters do not apply to them).
    """
    tol = tolerance_map(f)
    return _sea_from(_groups_from(_pass(f, tol), tol, _labels(f)), _sea_trials(f))


def failure_categories(f: StatsFilter) -> tuple[FailureCategory, ...]:
    """Failed devices by cause, most frequent first, each with its worst device's findings.

    The cause comes from the deciding run: ``mean`` when σ is within its limit but |mean|
    is not; otherwise the band of the error PSD that explains it (``analysis.spectral`` band
    split stored in the result summary): ``drift`` or ``noise`` when that band holds at least
    :data:`FINDING_SHARE` of the error variance (the larger if both), else ``motion``;
    ``unclassified`` when the result has no band split.
    """
    return _failures_from(_pass(f, tolerance_map(f)))


def _focus_only(f: StatsFilter, **kw) -> tuple[GroupStats | None, _Pass]:
    tol = tolerance_map(f)
    p = _pass(f, tol, **kw)
    return _focus_from(_groups_from(p, tol, _labels(f))), p


def histogram(f: StatsFilter, *, bins: int = 30) -> Histogram:
    """Histogram of the devices' σ in the focus group (see :func:`_pass`)."""
    group, p = _focus_only(f, bins=bins, points=1)
    return _histogram_from(group, p)


def batch_boxes(f: StatsFilter, *, batches: int = BOX_BATCHES) -> tuple[BatchBox, ...]:
    """Box statistics of device σ for the focus group's last tested batches (:func:`_pass`)."""
    _group, p = _focus_only(f, batches=batches, points=1)
    return _boxes_from(p, dict(ProductionBatch.objects.order_by().values_list("id", "code")))


def control_chart(f: StatsFilter, *, points: int = CONTROL_POINTS) -> ControlChart:
    """Individuals and moving-range chart of the focus group's device σ in test order; the
    limits use every deciding run, the last `points` come back (:func:`_pass`)."""
    group, p = _focus_only(f, points=points)
    return _control_from(group, p)


def dashboard(
    f: StatsFilter, *, bins: int = 30, points: int = CONTROL_POINTS, confidence: float = CONFIDENCE
) -> Dashboard:
    """Everything the managers' dashboard shows, in a fixed number of queries (ten): one
    statement passes over the runs (:func:`_pass`); the others read small tables, the
    population of devices, the run counts and the few rows drawn."""
    tol = tolerance_map(f)
    p = _pass(f, tol, bins=bins, points=points)
    labels = _labels(f)
    groups = _groups_from(p, tol, labels)
    counts = _device_counts(f)
    focus = _focus_from(groups)
    sea = _sea_trials(f)
    return Dashboard(
        filter=f,
        summary=_summary_from(groups, counts, _run_counts(f)),
        focus=focus,
        capability=tuple(_capability(g, confidence) for g in groups),
        histogram=_histogram_from(focus, p),
        control=_control_from(focus, p),
        boxes=_boxes_from(p, {b: r["batch__code"] for b, r in counts.items() if b is not None}),
        batches=_batches_from(p, counts),
        benches=_benches_from(p, labels, sea, _bench_codes(f)),
        sea_trials=_sea_from(groups, sea),
        failures=_failures_from(p),
    )


def batch_detail(batch_id: int) -> BatchDetail:
    """A batch: every device with its deciding run, verdict and certificate."""
    batch = get_object_or_404(ProductionBatch.objects.select_related("device_model"), pk=batch_id)
    f = StatsFilter(batch=batch.pk)
    tol = tolerance_map(f)
    counts = _device_counts(f)
    groups = _groups_from(_pass(f, tol, points=1), tol, _labels(f))
    latest_cert = Certificate.objects.filter(
        run=OuterRef("pk"), state=Certificate.State.ISSUED
    ).order_by("-issued_at", "-id")
    runs = {
        r["device_id"]: r
        for r in deciding_runs(f, tol)
        .annotate(
            cert_id=Subquery(latest_cert.values("id")[:1]),
            cert_number=Subquery(latest_cert.values("number")[:1]),
            cert_verdict=Subquery(latest_cert.values("verdict")[:1]),
        )
        .values(
            "id",
            "device_id",
            "tested_at",
            "bench__code",
            "operator__username",
            "profile__name",
            "profile__version",
            "sigma_deg",
            "mean_deg",
            "sigma_limit",
            "verdict",
            "verdict_source",
            "cert_id",
            "cert_number",
            "cert_verdict",
        )
    }
    devices = (
        Device.objects.filter(batch=batch)
        .annotate(n_runs=Count("bench_runs"))
        .order_by("serial")
        .values("id", "serial", "n_runs")
    )
    rows = []
    for d in devices:  # display rows: the figures above come from SQL aggregates
        r = runs.get(d["id"], {})
        rows.append(
            BatchDevice(
                device_id=d["id"],
                serial=d["serial"],
                runs=d["n_runs"],
                run_id=r.get("id"),
                tested_at=r.get("tested_at"),
                bench=r.get("bench__code") or "",
                operator=r.get("operator__username") or "",
                profile=_profile_label(r["profile__name"], r["profile__version"]) if r else "",
                sigma=r.get("sigma_deg"),
                mean=r.get("mean_deg"),
                sigma_limit=r.get("sigma_limit"),
                verdict=r.get("verdict"),
                verdict_source=r.get("verdict_source"),
                certificate_id=r.get("cert_id"),
                certificate_number=r.get("cert_number") or "",
                certificate_verdict=r.get("cert_verdict") or "",
            )
        )
    return BatchDetail(
        batch=batch, summary=_summary_from(groups, counts, _run_counts(f)), devices=tuple(rows)
    )


def device_history(device_id: int) -> DeviceHistory:
    """A device: every run (any state) with its verdict, and every certificate."""
    device = get_object_or_404(Device.objects.select_related("device_model", "batch"), pk=device_id)
    f = StatsFilter(device_model=device.device_model_id)
    tol = tolerance_map(f)
    deciding = deciding_runs(f, tol, devices=Q(device=device)).values("pk")
    runs = (
        _with_verdict(BenchRun.objects.filter(device=device), tol)
        .annotate(
            counts=ExpressionWrapper(_counting_q(), output_field=BooleanField()),
            deciding=ExpressionWrapper(Q(pk__in=deciding), output_field=BooleanField()),
        )
        .order_by("-tested_at", "-id")
        .values(
            "id",
            "tested_at",
            "bench__code",
            "operator__username",
            "profile__name",
            "profile__version",
            "method",
            "status",
            "sigma_deg",
            "mean_deg",
            "motion_valid",
            "bench_in_calibration",
            "counts",
            "deciding",
            "sigma_limit",
            "verdict",
        )
    )
    run_rows = tuple(
        DeviceRun(
            run_id=r["id"],
            tested_at=r["tested_at"],
            bench=r["bench__code"],
            operator=r["operator__username"],
            profile=_profile_label(r["profile__name"], r["profile__version"]),
            method=r["method"],
            status=r["status"],
            sigma=r["sigma_deg"],
            mean=r["mean_deg"],
            motion_valid=r["motion_valid"],
            bench_in_calibration=r["bench_in_calibration"],
            counts=bool(r["counts"]),
            deciding=bool(r["deciding"]),
            sigma_limit=r["sigma_limit"],
            verdict=r["verdict"] if r["counts"] else None,
        )
        for r in runs
    )
    certs = tuple(
        DeviceCertificate(
            certificate_id=c["id"],
            number=c["number"] or "",
            state=c["state"],
            verdict=c["verdict"],
            run_id=c["run_id"],
            tolerance=c["tolerance__name"],
            issued_at=c["issued_at"],
            revoked_at=c["revoked_at"],
        )
        for c in Certificate.objects.filter(run__device=device)
        .order_by("-issued_at", "-prepared_at", "-id")
        .values(
            "id",
            "number",
            "state",
            "verdict",
            "run_id",
            "tolerance__name",
            "issued_at",
            "revoked_at",
        )
    )
    verdict = next((r.verdict for r in run_rows if r.deciding), None)
    return DeviceHistory(device=device, runs=run_rows, certificates=certs, verdict=verdict)


# --------------------------------------------------------------------------------------------
# helpers


def _sd(n: int, s1: float | None, s2: float | None) -> float | None:
    """Sample standard deviation ``√((Σx² − (Σx)²/n)/(n − 1))`` from aggregated sums.

    From the sums rather than ``StdDev``: the deciding rows are grouped in a wrapping SELECT,
    and Django's SQLite ``STDDEV_SAMP`` raises on a group of one value anyway. σ values are
    O(0.1–10°) with spreads far above 1e-8 of their size, so the cancellation costs no
    visible digit.
    """
    if n is None or n < 2 or s1 is None:
        return None
    var = (s2 - s1 * s1 / n) / (n - 1)
    # Equal values leave a rounding residue of the order of eps·Σx²/n, not a spread.
    if var <= 1e-12 * s2 / n:
        return 0.0
    return math.sqrt(var)


def _rate(passed: int, failed: int) -> float | None:
    return passed / (passed + failed) if passed + failed else None


def _model_label(manufacturer: str | None, name: str | None) -> str:
    return " ".join(p for p in (manufacturer, name) if p)


def _profile_label(name: str | None, version: int | None) -> str:
    if name is None:
        return str(_("no profile"))
    return f"{name} v{version}"


def nonconformances(*, batch_id: int | None = None, open_only: bool = False, limit: int = 200):
    """Non-conformance records, newest first, with batch, model and people: one query."""
    from .models import Disposition, NonConformance

    qs = NonConformance.objects.select_related("batch__device_model", "opened_by", "disposition_by")
    if batch_id is not None:
        qs = qs.filter(batch_id=batch_id)
    if open_only:
        qs = qs.filter(disposition=Disposition.OPEN)
    return list(qs.order_by("-opened_at", "-id")[:limit])


def nonconformance(pk: int):
    """One non-conformance record (404 when none)."""
    from .models import NonConformance

    return get_object_or_404(
        NonConformance.objects.select_related(
            "batch__device_model", "first_run", "opened_by", "disposition_by"
        ),
        pk=pk,
    )
