"""Factories of the certificate tests: finished runs, tolerances, drafts and issued certificates.

A finished run needs a real analysis result. :func:`analysed` runs the real pipeline once per
configuration and session (a simulated device on a program, uploaded through
``bench_run_create`` and analysed by ``bench_run_analyse``, all rolled back) and keeps the
result's fields and the raw log; :func:`make_done_run` then writes a run with that result
directly, so a test costs a few inserts. The result is therefore exactly what the analysis
stores (``Evaluation.to_dict`` + curves), and its σ can be compared with the simulator's
analytic σ.
"""

from __future__ import annotations

import datetime as dt
from pathlib import Path

from django.db import transaction
from django.utils import timezone

from dynerr_web.certification import services
from dynerr_web.certification.models import Certificate, DecisionRule, Tolerance
from dynerr_web.core import roles
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.rawfiles.services import raw_file_store
from dynerr_web.testing.benchruns.integrity import result_content_sha256
from dynerr_web.testing.benchruns.models import AnalysisResult, BenchRun, Status
from dynerr_web.testing.benchruns.services import bench_run_analyse
from tests.web import factories as F

__all__ = [
    "analysed",
    "make_done_run",
    "make_draft",
    "make_issued",
    "make_key",
    "make_tolerance",
]

_CACHE: dict = {}
_RESULT_FIELDS = (
    "analysis_version",
    "params",
    "sigma_deg",
    "mean_deg",
    "rms_deg",
    "sigma_time_deg",
    "sigma_ci_low_deg",
    "sigma_ci_high_deg",
    "dof",
    "n",
    "fs_hz",
    "duration_s",
    "summary",
    "curves",
    "motion_check",
    "content_sha256",
)


_COPIES = [0]


class _Rollback(Exception):
    pass


def analysed(
    *,
    kind: str = "inclinometer",
    duration_s: float = 900.0,
    fs: float = 10.0,
    seed: int = 11,
    band: tuple[float, float] | None = None,
    **device_params,
) -> dict:
    """The real analysis of a simulated run (cached per session).

    Returns a dict with the :class:`AnalysisResult` field values (``result``), the raw log
    (``raw_name``, ``raw_bytes``), ``motion_valid`` and the simulator's ``sigma_analytic`` /
    ``mean_analytic`` (deg).
    """
    key = (kind, duration_s, fs, seed, band, tuple(sorted(device_params.items())))
    if key in _CACHE:
        return _CACHE[key]
    axis = "yaw" if kind == "compass" else "roll"
    out = {}
    try:
        with transaction.atomic():
            profile = F.make_profile(axis=axis)
            program = F.make_program(profile=profile, duration_s=duration_s)
            sim = F.simulated_run(program=program, kind=kind, fs=fs, seed=seed, **device_params)
            dkind = "magnetic_compass" if kind == "compass" else "inclinometer"
            device = F.make_device(kind=dkind)
            params = {"band": list(band)} if band else None
            run, _sim = F.make_run(program=program, device=device, sim=sim, params=params)
            bench_run_analyse(run_id=run.pk)
            run.refresh_from_db()
            if run.status != Status.DONE:
                raise AssertionError(f"the fixture run failed to analyse: {run.error}")
            res = AnalysisResult.objects.get(run=run)
            raw = run.raw_files.get()
            with raw.file.open("rb") as fh:
                data = fh.read()
            out = {
                "result": {f: getattr(res, f) for f in _RESULT_FIELDS},
                "raw_name": raw.original_name,
                "raw_bytes": data,
                "motion_valid": run.motion_valid,
                "sigma_analytic": sim.sigma_analytic,
                "mean_analytic": sim.mean_analytic,
            }
            raise _Rollback
    except _Rollback:
        pass
    _CACHE[key] = out
    return out


