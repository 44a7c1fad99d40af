"""Creating a bench run: the request path, its checks, the shared-log justification, the store."""

from __future__ import annotations

import datetime as dt
from collections.abc import Callable

from django.core.exceptions import ValidationError
from django.db import transaction
from django.utils import timezone
from django.utils.translation import gettext as _

from analysis.errors import AnalysisError, RecordTooShortError
from dynerr_web.core import idempotency, roles
from dynerr_web.core.audit import audit_context
from dynerr_web.core.jobs import (  # heartbeat, send_task_*: re-exported (tests patch them here)
    send_task_on_commit,
)
from dynerr_web.core.refusals import refusal_error, refusal_text
from dynerr_web.lab.benches.models import Bench
from dynerr_web.lab.seastates.models import BenchProgram, SeaStateProfile
from dynerr_web.lab.standards.services import references_in_calibration
from dynerr_web.rawfiles import parsecache
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.rawfiles.services import (
    link_defaults,
    refuse_same_file_twice,
    store_spooled,
    stored_files_guard,
)
from dynerr_web.rawfiles.uploads import Spool, Spooled
from dynerr_web.registry.models import Device
from dynerr_web.testing.benchruns.models import (
    BenchRun,
    Method,
    SharedLogJustification,
    Status,
)
from dynerr_web.testing.benchruns.references import run_references_freeze
from dynerr_web.testing.benchruns.selectors import shared_log

from .environment import _clean_environment, _environment_fields
from .options import (
    _option_refusals,
    _quantity,
    _refusals,
    check_run_options,
    clean_tested_at,
    run_options,
)
from .uploads import _field_of, _refuse_binary, read_pair, read_pair_records, replayed


