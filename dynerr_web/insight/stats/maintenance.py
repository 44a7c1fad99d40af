"""Keeping :class:`~dynerr_web.insight.stats.models.CountingRun` and
:class:`~dynerr_web.insight.stats.models.RunTally` exact.

:func:`refresh_devices` recomputes the rows of some devices from their runs and certificates
(the same rules as :func:`~dynerr_web.insight.stats.selectors.counting_runs`), then the tallies of
their batches; the signal handlers of :func:`connect` call it whenever a run, a certificate
or a device is saved or deleted, inside the writer's transaction, and a tolerance's save or
delete recomputes its device model's tallies (a run's verdict rests on it).
:func:`rebuild` recomputes every row (after a bulk load, in the migrations that made the
tables, or to check the maintained rows: :func:`computed_rows`, :func:`computed_tallies`).

A tally row is keyed by (device model, batch, profile, bench); it is always rewritten whole
with every other row of its batch (or, for devices without a batch, of its device model's
unbatched devices), so a :class:`Scope` — batches, unbatched models, whole models — names
the rows to rewrite and the runs they are computed from alike.
"""

from __future__ import annotations

import threading
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

from django.db import transaction
from django.db.models import Count, F, Max, Min, OuterRef, Q, Subquery, Sum
from django.db.models.signals import post_delete, post_save, pre_save

from dynerr_web.certification.models import Certificate, Tolerance
from dynerr_web.certification.selectors import run_standing
from dynerr_web.certification.standing import counts_as_passed
from dynerr_web.core.jobs import send_task_on_commit
from dynerr_web.lab.benches.models import Bench
from dynerr_web.lab.standards.models import ReferenceStandard, StandardCalibration
from dynerr_web.registry.models import Device, DeviceModel, ProductionBatch
from dynerr_web.testing.benchruns.models import (
    AnalysisResult,
    BenchRun,
    SharedLogJustification,
    Status,
)

from .filters import StatsFilter
from .models import CountingRun, RunTally

__all__ = [
    "TALLY_COLUMNS",
    "Scope",
    "computed_rows",
    "computed_tallies",
    "connect",
    "deferred",
    "rebuild",
    "rebuild_counting_runs",
    "rebuild_tallies",
    "refresh_devices",
    "refresh_tallies",
]

#: Columns compared by :func:`computed_rows` and written by :func:`refresh_devices`.
COLUMNS = (
    "run_id",
    "device_id",
    "device_model_id",
    "batch_id",
    "profile_id",
    "bench_id",
    "operator_id",
    "tested_at",
    "sigma_deg",
    "mean_deg",
    "certified",
    "certificate_verdict",
    "deciding",
    "verdict",
)


def computed_rows(device_ids: Iterable[int] | None = None) -> list[tuple]:
    """The rows :class:`CountingRun` must hold for `device_ids` (all devices when None),
    computed from scratch, ordered by run id."""
    from .selectors.runs import _counting_q  # the one definition of "counts"

    issued = Certificate.objects.filter(run=OuterRef("pk"), state=Certificate.State.ISSUED)
    qs = BenchRun.objects.filter(_counting_q()).order_by()
    if device_ids is not None:
        qs = qs.filter(device_id__in=list(device_ids))
    rows = qs.annotate(cert_verdict=Subquery(issued.values("verdict")[:1])).values_list(
        "id",
        "device_id",
        "device__device_model_id",
        "device__batch_id",
        "profile_id",
        "bench_id",
        "operator_id",
        "tested_at",
        "sigma_deg",
        "mean_deg",
        "cert_verdict",
    )
    out = [(*r[:10], r[10] is not None, r[10] or "") for r in rows]
    # The deciding run of each device: certified first, then the latest (tested_at, id).
    best: dict[int, tuple] = {}
    for r in out:  # one pass over the runs of the devices asked for
        k = (r[10], r[7], r[0])
        if r[1] not in best or k > best[r[1]][0]:
            best[r[1]] = (k, r[0])
    deciding = {v[1] for v in best.values()}
    verdicts = _verdicts(out)
    return sorted((*r, r[0] in deciding, verdicts[r[0]]) for r in out)