def make_done_run(
    *,
    device=None,
    bench=None,
    profile=None,
    operator=None,
    tested_at=None,
    motion_valid: bool | str | None = "auto",
    kind: str = "inclinometer",
    result: dict | None = None,
    **analysed_kw,
) -> BenchRun:
    """A finished run with a real analysis result, written directly.

    Parameters
    ----------
    motion_valid : bool or None or "auto"
        ``"auto"`` keeps what the real motion check found.
    result : dict, optional
        Field overrides of the :class:`AnalysisResult`.
    """
    a = analysed(kind=kind, **analysed_kw)
    axis = "yaw" if kind == "compass" else "roll"
    profile = profile or F.make_profile(axis=axis)
    bench = bench or F.make_bench(axis=axis)
    device = device or F.make_device(
        kind="magnetic_compass" if kind == "compass" else "inclinometer"
    )
    operator = operator or F.make_user(role=roles.QA_OPERATOR)
    tested_at = tested_at or timezone.now() - dt.timedelta(hours=1)
    # Each run gets a log of its own (a first comment line makes the bytes unique): one log
    # attached to runs of two devices blocks certification (condition "shared_log").
    _COPIES[0] += 1
    data = f"# copy {_COPIES[0]} of the fixture log\n".encode() + a["raw_bytes"]
    raw = raw_file_store(
        uploaded=F.uploaded(a["raw_name"], data), role=RawFile.Role.LOG, user=operator
    )
    fields = dict(a["result"])
    fields.update(result or {})
    mv = a["motion_valid"] if motion_valid == "auto" else motion_valid
    run = BenchRun.objects.create(
        device=device,
        bench=bench,
        profile=profile,
        operator=operator,
        tested_at=tested_at,
        heading=kind == "compass",
        params=fields["params"],
        status=Status.DONE,
        motion_valid=mv,
        bench_in_calibration=bench.in_calibration(tested_at.date()),
        sigma_deg=fields["sigma_deg"],
        mean_deg=fields["mean_deg"],
        finished_at=timezone.now(),
    )
    run.raw_files.add(raw)
    if result and "content_sha256" not in result:  # the hash the worker would record
        fields["content_sha256"] = result_content_sha256(AnalysisResult(**fields))
    AnalysisResult.objects.create(run=run, **fields)
    return BenchRun.objects.select_related("result").get(pk=run.pk)


def make_tolerance(
    *,
    run: BenchRun | None = None,
    device_model=None,
    profile=None,
    actor=None,
    sigma_limit_deg: float = 1.0,
    decision_rule: str = DecisionRule.SIMPLE,
    **kw,
) -> Tolerance:
    """A tolerance (through the service, by a QA lead) for ``run``'s model and profile."""
    if run is not None:
        device_model = device_model or run.device.device_model
        profile = profile or run.profile
    actor = actor or F.make_user(role=roles.QA_LEAD)
    return services.tolerance_create(
        actor=actor,
        device_model=device_model,
        profile=profile,
        name=kw.pop("name", "test tolerance"),
        sigma_limit_deg=sigma_limit_deg,
        decision_rule=decision_rule,
        **kw,
    )


def make_draft(
    *, run: BenchRun | None = None, tolerance: Tolerance | None = None, operator=None, **tol_kw
) -> Certificate:
    """A prepared draft. Without a run, a tolerance is made first and then the run."""
    if run is None:
        if tolerance is None:
            device = F.make_device()
            profile = F.make_profile()
            tolerance = make_tolerance(device_model=device.device_model, profile=profile, **tol_kw)
            run = make_done_run(device=device, profile=profile)
        else:
            run = make_done_run(
                device=F.make_device(device_model=tolerance.device_model), profile=tolerance.profile
            )
    tolerance = tolerance or make_tolerance(run=run, **tol_kw)
    operator = operator or F.make_user(role=roles.QA_OPERATOR)
    return services.certificate_prepare(run=run, tolerance=tolerance, prepared_by=operator)


def make_issued(
    *, draft: Certificate | None = None, lead=None, now=None, **draft_kw
) -> Certificate:
    """An issued certificate: a draft signed by a QA lead with their password."""
    draft = draft or make_draft(**draft_kw)
    lead = lead or F.make_user(role=roles.QA_LEAD)
    return services.certificate_sign(certificate=draft, signer=lead, password=F.PASSWORD, now=now)


def make_key(folder: Path) -> Path:
    """A self-signed demo signing key under ``folder`` (password "demo")."""
    from dynerr_web.certification.signing import ensure_signing_key

    path = Path(folder) / "lab.p12"
    ensure_signing_key(path=path, password="demo", common_name="dynerr test laboratory")
    return path
