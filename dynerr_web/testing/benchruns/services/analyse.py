"""The worker path: a run's analysis, computed once and written in one transaction."""

from __future__ import annotations

from typing import Protocol

from django.utils import timezone

import analysis
from analysis import program as aprogram
from analysis import response as aresponse
from analysis.errors import AnalysisError
from analysis.options import AnalysisOptions
from analysis.spectral import evaluate_pair
from dynerr_web.core import canonical
from dynerr_web.core.canonical import sha256_of
from dynerr_web.core.events import notify
from dynerr_web.core.jobs import (  # heartbeat, send_task_*: re-exported (tests patch them here)
    requeue_stale_jobs,
    run_job,
)
from dynerr_web.core.versions import software_versions
from dynerr_web.lab.seastates.models import BenchProgram, SeaStateProfile
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.rawfiles.parsecache import parsed_record
from dynerr_web.testing.benchruns.budget import run_budget
from dynerr_web.testing.benchruns.curves import build_curves, motion_curve
from dynerr_web.testing.benchruns.models import (
    AnalysisResult,
    BenchRun,
    BenchRunRawFile,
)
from dynerr_web.testing.benchruns.summary import ResultSummary

from .options import _quantity
from .uploads import _pair_summary, read_pair


def _run_files(run: BenchRun) -> tuple[BenchRunRawFile, BenchRunRawFile | None]:
    """(device or combined log, bench log or None) as the run's links, by the roles the files
    have for this run (:class:`~.models.BenchRunRawFile`): the same bytes may be another
    run's bench log or a sea trial's log, with other names and roles there."""
    links = list(run.file_links.all())
    if len(links) == 1:
        return links[0], None
    bench = [link for link in links if link.file_role == RawFile.Role.BENCH_LOG]
    if len(links) == 2 and len(bench) == 1:
        other = next(link for link in links if link.pk != bench[0].pk)
        return other, bench[0]
    raise AnalysisError(
        f"run {run.pk} has {len(links)} raw files; expected a log, or a device log and a bench log"
    )


def canonical_sha256(payload) -> str:
    """SHA-256 of the canonical JSON (sorted keys, no spaces) of `payload`."""
    return sha256_of(payload, **canonical.RESULT)


class _MotionTarget(Protocol):
    """What the motion check reads of a run (a bench run, or a live run while it records)."""

    program: BenchProgram | None
    profile: SeaStateProfile | None


def _motion_check(run: _MotionTarget, pair):
    """The bench motion against what it should have been: the program's components when the
    run names a program, else the profile. Returns (summary dict, curve dict) or (None, None).
    """
    target: aprogram.BenchProgram | aprogram.SeaStateProfile
    if run.program is not None:
        target = run.program.to_analysis()
        alarm_db, abort_db = run.program.alarm_db, run.program.abort_db
    elif run.profile is not None:
        target = run.profile.to_analysis()
        alarm_db, abort_db = aprogram.MOTION_ALARM_DB, aprogram.MOTION_ABORT_DB
    else:
        return None, None
    check = aprogram.check_motion(pair.x, pair.fs, target, alarm_db=alarm_db, abort_db=abort_db)
    return check.to_dict(arrays=False), motion_curve(check)


def _prediction(ev, profile: SeaStateProfile | None) -> dict | None:
    """σ the measured response H predicts for the profile's motion, ``∫|H−1|²G df + residual``.

    None when there is no response or the profile reaches above the test's Nyquist frequency.
    """
    if ev.response is None or profile is None:
        return None
    prof = profile.to_analysis()
    try:
        pred = aresponse.predict_sigma(
            ev.response, profile_f=prof.f, profile_G=prof.density(prof.f)
        )
    except AnalysisError as err:
        return {"sigma_deg": None, "notes": [str(err)]}
    return {"profile_id": profile.pk, "profile": str(profile), **pred.to_dict()}


def bench_run_analyse(*, run_id: int) -> BenchRun:
    """Analyse a queued run (the worker's service). Idempotent.

    A run that is ``done`` (or ``failed``) is returned unchanged; otherwise it is marked
    ``running`` (attempts + 1), its logs are read again from storage, evaluated by the spectral
    method (formulas 1 and 2 of Gryazin & Belova 2025, :func:`analysis.spectral.evaluate`), the
    bench motion is checked against its target, and the :class:`AnalysisResult` and the run's
    status are written in one transaction. An analysis error marks the run ``failed`` with the
    message. Database errors propagate so the task retries.
    """
    return run_job(
        BenchRun,
        run_id,
        compute=_bench_run_compute,
        write=_bench_run_write,
        queryset=(
            BenchRun.objects.select_related(
                "device__device_model__device_type",
                "program",
                "program__profile",
                "profile",
                "bench",
            ).prefetch_related("file_links__raw_file")
        ),
        on_done=lambda run: notify("run.done", run),
        on_failed=lambda run: notify("run.failed", run),
    )


