"""Writes for bench runs, raw files and deterministic series, and the analysis the workers run.

The request path (:func:`bench_run_create`) reads the uploaded logs with the analysis readers
*before* anything is stored, so a bad file is refused with the reader's message (file, line,
what was expected) and leaves no row and no file behind. The worker path
(:func:`bench_run_analyse`) is idempotent and writes its result in one transaction.
"""

from __future__ import annotations

import datetime as dt
import logging
import math
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

from django.core.exceptions import PermissionDenied, ValidationError
from django.db import transaction
from django.utils import timezone
from django.utils.translation import gettext as _
from django.utils.translation import pgettext

import analysis
from analysis import deterministic as adet
from analysis import program as aprogram
from analysis import readers
from analysis import response as aresponse
from analysis.environment import environment_from_channels
from analysis.errors import AnalysisError, LogFormatError, OptionError, RecordTooShortError
from analysis.prepare import load_pair
from analysis.spectral import ESTIMATORS, check_options, evaluate_pair
from dynerr_web.benches.models import Bench
from dynerr_web.core import canonical, idempotency, roles
from dynerr_web.core.audit import audit_context
from dynerr_web.core.canonical import sha256_of
from dynerr_web.core.jobs import (  # heartbeat, send_task_*: re-exported (tests patch them here)
    heartbeat,
    requeue_stale_jobs,
    run_job,
    send_task_now,
    send_task_on_commit,
)
from dynerr_web.core.refusals import refusal_error, refusal_text
from dynerr_web.core.versions import software_versions
from dynerr_web.core.wording import log_format_text, unit_text
from dynerr_web.devices.models import Device
from dynerr_web.notifications.events import notify
from dynerr_web.rawfiles import parsecache
from dynerr_web.rawfiles.local import raw_file_local_path
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.rawfiles.parsecache import parsed_record
from dynerr_web.rawfiles.services import (
    link_defaults,
    refuse_same_file_twice,
    store_spooled,
    stored_files_guard,
    validate_role,
)
from dynerr_web.rawfiles.uploads import Spool, Spooled
from dynerr_web.seastates.models import BenchProgram, SeaStateProfile

from . import hooks
from .budget import run_budget
from .environment import QUANTITIES as ENV_QUANTITIES
from .models import (
    AnalysisResult,
    BenchRun,
    BenchRunRawFile,
    DeterministicSeries,
    HarmonicRun,
    Method,
    SharedLogJustification,
    Status,
)

__all__ = [
    "ESTIMATORS",
    "bench_run_analyse",
    "bench_run_check",
    "bench_run_create",
    "bench_run_justify_shared_log",
    "bench_run_requeue_stale",
    "canonical_sha256",
    "deterministic_series_analyse",
    "deterministic_series_create",
    "harmonic_cell_from_name",
    "heartbeat",
    "log_preview",
    "read_pair",
    "read_pair_records",
    "send_task_now",
    "send_task_on_commit",
]

log = logging.getLogger(__name__)

# ESTIMATORS (params["estimator"]): the estimators of the error PSD, analysis.estimators'.
_PARAM_KEYS = {
    "estimator",
    "max_lag_s",
    "resolution_hz",
    "nperseg",
    "band",
    "detrend",
    "compensate_latency",
    "max_gap_s",
    "window",
    "time_col",
    "reference_col",
    "device_col",
    "on_gap",
}
#: Parameters naming the log's columns (the reader's ``*_col=`` options; the first file only).
_COLUMN_KEYS = ("time_col", "reference_col", "device_col")


# ---- raw files -------------------------------------------------------------------------------


