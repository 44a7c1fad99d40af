"""Each figure's result built from the statement's rows (one ``_…_from`` per figure)."""

from __future__ import annotations

import datetime as dt
import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from statistics import NormalDist
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from django.db import connection
from django.db.models import (
    Avg,
    Count,
    Q,
    Sum,
)
from django.db.models.functions import Coalesce
from django.utils.translation import gettext_lazy as _

from analysis.control import D2, run_rules
from dynerr_web.core.findings import finding_texts
from dynerr_web.insight.stats.filters import StatsFilter
from dynerr_web.lab.benches.models import Bench
from dynerr_web.lab.seastates.models import SeaStateProfile
from dynerr_web.registry.models import DeviceModel, ProductionBatch
from dynerr_web.testing.benchruns import summary as rsum
from dynerr_web.testing.benchruns.models import BenchRun, Status
from dynerr_web.testing.seatrials.models import SeaTrialReference

from . import statement
from .common import (
    _EDGE_NUDGE,
    CONFIDENCE,
    D4,
    E2,
    FAILURE_CATEGORIES,
    _model_label,
    _profile_label,
    _sd,
)
from .results import (
    BatchBox,
    BatchRow,
    BenchRow,
    Capability,
    ControlChart,
    ControlPoint,
    ControlSignal,
    FailureCategory,
    GroupStats,
    Histogram,
    RunCounts,
    SeaTrialRow,
    Summary,
)
from .runs import ToleranceMap, _counting_q, _devices, _done_q
from .statement import _CAUSES, _WIDTHS, _GroupSums, _int, _Pass, _Statement, _tallies

if TYPE_CHECKING:
    from analysis.control import RuleSet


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
#: ``values()`` lookups of a run's result summary's findings (keys named by benchruns.summary).
_FINDINGS = f"result__{rsum.FIELD}__{rsum.FINDINGS}"
_FINDING_DETAILS = f"result__{rsum.FIELD}__{rsum.FINDING_DETAILS}"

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
    examples: dict[int, Mapping[str, Any]] = {
        e["id"]: e
        for e in BenchRun.objects.filter(pk__in=worst or [0])
        .order_by()
        .values(
            "id",
            "device__serial",
            _FINDINGS,
            _FINDING_DETAILS,
        )
    }
    total = sum(_int(r.n) for r in rows)
    out = []
    for cause, run_id, n, s1, sigma in rows:  # one per cause
        key, n, e = _CAUSES[int(cause)], _int(n), examples.get(int(run_id), {})
        # worded by code in the active language (the English texts as fallback)
        findings = finding_texts(e.get(_FINDINGS) or [], e.get(_FINDING_DETAILS) or [])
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
    assert group.max_sigma is not None  # a group with binned runs has its largest σ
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
    # DeviceModel.control_rules holds a RuleSet (its choices)
    rule_set = cast(
        "RuleSet", details[int(rows[0].run_id)]["device__device_model__control_rules"] or "none"
    )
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
    if statement._tallied(f):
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
        assert g.mean_sigma is not None  # a group with a spread has its mean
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