def _verdicts(rows: list[tuple]) -> dict[int, str]:
    """The statistics' verdict of each counting row (run id, …, certified, certificate
    verdict): an issued certificate's verdict, else the run's standing against the applicable
    tolerance (:func:`dynerr_web.certification.selectors.run_standing`, the one definition of
    "passed"), ``no_tolerance`` without one."""
    from . import selectors  # the applicable tolerance and the verdict codes

    tol = selectors.tolerance_map()
    out: dict[int, str] = {}
    pending: dict[int, int] = {}  # run id -> tolerance id
    for r in rows:
        run_id, model_id, profile_id, certified, cert_verdict = r[0], r[2], r[4], r[10], r[11]
        if certified:
            out[run_id] = selectors.PASS if counts_as_passed(cert_verdict) else selectors.FAIL
            continue
        limits = tol.limits.get((model_id, profile_id))
        if limits is None:
            out[run_id] = selectors.NO_TOLERANCE
        else:
            pending[run_id] = limits[0]
    if pending:
        tolerances = Tolerance.objects.in_bulk(set(pending.values()))
        runs = BenchRun.objects.filter(pk__in=list(pending)).select_related(
            "result", "bench", "device__device_model", "program", "profile"
        )
        for run in runs:  # the uncertified counting runs with a tolerance
            verdict = run_standing(run=run, tolerance=tolerances[pending[run.pk]])
            out[run.pk] = selectors.PASS if counts_as_passed(verdict) else selectors.FAIL
    return out


def _write(rows: list[tuple]) -> None:
    CountingRun.objects.bulk_create(
        [CountingRun(**dict(zip(COLUMNS, r, strict=True))) for r in rows], batch_size=2000
    )


@dataclass
class _Pending:
    """What the refreshes inside :func:`deferred` named: devices, and tally scopes (each as it
    was when named: where a moved device was, too)."""

    devices: set[int] = field(default_factory=set)
    scope: Scope | None = None

    def add(self, scope: Scope) -> None:
        self.scope = scope if self.scope is None else self.scope | scope


_deferring = threading.local()


def _pending() -> _Pending | None:
    return getattr(_deferring, "pending", None)


@contextmanager
def deferred() -> Iterator[None]:
    """Inside the block, :func:`refresh_devices` and :func:`refresh_tallies` only note what
    they would rewrite; leaving it, one refresh rewrites all of it.

    Every refresh recomputes its rows from the database, so the rows after the block are the
    ones the refreshes one by one would have left (a run saved, then its result, then its
    certificate: three refreshes of one device, the last one standing) — written once. For
    writers of many rows at a time (the test data builders); nested blocks write at the end
    of the outermost, in this thread only. A block left by an exception writes nothing (its
    writer's transaction is the one to roll back). Outside a transaction nothing is deferred:
    each save commits there, and what it sends on commit (the control-chart check) runs at
    once and reads the rows.
    """
    if _pending() is not None or not transaction.get_connection().in_atomic_block:
        yield
        return
    _deferring.pending = pending = _Pending()
    try:
        yield
    finally:
        _deferring.pending = None
    if pending.devices:
        refresh_devices(pending.devices, also=pending.scope)
    elif pending.scope:
        refresh_tallies(pending.scope)


@transaction.atomic
def refresh_devices(device_ids: Iterable[int], *, also: Scope | None = None) -> None:
    """Rewrite the :class:`CountingRun` rows of these devices from their runs, then the
    :class:`RunTally` rows of their batches (and of `also`: where a device was before)."""
    ids = sorted({int(d) for d in device_ids if d is not None})
    if not ids:
        return
    pending = _pending()
    if pending is not None:
        pending.devices.update(ids)
        scope = Scope.of_devices(ids)
        pending.add(scope if also is None else scope | also)
        return
    CountingRun.objects.filter(device_id__in=ids).delete()
    _write(computed_rows(ids))
    scope = Scope.of_devices(ids)
    refresh_tallies(scope if also is None else scope | also)


