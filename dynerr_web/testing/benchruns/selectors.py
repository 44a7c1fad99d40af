"""Reads for bench runs, raw files, results and deterministic series.

List pages never load the curves (the largest JSON); detail pages load one result.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass

from django.db.models import Count, Prefetch, Q, QuerySet

from dynerr_web.rawfiles.models import RawFile

from .models import (
    AnalysisResult,
    BenchRun,
    BenchRunRawFile,
    DeterministicSeries,
    HarmonicRun,
    SharedLogJustification,
    Status,
)

__all__ = [
    "SharedLog",
    "bench_run_get",
    "bench_run_list",
    "bench_run_result",
    "deterministic_series_get",
    "deterministic_series_list",
    "deterministic_table_for",
    "device_log_link",
    "device_log_of",
    "live_run_of",
    "live_runs_listed",
    "raw_file_get",
    "raw_file_owner_name",
    "run_files",
    "run_files_prefetch",
    "runs_for_device",
    "shared_log",
]

_RUN_RELATED = (
    "device",
    "device__device_model",
    "device__device_model__device_type",
    "device__batch",
    "bench",
    "program",
    "profile",
    "operator",
)


def _date(value) -> dt.date | None:
    if value in (None, ""):
        return None
    if isinstance(value, dt.datetime):
        return value.date()
    if isinstance(value, dt.date):
        return value
    return dt.date.fromisoformat(str(value))


def bench_run_list(*, user=None, filters: dict | None = None) -> QuerySet[BenchRun]:
    """Runs, newest first, with everything a list row shows in one query.

    Filters (all optional): ``device``, ``device_model``, ``device_type``, ``batch``,
    ``bench``, ``program``, ``profile``, ``operator`` (ids); ``serial`` (exact), ``q``
    (serial contains); ``status``; ``method``; ``tested_from`` / ``tested_to`` (dates,
    inclusive); ``motion_valid``, ``bench_in_calibration`` (bool); ``mine`` (runs whose
    operator is `user`).
    """
    f = filters or {}
    qs = BenchRun.objects.select_related(*_RUN_RELATED, "result").defer(
        "result__curves",
        "result__summary",
        "result__params",
        "result__motion_check",
        "profile__spectrum",
        "program__program",
    )
    for key in ("device", "bench", "program", "profile", "operator"):
        if f.get(key):
            qs = qs.filter(**{f"{key}_id": f[key]})
    if f.get("device_model"):
        qs = qs.filter(device__device_model_id=f["device_model"])
    if f.get("device_type"):
        qs = qs.filter(device__device_model__device_type_id=f["device_type"])
    if f.get("batch"):
        qs = qs.filter(device__batch_id=f["batch"])
    if f.get("serial"):
        qs = qs.filter(device__serial=f["serial"])
    if f.get("q"):
        qs = qs.filter(
            Q(device__serial__icontains=f["q"]) | Q(device__device_model__name__icontains=f["q"])
        )
    if f.get("status"):
        qs = qs.filter(status=f["status"])
    if f.get("method"):
        qs = qs.filter(method=f["method"])
    if _date(f.get("tested_from")):
        qs = qs.filter(tested_at__date__gte=_date(f["tested_from"]))
    if _date(f.get("tested_to")):
        qs = qs.filter(tested_at__date__lte=_date(f["tested_to"]))
    for key in ("motion_valid", "bench_in_calibration"):
        if f.get(key) is not None and f.get(key) != "":
            qs = qs.filter(**{key: f[key] in (True, "true", "1", 1, "yes")})
    if f.get("mine") and user is not None:
        qs = qs.filter(operator=user)
    return qs.order_by("-tested_at", "-pk")


def bench_run_get(*, run_id: int) -> BenchRun:
    """One run with its relations, raw files and result (curves included)."""
    return (
        BenchRun.objects.select_related(*_RUN_RELATED, "result")
        .prefetch_related(run_files_prefetch())
        .get(pk=run_id)
    )


def bench_run_result(*, run_id: int) -> AnalysisResult | None:
    return AnalysisResult.objects.filter(run_id=run_id).first()


def runs_for_device(*, device_id: int) -> QuerySet[BenchRun]:
    return bench_run_list(filters={"device": device_id})


def raw_file_get(*, raw_file_id: int) -> RawFile:
    return RawFile.objects.select_related("uploaded_by").get(pk=raw_file_id)


#: The query parameters of a raw-file download naming the owner it is downloaded from, and
#: the reverse relation of :class:`~dynerr_web.rawfiles.models.RawFile` to its links there.
DOWNLOAD_OWNERS = {
    "run": ("bench_run_links", "run_id"),
    "trial": ("sea_trial_links", "trial_id"),
    "cell": ("harmonic_runs", "pk"),  # a deterministic series' cell (HarmonicRun)
}


def raw_file_owner_name(*, raw: RawFile, query) -> tuple[bool, str | None]:
    """The name `raw` has for the run (``?run=<id>``), sea trial (``?trial=<id>``) or series
    cell (``?cell=<id>``) a download names in `query`: ``(True, name)``; ``(True, None)``
    without an owner; ``(False, None)`` when the owner named holds no such file (or is no
    id)."""
    for param, (relation, column) in DOWNLOAD_OWNERS.items():
        value = query.get(param)
        if value is None:
            continue
        try:
            owner_id = int(value)
        except (TypeError, ValueError):
            return False, None
        link = getattr(raw, relation).filter(**{column: owner_id}).first()
        return (False, None) if link is None else (True, link.name)
    return True, None


def deterministic_series_list(*, filters: dict | None = None) -> QuerySet[DeterministicSeries]:
    """Series, newest first. Filters: ``device``, ``bench``, ``device_model`` (ids), ``status``."""
    f = filters or {}
    qs = DeterministicSeries.objects.select_related(
        "device", "device__device_model", "bench", "operator"
    )
    for key in ("device", "bench"):
        if f.get(key):
            qs = qs.filter(**{f"{key}_id": f[key]})
    if f.get("device_model"):
        qs = qs.filter(device__device_model_id=f["device_model"])
    if f.get("status"):
        qs = qs.filter(status=f["status"])
    return qs.order_by("-tested_at", "-pk")


def deterministic_series_get(*, series_id: int) -> DeterministicSeries:
    cells = HarmonicRun.objects.select_related("raw_file").order_by("amplitude_deg", "period_s")
    return (
        DeterministicSeries.objects.select_related(
            "device", "device__device_model", "bench", "operator"
        )
        .prefetch_related(Prefetch("runs", queryset=cells))
        .get(pk=series_id)
    )


def deterministic_table_for(*, device) -> DeterministicSeries | None:
    """The latest finished deterministic series of `device` (its ``table`` is the paper's
    amplitude × period table), or None."""
    device_id = getattr(device, "pk", device)
    return (
        DeterministicSeries.objects.filter(device_id=device_id, status=Status.DONE)
        .order_by("-tested_at", "-pk")
        .first()
    )


# ---- one log, several runs ---------------------------------------------------------------------


@dataclass(frozen=True)
class SharedLog:
    """The other runs whose device data is the same stored file (same SHA-256) as a run's.

    Attributes
    ----------
    raw_file : RawFile
        The run's device (or combined) log.
    same_device : tuple of BenchRun
        Other runs of the same device with that log: a re-upload.
    other_devices : tuple of BenchRun
        Runs of *other* devices with that log: one record cannot be the error of two devices,
        so these block the run's certification unless `justification` covers them all.
    justification : SharedLogJustification or None
        The latest QA lead's justification that names every run of `other_devices`.
    name : str
        The name the run itself uploaded the file under (its link).
    """

    raw_file: RawFile
    same_device: tuple[BenchRun, ...]
    other_devices: tuple[BenchRun, ...]
    justification: SharedLogJustification | None
    name: str = ""

    @property
    def blocks_certification(self) -> bool:
        return bool(self.other_devices) and self.justification is None

    @property
    def other_device_ids(self) -> list[int]:
        return sorted(r.pk for r in self.other_devices)


def run_files_prefetch() -> Prefetch:
    """``prefetch_related`` of a run's files as its links (name and role for this run, with
    the stored file), in upload order: ``run.file_links.all()``."""
    return Prefetch(
        "file_links",
        queryset=BenchRunRawFile.objects.select_related("raw_file").order_by("pk"),
    )


def run_files(run: BenchRun) -> list[BenchRunRawFile]:
    """A run's files as it names them (its links), bench log last."""
    links = list(run.file_links.all())
    return sorted(links, key=lambda link: (link.file_role == RawFile.Role.BENCH_LOG, link.pk))