def bench_run_create(
    *,
    device: Device,
    bench: Bench,
    operator,
    log,
    bench_log=None,
    program: BenchProgram | None = None,
    profile: SeaStateProfile | None = None,
    method: str = Method.SPECTRAL,
    heading: bool | None = None,
    params: dict | None = None,
    tested_at: dt.datetime | None = None,
    idempotency_key: str | None = None,
    environment: dict | None = None,
    wording: Callable[[AnalysisError], str] = refusal_text,
) -> BenchRun:
    """Accept a bench run: check its logs, keep them, queue the analysis.

    Parameters
    ----------
    device, bench : Device, Bench
    operator : User
        Who ran the test (also the actor in the audit trail).
    log : UploadedFile
        One CSV with time, bench reference and device columns; or, with `bench_log`, the
        device log (CSV or NMEA) on its own clock.
    bench_log : UploadedFile, optional
        The bench (reference) log on its own clock.
    program, profile : BenchProgram or SeaStateProfile
        What the bench ran; one of them (a program implies its profile).
    method : {"spectral"}
        Harmonic series go through :func:`deterministic_series_create`.
    heading : bool, optional
        Wrap the error at ±180°; default from the device type (heading devices).
    params : dict, optional
        Analysis options (:class:`analysis.options.AnalysisOptions`, which checks them):
        ``estimator`` ("blackman-tukey" | "welch"), ``max_lag_s``, ``resolution_hz``,
        ``nperseg``, ``band`` [f1, f2] Hz, ``detrend``, ``compensate_latency``,
        ``max_gap_s``, ``window``; ``time_col``, ``reference_col``, ``device_col`` (the
        columns of `log` when their names are not recognised) and ``on_gap`` (``"split"``:
        evaluate the longest part between holes in time). Stored as checked, stating the
        estimator.
    tested_at : datetime, optional
        When the test was made; default now. The bench's calibration is checked on that date.
    idempotency_key : str, optional
        The client's ``Idempotency-Key`` (or the upload form's token): a retry with the same
        key and the same logs and choices returns the run the first request made (its
        ``replayed`` attribute is True) instead of a second run; see
        :mod:`dynerr_web.core.idempotency`.
    environment : dict, optional
        Conditions during the run: ``temperature`` (ambient, °C), ``humidity`` (relative, %),
        ``supply_voltage`` (V); each may be None. Checked against the device model's limits
        when the run is certified (:mod:`dynerr_web.testing.benchruns.environment`).
    wording : callable, optional
        How a reader's refusal is worded: :func:`~dynerr_web.core.refusals.refusal_text` (the
        API: it names the parameters) or the upload form's
        :func:`~dynerr_web.core.refusals.form_refusal_text` (it names the form's controls).

    Returns
    -------
    BenchRun
        Status ``queued``; the analysis is sent to a worker when the transaction commits (best
        effort: a broker that refuses it leaves the run queued for the sweep).

    Raises
    ------
    ValidationError
        With the reader's message (file, line, what was expected) for a bad log, or for
        inconsistent choices; a refused option on ``max_lag_s`` or ``params`` with the code
        of :class:`~analysis.errors.OptionError`. Nothing is stored then.
    """
    if method != Method.SPECTRAL:
        raise ValidationError(
            {
                "method": ValidationError(
                    _(
                        "A bench run uses the spectral method; harmonic runs "
                        "are uploaded as a deterministic series."
                    ),
                    code="wrong_method",
                )
            }
        )
    if program is not None:
        if profile is not None and profile.pk != program.profile_id:
            raise ValidationError(
                {
                    "profile": ValidationError(
                        _("Program %(p)s was made from profile %(prof)s, not %(other)s.")
                        % {"p": program.code, "prof": program.profile, "other": profile},
                        code="program_profile_mismatch",
                    )
                }
            )
        if program.bench_id != bench.pk:
            raise ValidationError(
                {
                    "program": ValidationError(
                        _("Program %(p)s was made for bench %(b)s.")
                        % {"p": program.code, "b": program.bench.code},
                        code="program_bench_mismatch",
                    )
                }
            )
        profile = program.profile
    if profile is None:
        raise ValidationError(
            {
                "profile": ValidationError(
                    _("Name the program or the sea-state profile the bench ran."),
                    code="program_or_profile_required",
                )
            }
        )
    if heading is None:
        heading = device.device_model.device_type.is_heading
    options = run_options(params)
    params = options.to_params()
    env = _clean_environment(environment)
    key = idempotency.clean_key(idempotency_key)
    tested_at = clean_tested_at(tested_at)

    with Spool() as spool:
        sp_log = spool.add(log)
        sp_bench = spool.add(bench_log) if bench_log is not None else None
        fp = idempotency.fingerprint(
            "bench_run",
            device.pk,
            bench.pk,
            sp_log.sha256,
            sp_bench.sha256 if sp_bench else None,
            program.pk if program else None,
            profile.pk,
            params,
            *([env] if any(v is not None for v in env.values()) else []),
        )
        scope = {"user": operator, "scope": "benchruns.benchrun", "key": key, "fingerprint": fp}
        earlier = replayed(BenchRun, **scope)
        if earlier is not None:
            return earlier
        paths = {"log": sp_log.path}
        if sp_bench is not None:
            paths["bench_log"] = sp_bench.path
        from_log: dict = {}
        try:
            pair, summaries, records = read_pair_records(
                sp_log.path,
                sp_bench.path if sp_bench else None,
                quantity=_quantity(device),
                heading=heading,
                options=options,
                environment=from_log,
            )
        except AnalysisError as err:
            raise ValidationError({_field_of(err, paths): refusal_error(err, wording)}) from err
        check_run_options(pair, options)
        refusal = _rate_refusal(pair, profile, sp_log, sp_bench)
        if refusal is not None:
            raise ValidationError(
                {refusal["field"]: ValidationError(refusal["text"], code=refusal["code"])}
            )

        try:
            with stored_files_guard() as created, audit_context(actor=operator):
                run = _bench_run_store(
                    sp_log,
                    sp_bench,
                    summaries,
                    created,
                    device=device,
                    bench=bench,
                    program=program,
                    profile=profile,
                    method=method,
                    heading=heading,
                    operator=operator,
                    tested_at=tested_at,
                    options=options,
                    records=records,
                    environment=env,
                    environment_log=from_log,
                )
                idempotency.claim(**scope, object_id=run.pk)
        except idempotency.IdempotencyConflict:
            return replayed(BenchRun, **scope)
    return run


def _rate_refusal(
    pair, profile: SeaStateProfile, sp_log: Spooled, sp_bench: Spooled | None
) -> dict | None:
    """``{"code": "rate_below_band", "field", "text", ...}`` when the pair's rate cannot show
    the profile's motion band (Nyquist: fs/2 must exceed the band's upper edge), else None."""
    if profile.band_hi_hz < pair.fs / 2:
        return None
    # The pair lives at the instants of the sparser log (Pair.clock): name that file.
    clock, field = sp_log, "log"
    if sp_bench is not None and getattr(pair, "clock", "reference") == "reference":
        clock, field = sp_bench, "bench_log"
    return {
        "code": "rate_below_band",
        "field": field,
        "text": _(
            "%(name)s: sampled at %(fs).3g Hz, it cannot show the motion band up to "
            "%(hi).3g Hz (expected a rate above %(need).3g Hz)."
        )
        % {
            "name": clock.name,
            "fs": pair.fs,
            "hi": profile.band_hi_hz,
            "need": 2 * profile.band_hi_hz,
        },
        "fs_hz": float(pair.fs),
        "band_hi_hz": float(profile.band_hi_hz),
        "two_clocks": sp_bench is not None,
    }