def log_preview(*, uploaded, role: str, columns: dict | None = None) -> dict:
    """First rows of an uploaded log with the detected format, columns, units and rate.

    Parameters
    ----------
    uploaded : UploadedFile
        The file as the browser sent it (left rewound for a later store).
    role : str
        One of :class:`RawFile.Role` (``"log"``, ``"bench_log"``…), echoed back.
    columns : dict, optional
        The operator's column choices ``time_col``, ``reference_col``, ``device_col`` (the
        reader's options of the same names), for a file whose names are not recognised.

    Returns
    -------
    dict
        :func:`analysis.readers.preview` plus ``name``, ``size`` (bytes), ``sha256``, ``role``.

    Raises
    ------
    analysis.errors.AnalysisError
        The reader's message when the file cannot be read.
    ValidationError
        When the file is empty or above ``DYNERR_MAX_UPLOAD_MB``.
    """
    validate_role(role)
    with Spool() as spool:
        sp = spool.add(uploaded)
        _refuse_binary(sp)
        chosen = {k: v for k, v in (columns or {}).items() if k in _COLUMN_KEYS and v}
        out = dict(readers.preview(sp.path, rows=10, **chosen))
    err = out.get("error")
    if err:
        raise LogFormatError(
            sp.name,
            err.get("line"),
            err.get("message", ""),
            err.get("expected"),
            code=err.get("code"),
            params=err.get("params"),
        )
    out.update({"name": sp.name, "size": sp.size, "sha256": sp.sha256, "role": role})
    # The reader's names and units stay as data; the ``*_label`` keys are the page's wording.
    out["format_label"] = log_format_text(
        out.get("format"), out.get("delimiter"), out.get("decimal")
    )
    for col in out.get("columns") or []:
        col["role_label"] = _column_role(col.get("role"))
        col["unit_label"] = unit_text(col.get("unit"))
    for name, ch in (out.get("channels") or {}).items():
        if isinstance(ch, dict):
            ch["label"] = _column_role(name)
            ch["unit_label"] = unit_text(ch.get("unit"))
    return out


def _column_role(role: str | None) -> str:
    """A CSV column's role as the reader names it, in the active language."""
    labels = {
        "time": pgettext("column role", "time"),
        "reference": _("reference"),
        "device": _("device"),
        "other": _("other"),
        "skipped": pgettext("column role", "skipped"),
    }
    key = role or ""
    return str(labels.get(key, key))


# Leading bytes of files people drop by mistake instead of a log (a zip is an archive of logs
# and is read member by member elsewhere, so it is not listed).
_BINARY_MAGIC = (
    (b"\xff\xd8\xff", "JPEG image"),
    (b"\x89PNG\r\n\x1a\n", "PNG image"),
    (b"GIF8", "GIF image"),
    (b"%PDF-", "PDF document"),
    (b"\xd0\xcf\x11\xe0", "Microsoft Office document"),
    (b"\x1f\x8b", "gzip archive"),
    (b"7z\xbc\xaf", "7-Zip archive"),
    (b"Rar!", "RAR archive"),
)


def _refuse_binary(sp: Spooled) -> None:
    """Refuse a binary file by what it is, not by "no data rows after the header".

    Raises
    ------
    LogFormatError
        Line 1, naming the kind (JPEG image, PDF document…) or "binary data" for a file whose
        first 8 KiB hold NUL bytes; expected a text log.
    """
    with sp.path.open("rb") as fh:
        head = fh.read(8192)
    if head.startswith(b"PK\x03\x04"):
        return
    kind = next((k for magic, k in _BINARY_MAGIC if head.startswith(magic)), None)
    if kind is None and b"\x00" in head and not head.startswith((b"\xff\xfe", b"\xfe\xff")):
        kind = "binary data"
    if kind is not None:
        raise LogFormatError(
            sp.name,
            1,
            f"the file is a {kind}, not a text log",
            "a CSV/TSV or NMEA 0183 text log",
            code="binary_file",
            params={"what": kind},
        )


def replayed(model, *, user, scope: str, key: str | None, fingerprint: str):
    """The object an earlier request with idempotency `key` made (with ``replayed = True``),
    or None. Raises ValidationError when the key was used for other content."""
    obj_id = idempotency.replay(user=user, scope=scope, key=key, fingerprint=fingerprint)
    if obj_id is None:
        return None
    obj = model.objects.get(pk=obj_id)
    obj.replayed = True
    return obj


# ---- bench runs ------------------------------------------------------------------------------


def _quantity(device: Device) -> str:
    return device.device_model.device_type.quantity


