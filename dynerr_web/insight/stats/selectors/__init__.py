"""Production-batch statistics, computed in the database.

Every figure is an SQL aggregate over the runs a
:class:`~dynerr_web.insight.stats.filters.StatsFilter` selects; Python only turns a handful of
aggregated rows into results. The number of queries of each selector is fixed, whatever the number
of devices and runs, and the runs are read once per page: one statement (:func:`_pass`) over the
maintained :class:`~dynerr_web.insight.stats.models.CountingRun` rows feeds every figure, its
branches named query parts (:func:`_parts`) each with its own row type. A new statistic is one part,
one ``_…_from`` building its result dataclass, one serializer field and one template block.

Figures over *every* run rather than one per device — the runs by state and the bench-by-bench
comparison — come from the maintained :class:`~dynerr_web.insight.stats.models.RunTally` rows (one
per device model, batch, profile and bench) whenever the filter restricts nothing else
(:func:`_tallied`); an operator or a date range reads the runs themselves. Both give the same counts
(``tests/web/insight/stats/test_tallies.py`` compares them after every kind of write).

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
   :class:`~dynerr_web.certification.models.Tolerance` of the device model and the run's profile
   — by the one definition of "passed" (:mod:`dynerr_web.certification.standing`): passed when
   the decision a certificate prepared now would freeze passes (the tolerance's decision rule
   on ``k·σ``, the uncertainty budget, the mean and band limits) *and* no certification
   condition of the run fails (record length, motion, environment, calibration, …); failed
   otherwise. It is computed in Python when the row is maintained
   (:attr:`~dynerr_web.insight.stats.models.CountingRun.verdict`), never re-derived in SQL;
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

from dynerr_web.insight.stats.filters import StatsFilter
from dynerr_web.registry.models import ProductionBatch

from .common import (
    BOX_BATCHES,
    CONFIDENCE,
    CONTROL_POINTS,
    D4,
    E2,
    FAIL,
    FAILURE_CATEGORIES,
    FINDING_SHARE,
    NO_TOLERANCE,
    PASS,
)
from .figures import (
    _batches_from,
    _bench_codes,
    _benches_from,
    _boxes_from,
    _capability,
    _control_from,
    _device_counts,
    _failures_from,
    _focus_from,
    _groups_from,
    _histogram_from,
    _labels,
    _run_counts,
    _sea_from,
    _sea_trials,
    _summary_from,
    bissell_interval,
    nice_bin_width,
)
from .records import batch_detail, device_history, nonconformance, nonconformances
from .results import (
    BatchBox,
    BatchDetail,
    BatchDevice,
    BatchRow,
    BenchRow,
    Capability,
    ControlChart,
    ControlPoint,
    ControlSignal,
    Dashboard,
    DeviceCertificate,
    DeviceHistory,
    DeviceRun,
    FailureCategory,
    GroupStats,
    Histogram,
    RunCounts,
    SeaTrialRow,
    Summary,
)
from .runs import ToleranceMap, counting_runs, deciding_runs, device_rows, tolerance_map
from .statement import _Pass, _pass

__all__ = [
    "D4",
    "E2",
    "FAIL",
    "FAILURE_CATEGORIES",
    "FINDING_SHARE",
    "NO_TOLERANCE",
    "PASS",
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