@transaction.atomic
def rebuild(chunk: int = 5000) -> int:
    """Recompute every row, `chunk` devices at a time, then every tally; returns the
    counting rows written."""
    n = rebuild_counting_runs(chunk)
    rebuild_tallies(chunk=max(1, chunk // 50))
    return n


@transaction.atomic
def rebuild_counting_runs(chunk: int = 5000) -> int:
    """Recompute every :class:`CountingRun` row, `chunk` devices at a time; returns the rows
    written (the migration that made the table: the tallies came later)."""
    CountingRun.objects.all().delete()
    ids = list(Device.objects.order_by("pk").values_list("pk", flat=True))
    n = 0
    for lo in range(0, len(ids), chunk):  # chunks of devices, not statistics
        rows = computed_rows(ids[lo : lo + chunk])
        _write(rows)
        n += len(rows)
    return n


# --------------------------------------------------------------------------------------------
# tallies


#: Columns compared by :func:`computed_tallies` and written by :func:`refresh_tallies`.
TALLY_COLUMNS = (
    "device_model_id",
    "batch_id",
    "profile_id",
    "bench_id",
    "runs",
    "counting",
    "excluded",
    "in_progress",
    "failed_analysis",
    "passed",
    "failed",
    "no_tolerance",
    "sigma_sum",
    "sigma_sq_sum",
    "sigma_min",
    "sigma_max",
)


@dataclass(frozen=True)
class Scope:
    """Tally rows named by their key: whole batches, the unbatched devices of some models,
    whole device models. ``q()`` selects them on RunTally or CountingRun (``device_model``,
    ``batch`` fields), ``q("device__")`` their runs on BenchRun."""

    batches: frozenset[int] = frozenset()
    unbatched_models: frozenset[int] = frozenset()
    models: frozenset[int] = frozenset()

    @classmethod
    def of_devices(cls, device_ids: Iterable[int]) -> Scope:
        pairs = (
            Device.objects.filter(pk__in=list(device_ids))
            .order_by()
            .values_list("device_model_id", "batch_id")
            .distinct()
        )
        return cls.of_pairs(pairs)

    @classmethod
    def of_pairs(cls, pairs: Iterable[tuple[int, int | None]]) -> Scope:
        """The batches of (device model, batch) pairs; the model's unbatched devices for a
        pair without a batch."""
        pairs = list(pairs)
        return cls(
            batches=frozenset(b for _m, b in pairs if b is not None),
            unbatched_models=frozenset(m for m, b in pairs if b is None),
        )

    def __or__(self, other: Scope) -> Scope:
        return Scope(
            self.batches | other.batches,
            self.unbatched_models | other.unbatched_models,
            self.models | other.models,
        )

    def __bool__(self) -> bool:
        return bool(self.batches or self.unbatched_models or self.models)

    def q(self, prefix: str = "") -> Q:
        q = Q(pk__in=[])
        if self.batches:
            q |= Q(**{f"{prefix}batch_id__in": sorted(self.batches)})
        if self.unbatched_models:
            q |= Q(
                **{
                    f"{prefix}batch__isnull": True,
                    f"{prefix}device_model_id__in": sorted(self.unbatched_models),
                }
            )
        if self.models:
            q |= Q(**{f"{prefix}device_model_id__in": sorted(self.models)})
        return q


def computed_tallies(scope: Scope | None = None) -> list[tuple]:
    """The rows :class:`RunTally` must hold for `scope` (every row when None), computed from
    scratch from the runs (states) and the counting runs with their verdicts, ordered by key.

    The verdicts are those of the dashboard's own rows (``selectors.runs._verdict_rows``: the
    certificate's, else the run against the applicable tolerance), so a tallied figure is the
    figure a scan of the runs gives.
    """
    from . import selectors  # the one definition of "counts" and of a run's verdict
    from .selectors.runs import _counting_q, _done_q, _verdict_rows

    runs = BenchRun.objects.order_by()
    counting = _verdict_rows(StatsFilter(), selectors.tolerance_map())
    if scope is not None:
        runs, counting = runs.filter(scope.q("device__")), counting.filter(scope.q())
    key = ("device__device_model_id", "device__batch_id", "profile_id", "bench_id")
    states = {
        r[:4]: r[4:]
        for r in runs.values_list(*key).annotate(
            t_runs=Count("id"),
            t_counting=Count("id", filter=_counting_q()),
            t_excluded=Count("id", filter=_done_q() & ~_counting_q()),
            t_in_progress=Count("id", filter=Q(status__in=[Status.QUEUED, Status.RUNNING])),
            t_failed_analysis=Count("id", filter=Q(status=Status.FAILED)),
        )
    }
    verdicts = {
        r[:4]: r[4:]
        for r in counting.values_list(
            "device_model_id", "batch_id", "profile_id", "bench_id"
        ).annotate(
            t_passed=Count("run_id", filter=Q(verdict=selectors.PASS)),
            t_failed=Count("run_id", filter=Q(verdict=selectors.FAIL)),
            t_no_tolerance=Count("run_id", filter=Q(verdict=selectors.NO_TOLERANCE)),
            t_s1=Sum("sigma_deg"),
            t_s2=Sum(F("sigma_deg") * F("sigma_deg")),
            t_lo=Min("sigma_deg"),
            t_hi=Max("sigma_deg"),
        )
    }
    none = (0, 0, 0, None, None, None, None)
    return sorted(((*k, *v, *verdicts.get(k, none)) for k, v in states.items()), key=_tally_key)


def _tally_key(r: tuple) -> tuple:
    return tuple(-1 if v is None else v for v in r[:4])


@transaction.atomic
def refresh_tallies(scope: Scope) -> None:
    """Rewrite the :class:`RunTally` rows of `scope` from the runs."""
    if not scope:
        return
    pending = _pending()
    if pending is not None:
        pending.add(scope)
        return
    RunTally.objects.filter(scope.q()).delete()
    _write_tallies(computed_tallies(scope))


def _write_tallies(rows: list[tuple]) -> None:
    RunTally.objects.bulk_create(
        [RunTally(**dict(zip(TALLY_COLUMNS, r, strict=True))) for r in rows], batch_size=2000
    )


@transaction.atomic
def rebuild_tallies(chunk: int = 100) -> int:
    """Recompute every tally, `chunk` batches at a time; returns the rows written."""
    RunTally.objects.all().delete()
    ids = list(ProductionBatch.objects.order_by("pk").values_list("pk", flat=True))
    scopes = [Scope(batches=frozenset(ids[lo : lo + chunk])) for lo in range(0, len(ids), chunk)]
    models = (
        Device.objects.filter(batch__isnull=True)
        .order_by()
        .values_list("device_model_id", flat=True)
        .distinct()
    )
    scopes.append(Scope(unbatched_models=frozenset(models)))
    n = 0
    for scope in scopes:  # chunks of batches, not statistics
        if scope:
            rows = computed_tallies(scope)
            _write_tallies(rows)
            n += len(rows)
    return n


# Fixtures (``raw`` saves) are followed too: each refresh recomputes from the rows already
# there, so the order in which a fixture loads runs and certificates does not matter.


#: The runs-by-state column a run of each status counts in (``computed_tallies``): queued and
#: running are both "in progress", so that step moves no tally.
_STATE_COLUMN = {
    Status.QUEUED: "in_progress",
    Status.RUNNING: "in_progress",
    Status.FAILED: "failed_analysis",
    Status.DONE: "done",
}


def _tally_place(status, device_id, profile_id, bench_id) -> tuple:
    """Where a run counts in the tallies: its state column and its tally row's run-side key
    (its device stands for the device's model and batch, which only a device save moves)."""
    return (_STATE_COLUMN.get(status, status), device_id, profile_id, bench_id)


def _before_run(sender, instance, raw=False, **kwargs):
    # Whether the saved run held counting rows (only a done run is counted, ``_counting_q``),
    # and where it counted in the tallies: one query for both.
    was = None
    if instance.pk is not None:
        was = (
            BenchRun.objects.filter(pk=instance.pk)
            .values_list("status", "device_id", "profile_id", "bench_id")
            .first()
        )
    instance._stats_was_done = was is not None and was[0] == Status.DONE
    instance._stats_was_place = None if was is None else _tally_place(*was)


def _on_run(sender, instance, **kwargs):
    saved = kwargs.get("signal") is post_save
    if saved and instance.status != Status.DONE and not getattr(instance, "_stats_was_done", True):
        # Queued, running or failed, before and after: no counting row of the device moves
        # (only done runs are counted and decide), only the runs-by-state tallies do — and
        # not even those when the run counts where it did (queued → running, a retry's save).
        place = _tally_place(
            instance.status, instance.device_id, instance.profile_id, instance.bench_id
        )
        if place != getattr(instance, "_stats_was_place", None):
            refresh_tallies(Scope.of_devices([instance.device_id]))
        return
    devices = {instance.device_id}
    if kwargs.get("signal") is post_save and instance.status == Status.DONE:
        # The shared-log condition of the runs holding one of this run's files changes too.
        devices |= set(
            BenchRun.objects.filter(raw_files__in=instance.raw_files.all())
            .exclude(pk=instance.pk)
            .values_list("device_id", flat=True)
        )
    refresh_devices(devices)
    if kwargs.get("signal") is post_save and instance.status == Status.DONE:
        # After the commit, the run rules of the run's control chart (stats.tasks); best
        # effort like the analysis tasks: a broker that refuses it is logged.
        send_task_on_commit("stats.control_rules_check", instance.pk)


def _on_certificate(sender, instance, **kwargs):
    refresh_devices(BenchRun.objects.filter(pk=instance.run_id).values_list("device_id", flat=True))


def _before_device(sender, instance, raw=False, **kwargs):
    # Where a changed device was: its old batch's tallies lose its runs.
    if instance.pk is not None:
        instance._stats_was = Scope.of_devices([instance.pk])


def _on_device(sender, instance, created=False, **kwargs):
    # A new device has no runs; a changed one may have a new model or batch.
    if not created:
        refresh_devices([instance.pk], also=getattr(instance, "_stats_was", None))


def _before_tolerance(sender, instance, **kwargs):
    if instance.pk is not None:
        instance._stats_was = list(
            Tolerance.objects.filter(pk=instance.pk).values_list("device_model_id", flat=True)
        )


def _on_tolerance(sender, instance, **kwargs):
    # The verdict of every run of the model against its tolerance may change.
    models = {instance.device_model_id, *getattr(instance, "_stats_was", ())}
    _refresh_models(m for m in models if m is not None)


def _refresh_models(model_ids: Iterable[int]) -> None:
    ids = sorted(set(model_ids))
    refresh_devices(
        Device.objects.filter(device_model_id__in=ids).values_list("pk", flat=True),
        also=Scope(models=frozenset(ids)),
    )


def _on_device_model(sender, instance, created=False, **kwargs):
    # Its environmental limits are a certification condition of its runs.
    if not created:
        _refresh_models([instance.pk])


def _on_bench(sender, instance, created=False, **kwargs):
    # Its calibration dates are a certification condition of its runs.
    if not created:
        refresh_devices(
            BenchRun.objects.filter(bench=instance).values_list("device_id", flat=True).distinct()
        )


def _on_run_part(sender, instance, **kwargs):
    # A result or a shared-log justification: a certification condition of its run, which
    # counts only once done (a result written before its run's status is: the run's own save
    # to done refreshes the device then).
    refresh_devices(
        BenchRun.objects.filter(pk=instance.run_id, status=Status.DONE).values_list(
            "device_id", flat=True
        )
    )


def _on_standard(sender, instance: ReferenceStandard | StandardCalibration, **kwargs) -> None:
    """A reference standard saved (found out of tolerance, say) or given a calibration
    certificate (the last good one bounds the affected period): the conditions of the runs
    it supported changed outside their own rows."""
    standard_id = instance.pk if isinstance(instance, ReferenceStandard) else instance.standard_id
    refresh_devices(
        BenchRun.objects.filter(reference_links__standard_id=standard_id).values_list(
            "device_id", flat=True
        )
    )


def connect() -> None:
    """Register the handlers (from ``InsightConfig.ready``)."""
    uid = "stats.maintenance"
    pre_save.connect(_before_run, sender=BenchRun, dispatch_uid=f"{uid}.run.before")
    post_save.connect(_on_run, sender=BenchRun, dispatch_uid=f"{uid}.run.save")
    post_delete.connect(_on_run, sender=BenchRun, dispatch_uid=f"{uid}.run.delete")
    post_save.connect(_on_certificate, sender=Certificate, dispatch_uid=f"{uid}.cert.save")
    post_delete.connect(_on_certificate, sender=Certificate, dispatch_uid=f"{uid}.cert.delete")
    pre_save.connect(_before_device, sender=Device, dispatch_uid=f"{uid}.device.before")
    post_save.connect(_on_device, sender=Device, dispatch_uid=f"{uid}.device.save")
    pre_save.connect(_before_tolerance, sender=Tolerance, dispatch_uid=f"{uid}.tol.before")
    post_save.connect(_on_tolerance, sender=Tolerance, dispatch_uid=f"{uid}.tol.save")
    post_delete.connect(_on_tolerance, sender=Tolerance, dispatch_uid=f"{uid}.tol.delete")
    post_save.connect(_on_device_model, sender=DeviceModel, dispatch_uid=f"{uid}.model.save")
    post_save.connect(_on_bench, sender=Bench, dispatch_uid=f"{uid}.bench.save")
    for model, name in ((AnalysisResult, "result"), (SharedLogJustification, "justification")):
        post_save.connect(_on_run_part, sender=model, dispatch_uid=f"{uid}.{name}.save")
        post_delete.connect(_on_run_part, sender=model, dispatch_uid=f"{uid}.{name}.delete")
    post_save.connect(_on_standard, sender=ReferenceStandard, dispatch_uid=f"{uid}.standard")
    post_save.connect(_on_standard, sender=StandardCalibration, dispatch_uid=f"{uid}.calibration")