def _clean_params(params: dict | None) -> dict:
    params = dict(params or {})
    unknown = set(params) - _PARAM_KEYS
    if unknown:
        raise ValidationError(
            {
                "params": ValidationError(
                    _("Unknown analysis parameters: %(p)s.") % {"p": ", ".join(sorted(unknown))},
                    code="unknown_parameter",
                )
            }
        )
    for k in _COLUMN_KEYS:
        value = params.get(k)
        if value is None or (isinstance(value, str) and not value.strip()):
            params.pop(k, None)
        elif not isinstance(value, str):
            raise ValidationError(
                {
                    "params": ValidationError(
                        _("%(k)s names a column: a text, not %(v)s.") % {"k": k, "v": value},
                        code="column_not_text",
                    )
                }
            )
        else:
            params[k] = value.strip()
    on_gap = params.get("on_gap")
    if on_gap in (None, "refuse"):
        params.pop("on_gap", None)
    elif on_gap != "split":
        raise ValidationError(
            {
                "params": ValidationError(
                    _("on_gap must be “refuse” or “split”, not %(v)s.") % {"v": on_gap},
                    code="unknown_on_gap",
                )
            }
        )
    est = params.setdefault("estimator", "blackman-tukey")
    if est not in ESTIMATORS:
        raise ValidationError(
            {
                "params": ValidationError(
                    _("Estimator must be one of %(e)s, not %(v)s.")
                    % {"e": ", ".join(ESTIMATORS), "v": est},
                    code="unknown_estimator",
                )
            }
        )
    band = params.get("band")
    if band is not None:
        try:
            lo, hi = (float(v) for v in band)
        except (TypeError, ValueError):
            raise ValidationError(
                {
                    "params": ValidationError(
                        _("A band is two frequencies [f1, f2] in Hz."), code="band_malformed"
                    )
                }
            ) from None
        if not 0 <= lo < hi:
            raise ValidationError(
                {
                    "params": ValidationError(
                        _("The band must satisfy 0 ≤ f1 < f2."), code="band_order"
                    )
                }
            )
        params["band"] = [lo, hi]
    return params


#: How far ahead of the server's clock a ``tested_at`` may be (a PC clock a little fast).
TESTED_AT_SKEW = dt.timedelta(minutes=10)
#: No run of this system can have been tested before this date.
TESTED_AT_EARLIEST = dt.datetime(1980, 1, 1, tzinfo=dt.UTC)


def clean_tested_at(tested_at: dt.datetime | None) -> dt.datetime:
    """``tested_at`` made aware (now when None), or ``ValidationError`` on ``tested_at``:
    ``tested_at_future`` beyond :data:`TESTED_AT_SKEW`, ``tested_at_too_early`` before
    1980 (9999-12-31 and 0001-01-01 are typing slips, not test dates)."""
    now = timezone.now()
    tested_at = tested_at or now
    if timezone.is_naive(tested_at):
        try:
            tested_at = timezone.make_aware(tested_at)
        except (OverflowError, ValueError):
            tested_at = tested_at.replace(tzinfo=dt.UTC)
    if tested_at > now + TESTED_AT_SKEW:
        raise ValidationError(
            {
                "tested_at": ValidationError(
                    _("The test date %(d)s is in the future; give the date the run was made.")
                    % {"d": tested_at.date().isoformat()},
                    code="tested_at_future",
                )
            }
        )
    if tested_at < TESTED_AT_EARLIEST:
        raise ValidationError(
            {
                "tested_at": ValidationError(
                    _("The test date %(d)s is before 1980; give the date the run was made.")
                    % {"d": tested_at.date().isoformat()},
                    code="tested_at_too_early",
                )
            }
        )
    return tested_at