# A record this much shorter than its program is warned about before it is stored.
PROGRAM_DURATION_SLACK = 0.95


def bench_run_check(
    *,
    device: Device,
    bench: Bench,
    log,
    bench_log=None,
    program: BenchProgram | None = None,
    profile: SeaStateProfile | None = None,
    heading: bool | None = None,
    params: dict | None = None,
    wording: Callable[[AnalysisError], str] = refusal_text,
) -> dict:
    """What Confirm would answer, before anything is stored (the upload form's last preview).

    Reads and aligns the log(s) exactly as :func:`bench_run_create` does and checks the pair
    against the chosen program or profile. Nothing is stored or audited.

    Returns
    -------
    dict
        ``ok`` (False when Confirm would be refused), ``refusals`` (dicts with ``code``,
        ``field``, ``text`` and the numbers: ``rate_below_band``, ``record_too_short``,
        ``unreadable``, ``program_mismatch``, or an analysis option's code — then the logs
        are not read), ``findings`` (``shorter_than_program``:
        duration and program length, s), ``fs_hz``, ``duration_s`` and ``n`` of the pair.
    """
    out: dict = {"ok": True, "refusals": [], "findings": []}
    if program is not None:
        if profile is not None and program.profile_id != profile.pk:
            out["refusals"].append(
                {
                    "code": "program_mismatch",
                    "field": "profile",
                    "text": _("Program %(p)s was made from profile %(prof)s, not %(other)s.")
                    % {"p": program.code, "prof": program.profile, "other": profile},
                }
            )
        profile = program.profile
    if heading is None:
        heading = device.device_model.device_type.is_heading
    try:
        options = run_options(params)
    except ValidationError as err:
        out["refusals"] += _refusals(err)
        out["ok"] = False
        return out
    with Spool() as spool:
        sp_log = spool.add(log)
        sp_bench = spool.add(bench_log) if bench_log is not None else None
        try:
            for sp in (sp_log, sp_bench):
                if sp is not None:
                    _refuse_binary(sp)
            pair, _summaries = read_pair(
                sp_log.path,
                sp_bench.path if sp_bench else None,
                quantity=_quantity(device),
                heading=heading,
                options=options,
            )
        except RecordTooShortError as err:
            paths = {"log": sp_log.path, **({"bench_log": sp_bench.path} if sp_bench else {})}
            if sp_bench is None and err.duration_s is not None:
                # One file: there is no "overlap" of two records, only its length.
                text = _(
                    "%(name)s: the record is %(t).3g s long; the analysis needs at "
                    "least %(need).3g s."
                ) % {"name": sp_log.name, "t": err.duration_s, "need": err.required_s or 0}
            else:
                text = wording(err)
            out["refusals"].append(
                {
                    "code": "record_too_short",
                    "field": _field_of(err, paths),
                    "text": text,
                    "duration_s": err.duration_s,
                    "required_s": err.required_s,
                }
            )
            out["ok"] = False
            return out
        except AnalysisError as err:
            paths = {"log": sp_log.path, **({"bench_log": sp_bench.path} if sp_bench else {})}
            # "code" stays "unreadable" for the form's script; "refusal" names the reader's.
            out["refusals"].append(
                {
                    "code": "unreadable",
                    "field": _field_of(err, paths),
                    "text": wording(err),
                    "refusal": err.code,
                    "columns": list((err.params or {}).get("columns") or []),
                }
            )
            out["ok"] = False
            return out
        out.update(
            {
                "fs_hz": float(pair.fs),
                "n": len(pair.t),
                "duration_s": float(pair.t[-1] - pair.t[0]) if len(pair.t) else 0.0,
            }
        )
        option_refusals = _option_refusals(pair, options)
        if option_refusals:
            out["refusals"] += option_refusals
            out["ok"] = False
        if profile is not None:
            refusal = _rate_refusal(pair, profile, sp_log, sp_bench)
            if refusal is not None:
                out["refusals"].append(refusal)
    if program is not None and program.duration_s:
        duration = out["duration_s"]
        if duration < PROGRAM_DURATION_SLACK * program.duration_s:
            out["findings"].append(
                {
                    "code": "shorter_than_program",
                    "text": f"The record is {duration:.4g} s long but program {program.code} runs "
                    f"{program.duration_s:.4g} s: only "
                    f"{100.0 * duration / program.duration_s:.0f} % of the program was "
                    "recorded. Check that the whole log was chosen; a short record may "
                    "fail the certificate's record-length condition.",
                    "duration_s": duration,
                    "program_s": float(program.duration_s),
                    "program": program.code,
                }
            )
    out["ok"] = not out["refusals"]
    return out


