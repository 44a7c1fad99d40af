"""Which runs count and which run decides a device: the row-level ORM queries."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from django.db.models import (
    BooleanField,
    Case,
    Exists,
    ExpressionWrapper,
    F,
    FilteredRelation,
    FloatField,
    OuterRef,
    Q,
    QuerySet,
    Subquery,
    Value,
    When,
    Window,
)
from django.db.models.functions import Abs, Cast, RowNumber

from dynerr_web.certification.models import Certificate, Tolerance
from dynerr_web.insight.stats.filters import StatsFilter
from dynerr_web.insight.stats.models import CountingRun
from dynerr_web.registry.models import Device
from dynerr_web.testing.benchruns.models import BenchRun, Method, Status

from .common import _FAILING, _PASSING, _model_label, _profile_label

# --------------------------------------------------------------------------------------------
# tolerances and verdicts


@dataclass(frozen=True)
class ToleranceMap:
    """The applicable tolerance per (device model id, profile id).

    ``limits`` maps each pair to ``(tolerance id, σ limit, |mean| limit)``; the σ limit is the
    limit on σ itself, ``sigma_limit_deg / sigma_factor`` (a tolerance bounds k·σ), the mean
    limit None when the tolerance has none.
    """

    limits: dict[tuple[int, int | None], tuple[int, float, float | None]]
    #: ``(L, k)`` of each pair's tolerance: the limit on k·σ, deg, and the factor k.
    factors: dict[tuple[int, int | None], tuple[float, float]] = field(default_factory=dict)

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
    limits: dict[tuple[int, int | None], tuple[int, float, float | None]] = {}
    factors: dict[tuple[int, int | None], tuple[float, float]] = {}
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
    on bench runs, ``device_model`` on :class:`~dynerr_web.insight.stats.models.CountingRun`).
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
    <dynerr_web.insight.stats.models.CountingRun.verdict>`: the certificate's, else the run's
    standing against its tolerance, ``dynerr_web.certification.standing``); None for a run that does
    not count. The applicable tolerance is joined for the limits (one LEFT JOIN restricted to the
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
    :class:`~dynerr_web.insight.stats.models.CountingRun` rows (one table, no join but the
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
) -> QuerySet[Any]:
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