def _option_text(err: OptionError) -> str:
    """The user's words for an option the record cannot take (analysis' code and values)."""
    p = err.params
    name = {
        "max_lag_s": _("The maximum lag"),
        "band": _("The band of interest"),
        "resolution_hz": _("The resolution"),
        "nperseg": _("The segment length"),
    }.get(err.option, err.option)
    if err.code == "not_finite":
        return _("%(name)s must be a finite number.") % {"name": name}
    if err.code == "not_positive":
        return _("%(name)s must be positive.") % {"name": name}
    if err.code == "max_lag_too_long":
        return _(
            "The maximum lag of %(v)s s is longer than a fifth of the record "
            "(%(limit)s s of %(t)s s); give at most %(limit)s s or leave it empty."
        ) % {
            "v": f"{p.get('value', 0):.4g}",
            "limit": f"{p.get('limit', 0):.4g}",
            "t": f"{p.get('duration_s', 0):.4g}",
        }
    if err.code == "band_above_nyquist":
        return _(
            "The band of interest reaches above %(limit)s Hz, the Nyquist frequency of a "
            "record sampled at %(fs)s Hz."
        ) % {"limit": f"{p.get('limit', 0):.4g}", "fs": f"{p.get('fs_hz', 0):.4g}"}
    if err.code == "band_order":
        return _("The band must satisfy 0 ≤ f1 < f2.")
    if err.code == "record_too_short":
        return _("The record is too short for this resolution: %(why)s") % {"why": str(err)}
    return str(err)


def check_run_options(pair, params: dict) -> None:
    """Refuse, at upload, the analysis options the aligned `pair` cannot take — what the
    worker would otherwise accept and then fail on (``analysis.spectral.check_options``):
    ``ValidationError`` on ``max_lag_s`` (or ``params`` for the band, resolution and
    segment) with the analysis' code."""
    try:
        check_options(
            len(pair.t),
            pair.fs,
            method=params.get("estimator", "blackman-tukey"),
            max_lag_s=params.get("max_lag_s"),
            resolution_hz=params.get("resolution_hz"),
            nperseg=params.get("nperseg"),
            band=tuple(params["band"]) if params.get("band") else None,
            window=params.get("window"),
        )
    except OptionError as err:
        field = "max_lag_s" if err.option == "max_lag_s" else "params"
        raise ValidationError({field: ValidationError(_option_text(err), code=err.code)}) from err


def _option_refusals(pair, params: dict) -> list[dict]:
    """:func:`check_run_options` as the upload check's refusals (``code``, ``field``, ``text``)."""
    try:
        check_run_options(pair, params)
    except ValidationError as err:
        return [
            {"code": e.code, "field": field, "text": " ".join(e.messages)}
            for field, errors in err.error_dict.items()
            for e in errors
        ]
    return []


def read_pair(
    log_path,
    bench_path,
    *,
    quantity: str,
    heading: bool,
    params: dict,
    environment: dict | None = None,
):
    """Read the log(s) and align them. Returns (pair, {file name: reader summary}).

    `log_path` and `bench_path` are paths, or :class:`analysis.readers.LogRecord` already
    read (the parsed cache, :mod:`.parsecache`). ``environment``, a dict, receives the
    environmental columns found in the logs
    (:func:`analysis.environment.environment_from_channels`; the bench log's first).
    """
    pair, summaries, _records = read_pair_records(
        log_path,
        bench_path,
        quantity=quantity,
        heading=heading,
        params=params,
        environment=environment,
    )
    return pair, summaries


def read_pair_records(
    log, bench, *, quantity: str, heading: bool, params: dict, environment: dict | None = None
):
    """:func:`read_pair` that also returns the records read, ``(log_rec, bench_rec)``."""
    read_kw = {k: v for k, v in parsecache.read_options(params).items() if v is not None}
    log_rec = log if isinstance(log, readers.LogRecord) else readers.read_log(log, **read_kw)
    bench_rec = bench
    if bench is not None and not isinstance(bench, readers.LogRecord):
        bench_kw = parsecache.read_options(params, columns=False)
        bench_rec = readers.read_log(bench, **{k: v for k, v in bench_kw.items() if v is not None})
    kw: dict[str, Any] = {"quantity": quantity, "heading": heading}
    if params.get("on_gap") == "split":
        kw["on_gap"] = "split"
    if params.get("compensate_latency"):
        kw["compensate_latency"] = True
    if params.get("detrend"):
        kw["detrend"] = params["detrend"]
    pair = load_pair(log_rec, bench_rec, **kw)
    if environment is not None:  # the bench's own record of its conditions comes first
        for rec in (bench_rec, log_rec):
            if rec is not None:
                for name, series in environment_from_channels(rec.channels).items():
                    environment.setdefault(name, series)
    summaries = {log_rec.source: log_rec.summary()}
    if bench_rec is not None:
        summaries[bench_rec.source] = bench_rec.summary()
    return pair, summaries, (log_rec, bench_rec)