def bench_run_justify_shared_log(*, run: BenchRun, lead, reason: str) -> SharedLogJustification:
    """A QA lead records why `run` may be certified although its log is another device's too.

    A log attached to runs of several devices blocks certification
    (:func:`dynerr_web.certification.selectors.certification_conditions`, condition
    ``shared_log``): the same record cannot be the error of two devices. A justification (e.g.
    two devices recorded in one file, a column per device) covers the runs sharing the log
    now; one added later needs a new justification. Audited with the reason.

    Raises
    ------
    ValidationError
        ``code="not_a_lead"`` when `lead` is not a QA lead or admin; ``"no_shared_log"`` when
        no run of another device holds the log; ``"reason_required"`` for an empty reason.
    """
    if not roles.has_role(lead, [roles.QA_LEAD, roles.ADMIN]):
        raise ValidationError(
            _("Only a QA lead may justify certifying a shared log."), code="not_a_lead"
        )
    reason = (reason or "").strip()
    if len(reason) < 10:
        raise ValidationError(
            {
                "reason": ValidationError(
                    _("Say why in a sentence (at least 10 characters)."), code="reason_required"
                )
            }
        )
    with transaction.atomic(), audit_context(actor=lead, reason=reason):
        run = BenchRun.objects.select_for_update().get(pk=run.pk)
        shared = shared_log(run=run)
        if shared is None or not shared.other_devices:
            raise ValidationError(
                _("No run of another device holds this run's log: there is nothing to justify."),
                code="no_shared_log",
            )
        justification = SharedLogJustification(
            run=run, other_run_ids=shared.other_device_ids, reason=reason, recorded_by=lead
        )
        justification.full_clean()
        justification.save()
    return justification


def _bench_run_store(
    sp_log,
    sp_bench,
    summaries,
    created,
    *,
    device,
    bench,
    program,
    profile,
    method,
    heading,
    operator,
    tested_at,
    options,
    records=(None, None),
    environment: dict | None = None,
    environment_log: dict | None = None,
) -> BenchRun:
    """Store the spooled logs (with their parsed records, :mod:`.parsecache`) and the run
    (inside the caller's transaction).

    A condition not entered but found in a log column is recorded as that column's mean,
    with its summary in ``environment_log`` (the limits are checked on its extremes).
    """
    read_options = parsecache.read_options(options)
    environment = dict(environment or {})
    log_env = {}
    for name, series in (environment_log or {}).items():
        if environment.get(name) is None:
            environment[name] = series.mean
            log_env[name] = series.to_dict()
    log_role = RawFile.Role.LOG if sp_bench is None else RawFile.Role.DEVICE_LOG
    files = [
        (
            store_spooled(
                sp_log,
                role=log_role,
                user=operator,
                summary=summaries.get(sp_log.name),
                created=created,
                record=records[0],
                read_options=read_options,
            ),
            sp_log,
            log_role,
        )
    ]
    if sp_bench is not None:
        files.append(
            (
                store_spooled(
                    sp_bench,
                    role=RawFile.Role.BENCH_LOG,
                    user=operator,
                    summary=summaries.get(sp_bench.name),
                    created=created,
                    record=records[1],
                    read_options=parsecache.read_options(options, columns=False),
                ),
                sp_bench,
                RawFile.Role.BENCH_LOG,
            )
        )
    refuse_same_file_twice([raw for raw, _sp, _role in files], fields=["log", "bench_log"])
    run = BenchRun(
        device=device,
        bench=bench,
        program=program,
        profile=profile,
        method=method,
        heading=heading,
        operator=operator,
        tested_at=tested_at,
        params=options.to_params(),
        status=Status.QUEUED,
        queued_at=timezone.now(),
        bench_in_calibration=_in_calibration(bench, timezone.localdate(tested_at)),
        **_environment_fields(environment),
        environment_log=log_env,
    )
    # motion_valid stays None (unknown) until the analysis; the field is not blank=True.
    run.full_clean(exclude=["motion_valid"])
    run.save()
    _freeze_references(run)
    # each file with the name and role it has for this run (the bytes may be another's too)
    for raw, sp, role in files:
        run.raw_files.add(raw, through_defaults=link_defaults(sp, role=role, user=operator))
    send_task_on_commit("benchruns.analyse_run", run.pk)
    return run


def _in_calibration(bench: Bench, on) -> bool:
    """The bench's own interval and every reference standard in use on it (issue 12)."""
    return bench.in_calibration(on) and references_in_calibration(bench=bench, on=on)


def _freeze_references(run: BenchRun) -> None:
    """The run → reference unit and calibration certificate link, frozen at test time."""
    run_references_freeze(run=run)