def device_log_link(run: BenchRun) -> BenchRunRawFile | None:
    """The run's link to the file holding the device's readings: its only file, or the one of
    two that is not *this run's* bench log (a bench log shared by runs is normal: several
    devices on one bench)."""
    links = list(run.file_links.all())
    if len(links) == 1:
        return links[0]
    others = [link for link in links if link.file_role != RawFile.Role.BENCH_LOG]
    return others[0] if len(others) == 1 else None


def device_log_of(run: BenchRun) -> RawFile | None:
    """The stored file of :func:`device_log_link`."""
    link = device_log_link(run)
    return None if link is None else link.raw_file


def shared_log(*, run: BenchRun) -> SharedLog | None:
    """Who else holds this run's device log *as device data*; None when no other run does.

    Read from the links: another run holding the same bytes as its bench log (devices on one
    bench, or a bench log equal to a log stored before) does not count; one holding them as
    its device or combined log does. Two queries whatever the number of runs (the other
    runs' links with their file count, and the run's justifications).
    """
    own = device_log_link(run)
    if own is None:
        return None
    raw = own.raw_file
    justifications = list(
        SharedLogJustification.objects.filter(run=run)
        .select_related("recorded_by")
        .order_by("-recorded_at", "-pk")
    )
    links = (
        BenchRunRawFile.objects.filter(raw_file=raw)
        .exclude(run_id=run.pk)
        .select_related("raw_file", "run__device", "run__device__device_model")
        .annotate(n_files=Count("run__file_links", distinct=True))
        .order_by("run_id")
    )
    others = [
        link.run
        for link in links
        # The same bytes as the *bench* log of another run are not its device data.
        if link.n_files == 1 or link.file_role != RawFile.Role.BENCH_LOG
    ]
    if not others:
        return None
    same = tuple(r for r in others if r.device_id == run.device_id)
    different = tuple(r for r in others if r.device_id != run.device_id)
    need = {r.pk for r in different}
    justification = next((j for j in justifications if need and need <= set(j.other_run_ids)), None)
    return SharedLog(
        raw_file=raw,
        same_device=same,
        other_devices=different,
        justification=justification,
        name=own.name,
    )


def live_runs_listed(*, limit: int = 10):
    """The live runs the run list shows: every one still recording, then the latest
    stopped ones, up to `limit` in all (newest first)."""
    from .live.models import LiveRun, LiveState

    qs = LiveRun.objects.select_related("device__device_model", "bench", "program", "run")
    recording = list(qs.filter(state=LiveState.RECORDING).order_by("-created_at"))
    rest = max(limit - len(recording), 0)
    stopped = list(qs.exclude(state=LiveState.RECORDING).order_by("-created_at")[:rest])
    return recording + stopped


def live_run_of(run: BenchRun):
    """The live run `run` was streamed as (None: uploaded)."""
    from .live.models import LiveRun

    return LiveRun.objects.filter(run=run).only("pk", "state", "verdict", "created_at").first()