def _bench_run_compute(run: BenchRun) -> dict:
    """Read the run's logs again from storage, evaluate them and check the bench motion
    (outside any transaction); the fields of its result.

    The stored params are read through :class:`~analysis.options.AnalysisOptions` (a refused
    option fails the run with its message); the result's ``params`` are them given back
    (:meth:`~analysis.options.AnalysisOptions.to_params`, the same object) with what the
    estimator chose."""
    options = AnalysisOptions.from_params(run.params)
    log_link, bench_link = _run_files(run)
    log_raw = log_link.raw_file
    bench_raw = bench_link.raw_file if bench_link is not None else None
    # the records the request parsed (or, without a trusted cache, the raw bytes again)
    with (
        # named as this run uploaded them (the bytes may be stored under another's name)
        parsed_record(log_raw, params=options, name=log_link.name) as log_rec,
        parsed_record(
            bench_raw,
            params=options,
            name=bench_link.name if bench_link else None,
            columns=False,
        ) as bench_rec,
    ):
        pair, _ = read_pair(
            log_rec,
            bench_rec,
            quantity=_quantity(run.device),
            heading=run.heading,
            options=options,
        )
    profile = run.profile or (run.program.profile if run.program else None)
    motion_band = (profile.band_lo_hz, profile.band_hi_hz) if profile else None
    # evaluate_pair: the pair's own findings (time base, gaps, …) reach the result
    ev = evaluate_pair(
        pair, heading=run.heading, motion_band=motion_band, **options.engine_kwargs()
    )
    pair_summary = _pair_summary(pair)
    motion_summary, motion_curve = _motion_check(run, pair)
    prediction = _prediction(ev, profile)
    budget, budget_reason = run_budget(
        bench=run.bench,
        device_model=run.device.device_model,
        pair=pair,
        evaluation=ev,
        on=timezone.localdate(run.tested_at),
    )
    # the one definition of the stored shape (summary.py); the dict the hash covers
    summary = ResultSummary.build(
        ev.to_dict(arrays=False),
        pair=pair_summary,
        latency={
            "latency_s": float(pair.latency_s),
            "compensated": bool(pair.latency_compensated),
        },
        prediction=prediction,
        budget=budget,
        budget_reason=budget_reason,
        software=software_versions(),  # numpy/scipy too (in content_sha256)
    ).to_dict()
    curves = build_curves(ev=ev, t=pair.t, x=pair.x, y=pair.y, motion=motion_curve)

    version = analysis.__version__
    result_params = {
        **options.to_params(),
        "method": ev.method,
        "window": ev.window,
        "max_lag_s": ev.max_lag_s,
        "nperseg": ev.nperseg,
        "resolution_hz": ev.resolution_hz,
        "motion_band_hz": [float(ev.motion_band[0]), float(ev.motion_band[1])],
    }
    digest = canonical_sha256(
        {
            "analysis_version": version,
            "params": result_params,
            "summary": summary,
            "curves": curves,
            "motion_check": motion_summary,
        }
    )
    return {
        "analysis_version": version,
        "params": result_params,
        "sigma_deg": ev.sigma,
        "mean_deg": ev.mean,
        "rms_deg": ev.rms,
        "sigma_time_deg": ev.sigma_time,
        "sigma_ci_low_deg": ev.sigma_ci95[0],
        "sigma_ci_high_deg": ev.sigma_ci95[1],
        "dof": ev.dof,
        "n": ev.n,
        "fs_hz": ev.fs_hz,
        "duration_s": ev.duration_s,
        "summary": summary,
        "curves": curves,
        "motion_check": motion_summary,
        "content_sha256": digest,
    }


def _bench_run_write(run: BenchRun, fields: dict) -> list[str] | None:
    """Write the run's :class:`AnalysisResult` and its denormalised σ (the run is locked)."""
    if AnalysisResult.objects.filter(run_id=run.pk).exists():
        return None
    result = AnalysisResult(run=run, **fields)
    result.full_clean()
    result.save()
    motion = fields["motion_check"]
    run.sigma_deg = fields["sigma_deg"]
    run.mean_deg = fields["mean_deg"]
    run.motion_valid = None if motion is None else bool(motion["valid"])
    return ["sigma_deg", "mean_deg", "motion_valid"]


# The sweep lives in core.jobs (it walks the registered job models); the old name stays.
bench_run_requeue_stale = requeue_stale_jobs