def _field_of(err: AnalysisError, paths: dict[str, Path]) -> str:
    where = getattr(err, "path", None)
    for field, path in paths.items():
        if where is not None and Path(where).name == path.name and str(where) == str(path):
            return field
    return next(iter(paths))


def _pair_summary(pair) -> dict:
    return pair.to_dict(arrays=False)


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
        Analysis options: ``estimator`` ("blackman-tukey" | "welch"), ``max_lag_s``,
        ``resolution_hz``, ``nperseg``, ``band`` [f1, f2] Hz, ``detrend``,
        ``compensate_latency``, ``max_gap_s``, ``window``; ``time_col``, ``reference_col``,
        ``device_col`` (the columns of `log` when their names are not recognised) and
        ``on_gap`` (``"split"``: evaluate the longest part between holes in time).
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
        when the run is certified (:mod:`dynerr_web.benchruns.environment`).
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
        inconsistent choices. Nothing is stored then.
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
    params = _clean_params(params)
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
                params=params,
                environment=from_log,
            )
        except AnalysisError as err:
            raise ValidationError({_field_of(err, paths): refusal_error(err, wording)}) from err
        check_run_options(pair, params)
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
                    params=params,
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
        ``unreadable``, ``program_mismatch``), ``findings`` (``shorter_than_program``:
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
    params = _clean_params(params)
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
                params=params,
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
        option_refusals = _option_refusals(pair, params)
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
    (:func:`dynerr_web.certificates.selectors.certification_conditions`, condition
    ``shared_log``): the same record cannot be the error of two devices. A justification (e.g.
    two devices recorded in one file, a column per device) covers the runs sharing the log
    now; one added later needs a new justification. Audited with the reason.

    Raises
    ------
    ValidationError
        ``code="not_a_lead"`` when `lead` is not a QA lead or admin; ``"no_shared_log"`` when
        no run of another device holds the log; ``"reason_required"`` for an empty reason.
    """
    from .selectors import shared_log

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
    params,
    records=(None, None),
    environment: dict | None = None,
    environment_log: dict | None = None,
) -> BenchRun:
    """Store the spooled logs (with their parsed records, :mod:`.parsecache`) and the run
    (inside the caller's transaction).

    A condition not entered but found in a log column is recorded as that column's mean,
    with its summary in ``environment_log`` (the limits are checked on its extremes).
    """
    options = parsecache.read_options(params)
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
                read_options=options,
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
                    read_options=parsecache.read_options(params, columns=False),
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
        params=params,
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
    send_task_on_commit("benchruns", "analyse_run", run.pk)
    return run


def _in_calibration(bench: Bench, on) -> bool:
    """The bench's own interval and every reference standard in use on it (issue 12:
    ``dynerr_web.standards`` answers through :mod:`.hooks`)."""
    return bench.in_calibration(on) and hooks.standards_in_calibration(bench=bench, on=on)


def _freeze_references(run: BenchRun) -> None:
    """The run → reference unit and calibration certificate link, frozen at test time
    (``dynerr_web.standards`` through :func:`.hooks.run_created`)."""
    hooks.run_created(run=run)


_ENV_FIELDS = {name: field for name, field, *_rest in ENV_QUANTITIES}


def _clean_environment(environment: dict | None) -> dict[str, float | None]:
    """``{"temperature", "humidity", "supply_voltage"}`` as floats or None; unknown keys and
    values that are not finite numbers are refused (code ``environment``)."""
    env = dict(environment or {})
    unknown = set(env) - set(_ENV_FIELDS)
    if unknown:
        raise ValidationError(
            {
                "environment": ValidationError(
                    _("Unknown environmental quantities: %(q)s")
                    % {"q": ", ".join(sorted(unknown))},
                    code="unknown_quantity",
                )
            },
            code="environment",
        )
    out: dict[str, float | None] = {}
    for name in _ENV_FIELDS:
        v = env.get(name)
        if v is None or v == "":
            out[name] = None
            continue
        try:
            f = float(v)
        except (TypeError, ValueError):
            f = math.nan
        if not math.isfinite(f):
            raise ValidationError(
                {
                    name: ValidationError(
                        _("%(v)r is not a number.") % {"v": v}, code="environment_not_a_number"
                    )
                },
                code="environment",
            )
        out[name] = f
    return out


def _environment_fields(env: dict) -> dict:
    return {_ENV_FIELDS[k]: v for k, v in env.items() if k in _ENV_FIELDS}


@transaction.atomic
def bench_run_record_environment(
    *,
    run: BenchRun,
    operator,
    temperature: float | None = None,
    humidity: float | None = None,
    supply_voltage: float | None = None,
    reason: str = "",
) -> BenchRun:
    """Record (or correct) the environmental conditions of a run (QA, audited).

    Parameters
    ----------
    run : BenchRun
    operator : User
        A QA operator or lead.
    temperature, humidity, supply_voltage : float or None
        Ambient temperature (°C), relative humidity (%), supply voltage (V).
    reason : str
        Why: required when a value recorded before is changed.

    Raises
    ------
    PermissionDenied
        Not QA.
    ValidationError
        A value is not a number or outside its physical range (code ``environment``), or a
        correction has no reason (code ``reason_required``).
    """
    if not roles.has_role(operator, roles.QA):
        raise PermissionDenied(_("Your role does not allow you to record conditions."))
    env = _clean_environment(
        {"temperature": temperature, "humidity": humidity, "supply_voltage": supply_voltage}
    )
    run = BenchRun.objects.select_for_update().get(pk=run.pk)
    fields = _environment_fields(env)
    changed = [f for f, v in fields.items() if getattr(run, f) is not None and getattr(run, f) != v]
    if changed and not reason.strip():
        raise ValidationError(_("Say why recorded conditions are changed."), code="reason_required")
    log = dict(run.environment_log or {})
    for name, f in _ENV_FIELDS.items():  # an entered value replaces the log column's
        if getattr(run, f) != fields[f]:
            log.pop(name, None)
    for f, v in fields.items():
        setattr(run, f, v)
    run.environment_log = log
    try:
        run.full_clean(exclude=["motion_valid", "bench_in_calibration"])
    except ValidationError as exc:
        raise ValidationError(exc.error_dict) from exc
    with audit_context(actor=operator, reason=reason.strip() or _("conditions recorded")):
        run.save(update_fields=[*fields, "environment_log"])
    return run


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


def _motion_check(run: BenchRun, pair):
    """The bench motion against what it should have been: the program's components when the
    run names a program, else the profile. Returns (summary dict, curve dict) or (None, None).
    """
    from .curves import motion_curve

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
    (outside any transaction); the fields of its result."""
    params = dict(run.params or {})
    log_link, bench_link = _run_files(run)
    log_raw = log_link.raw_file
    bench_raw = bench_link.raw_file if bench_link is not None else None
    # the records the request parsed (or, without a trusted cache, the raw bytes again)
    with (
        # named as this run uploaded them (the bytes may be stored under another's name)
        parsed_record(log_raw, params=params, name=log_link.name) as log_rec,
        parsed_record(
            bench_raw,
            params=params,
            name=bench_link.name if bench_link else None,
            columns=False,
        ) as bench_rec,
    ):
        pair, _ = read_pair(
            log_rec, bench_rec, quantity=_quantity(run.device), heading=run.heading, params=params
        )
    profile = run.profile or (run.program.profile if run.program else None)
    motion_band = (profile.band_lo_hz, profile.band_hi_hz) if profile else None
    ev_kw = {
        k: params[k]
        for k in ("max_lag_s", "resolution_hz", "nperseg", "detrend", "window")
        if params.get(k) is not None
    }
    if params.get("band"):
        ev_kw["band"] = tuple(params["band"])
    # evaluate_pair: the pair's own findings (time base, gaps, …) reach the result
    ev = evaluate_pair(
        pair,
        heading=run.heading,
        method=params.get("estimator", "blackman-tukey"),
        motion_band=motion_band,
        **ev_kw,
    )
    summary = ev.to_dict(arrays=False)
    summary["pair"] = _pair_summary(pair)
    summary["latency"] = {
        "latency_s": float(pair.latency_s),
        "compensated": bool(pair.latency_compensated),
    }
    motion_summary, motion_curve = _motion_check(run, pair)
    summary["prediction"] = _prediction(ev, profile)
    summary["budget"], summary["budget_reason"] = run_budget(
        bench=run.bench,
        device_model=run.device.device_model,
        pair=pair,
        evaluation=ev,
        on=timezone.localdate(run.tested_at),
    )
    summary["software"] = software_versions()  # numpy/scipy too (in content_sha256)
    from .curves import build_curves

    curves = build_curves(ev=ev, t=pair.t, x=pair.x, y=pair.y, motion=motion_curve)

    version = analysis.__version__
    result_params = {
        **params,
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


# ---- deterministic series ---------------------------------------------------------------------

_NUM = r"(\d+(?:[.,p]\d+)?)"
_HEADER_AMP = re.compile(r"amp(?:litude)?(?:_deg)?\s*[=:]\s*" + _NUM, re.IGNORECASE)
_HEADER_PER = re.compile(r"period(?:_s)?\s*[=:]\s*" + _NUM, re.IGNORECASE)


def _num(text: str) -> float:
    return float(text.replace(",", ".").replace("p", "."))


def harmonic_cell_from_name(name: str, first_line: str = "") -> tuple[float, float]:
    """Amplitude (°) and period (s) of a harmonic run from its file name or header.

    File names like ``A5_T7.csv``, ``amp5_per7.csv``, ``A2.5_T10s.nmea``; or a first line
    such as ``# amplitude_deg=5 period_s=7``.

    Raises
    ------
    ValidationError
        When neither names the cell.
    """
    # The file-name grammar is the CLI's (analysis.deterministic.harmonic_cell_from_name).
    amp, per = adet.harmonic_cell_from_name(Path(name).name)
    if amp is not None and per is not None:
        return amp, per
    ma, mp = _HEADER_AMP.search(first_line or ""), _HEADER_PER.search(first_line or "")
    if ma and mp:
        return _num(ma.group(1)), _num(mp.group(1))
    raise ValidationError(
        _(
            "%(name)s: cannot tell the amplitude and period of this harmonic run "
            "(name the file like A5_T7.csv for ±5° and 7 s, or start it with "
            "'# amplitude_deg=5 period_s=7')."
        )
        % {"name": name},
        code="harmonic_name_unreadable",
    )


def _first_line(path: Path) -> str:
    with path.open("rb") as fh:
        return fh.readline(500).decode("utf-8", "replace")


def deterministic_series_create(
    *,
    device: Device,
    bench: Bench,
    operator,
    files,
    heading: bool | None = None,
    tested_at: dt.datetime | None = None,
    idempotency_key: str | None = None,
) -> DeterministicSeries:
    """Accept a series of harmonic runs (several logs, or one zip of them).

    Each log holds time, bench reference and device columns of one harmonic run; its amplitude
    and period come from the file name or its first line (:func:`harmonic_cell_from_name`).
    Every file is read before anything is stored. A retry with the same `idempotency_key`
    and the same files returns the first series (as :func:`bench_run_create` does).

    Raises
    ------
    ValidationError
        For a file the reader refuses (its message), an unnamed cell, or two files for one cell.
    """
    files = list(files or [])
    if not files:
        raise ValidationError(
            {
                "files": ValidationError(
                    _("Upload at least one harmonic log (or one zip)."), code="no_harmonic_log"
                )
            }
        )
    if heading is None:
        heading = device.device_model.device_type.is_heading
    key = idempotency.clean_key(idempotency_key)
    tested_at = clean_tested_at(tested_at)
    with Spool() as spool:
        spooled: list[Spooled] = []
        for f in files:
            sp = spool.add(f)
            if sp.name.lower().endswith(".zip"):
                spooled.extend(spool.add_zip(sp))
            else:
                spooled.append(sp)
        fp = idempotency.fingerprint(
            "series", device.pk, bench.pk, heading, sorted(sp.sha256 for sp in spooled)
        )
        scope = {
            "user": operator,
            "scope": "benchruns.deterministicseries",
            "key": key,
            "fingerprint": fp,
        }
        earlier = replayed(DeterministicSeries, **scope)
        if earlier is not None:
            return earlier
        cells: dict[tuple[float, float], Spooled] = {}
        for sp in spooled:
            cell = harmonic_cell_from_name(sp.name, _first_line(sp.path))
            if cell in cells:
                raise ValidationError(
                    {
                        "files": ValidationError(
                            _("%(a)s and %(b)s are both the run ±%(amp)g° T=%(per)g s.")
                            % {"a": cells[cell].name, "b": sp.name, "amp": cell[0], "per": cell[1]},
                            code="harmonic_duplicate",
                        )
                    }
                )
            try:
                read_pair(sp.path, None, quantity=_quantity(device), heading=heading, params={})
            except AnalysisError as err:
                raise ValidationError({"files": refusal_error(err)}) from err
            cells[cell] = sp

        try:
            with stored_files_guard() as created, audit_context(actor=operator):
                series = _series_store(
                    cells,
                    created,
                    device=device,
                    bench=bench,
                    operator=operator,
                    tested_at=tested_at,
                    heading=heading,
                )
                idempotency.claim(**scope, object_id=series.pk)
        except idempotency.IdempotencyConflict:
            return replayed(DeterministicSeries, **scope)
    return series


def _series_store(cells, created, *, device, bench, operator, tested_at, heading):
    """Store the series, its files and cells (inside the caller's transaction)."""
    series = DeterministicSeries(
        device=device,
        bench=bench,
        operator=operator,
        tested_at=tested_at,
        heading=heading,
        status=Status.QUEUED,
    )
    series.full_clean()
    series.save()
    for (amp, per), sp in sorted(cells.items()):
        raw = store_spooled(sp, role=RawFile.Role.HARMONIC_LOG, user=operator, created=created)
        cell = HarmonicRun(
            series=series, amplitude_deg=amp, period_s=per, raw_file=raw, file_name=sp.name
        )
        cell.full_clean()
        cell.save()
    send_task_on_commit("benchruns", "analyse_series", series.pk)
    return series


def deterministic_series_analyse(*, series_id: int) -> DeterministicSeries:
    """Fit the sine to each harmonic run and build the amplitude × period table. Idempotent."""
    return run_job(
        DeterministicSeries,
        series_id,
        compute=_series_compute,
        write=_series_write,
        queryset=DeterministicSeries.objects.select_related("device__device_model__device_type"),
    )


def _series_compute(series: DeterministicSeries):
    """The sine fit of each harmonic run and the table (outside any transaction)."""
    cells = list(series.runs.select_related("raw_file").order_by("amplitude_deg", "period_s"))
    fits = []
    for cell in cells:
        with raw_file_local_path(cell.raw_file, name=cell.name) as path:
            pair, _ = read_pair(
                path, None, quantity=_quantity(series.device), heading=series.heading, params={}
            )
        fits.append(
            adet.harmonic_run(
                pair.t,
                pair.x,
                pair.y,
                period_s=cell.period_s,
                amplitude_deg=cell.amplitude_deg,
                heading=series.heading,
                source=cell.name,
            )
        )
    return cells, fits, adet.deterministic_table(fits).to_dict()


def _series_write(series: DeterministicSeries, value) -> list[str]:
    cells, fits, table = value
    for cell, fit in zip(cells, fits, strict=True):
        cell.rms_error_deg = float(fit.rms_error_deg)
        cell.gain = float(fit.gain)
        cell.phase_lag_deg = float(fit.phase_lag_deg)
        cell.save(update_fields=["rms_error_deg", "gain", "phase_lag_deg"])
    series.table = {**table, "software": software_versions()}
    series.analysis_version = analysis.__version__
    return ["table", "analysis_version"]
