"""Writes for bench runs, raw files and deterministic series, and the analysis the workers run.

The request path (:func:`bench_run_create`) reads the uploaded logs with the analysis readers
*before* anything is stored, so a bad file is refused with the reader's message (file, line,
what was expected) and leaves no row and no file behind. The worker path
(:func:`bench_run_analyse`) is idempotent and writes its result in one transaction.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import logging
import math
import re
import shutil
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

from django.conf import settings
from django.core.exceptions import PermissionDenied, ValidationError
from django.core.files import File
from django.core.files.storage import default_storage
from django.db import OperationalError, transaction
from django.db.models import Q
from django.utils import timezone
from django.utils.translation import gettext as _
from django.utils.translation import pgettext

import analysis
from analysis import deterministic as adet
from analysis import program as aprogram
from analysis import readers
from analysis import response as aresponse
from analysis.environment import environment_from_channels
from analysis.errors import AnalysisError, LogFormatError, RecordTooShortError
from analysis.prepare import load_pair
from analysis.profiles import SeaStateProfile as AnalysisProfile
from analysis.spectral import ESTIMATORS, evaluate_pair
from dynerr_web.benches.models import Bench
from dynerr_web.core import idempotency, roles
from dynerr_web.core.audit import audit_context
from dynerr_web.core.refusals import refusal_error, refusal_text
from dynerr_web.core.versions import software_versions
from dynerr_web.devices.models import Device
from dynerr_web.notifications.events import notify
from dynerr_web.seastates.models import BenchProgram, SeaStateProfile

from . import parsecache
from .budget import run_budget
from .environment import QUANTITIES as ENV_QUANTITIES
from .models import (
    AnalysisResult,
    BenchRun,
    DeterministicSeries,
    HarmonicRun,
    Method,
    RawFile,
    SharedLogJustification,
    Status,
)
from .uploads import Spool, Spooled

__all__ = [
    "ESTIMATORS",
    "analysis_profile",
    "bench_run_analyse",
    "bench_run_check",
    "bench_run_create",
    "bench_run_justify_shared_log",
    "bench_run_requeue_stale",
    "canonical_sha256",
    "delete_stored",
    "deterministic_series_analyse",
    "deterministic_series_create",
    "harmonic_cell_from_name",
    "heartbeat",
    "log_preview",
    "mark_failed",
    "mark_started",
    "parsed_record",
    "raw_file_local_path",
    "raw_file_open",
    "raw_file_store",
    "read_pair",
    "read_pair_records",
    "send_task_now",
    "send_task_on_commit",
    "store_spooled",
    "stored_files_guard",
]

log = logging.getLogger(__name__)

# ESTIMATORS (params["estimator"]): the estimators of the error PSD, analysis.estimators'.
_PARAM_KEYS = {"estimator", "max_lag_s", "resolution_hz", "nperseg", "band", "detrend",
               "compensate_latency", "max_gap_s", "window"}


# ---- raw files -------------------------------------------------------------------------------

def log_preview(*, uploaded, role: str) -> dict:
    """First rows of an uploaded log with the detected format, columns, units and rate.

    Parameters
    ----------
    uploaded : UploadedFile
        The file as the browser sent it (left rewound for a later store).
    role : str
        One of :class:`RawFile.Role` (``"log"``, ``"bench_log"``…), echoed back.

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
    _check_role(role)
    with Spool() as spool:
        sp = spool.add(uploaded)
        _refuse_binary(sp)
        out = dict(readers.preview(sp.path, rows=10))
    err = out.get("error")
    if err:
        raise LogFormatError(sp.name, err.get("line"), err.get("message", ""),
                             err.get("expected"), code=err.get("code"),
                             params=err.get("params"))
    out.update({"name": sp.name, "size": sp.size, "sha256": sp.sha256, "role": role})
    for col in out.get("columns") or []:
        # The reader's role names stay as data; ``role_label`` is the page's wording.
        col["role_label"] = _column_role(col.get("role"))
    return out


def _column_role(role: str | None) -> str:
    """A CSV column's role as the reader names it, in the active language."""
    labels = {"time": pgettext("column role", "time"), "reference": _("reference"),
              "device": _("device"), "other": _("other"),
              "skipped": pgettext("column role", "skipped")}
    return str(labels.get(role, role or ""))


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
        raise LogFormatError(sp.name, 1, f"the file is a {kind}, not a text log",
                             "a CSV/TSV or NMEA 0183 text log",
                             code="binary_file", params={"what": kind})


def raw_file_store(*, uploaded, role: str, user) -> RawFile:
    """Keep an uploaded file byte for byte under a content-addressed name.

    The SHA-256 is computed while the upload streams to a temporary file; a file whose content
    is already stored is not stored twice (the existing :class:`RawFile` is returned).

    Raises
    ------
    ValidationError
        When the file is empty or larger than ``settings.DYNERR_MAX_UPLOAD_MB``.
    """
    _check_role(role)
    with Spool() as spool:
        sp = spool.add(uploaded)
        with stored_files_guard() as created, audit_context(actor=user):
            return store_spooled(sp, role=role, user=user, created=created)


def _check_role(role: str) -> None:
    if role not in RawFile.Role.values:
        raise ValidationError(_("Unknown file role %(role)s.") % {"role": role})


def store_spooled(sp: Spooled, *, role: str, user, summary: dict | None = None,
                   created: list[str], record=None, read_options: dict | None = None) -> RawFile:
    """Store a spooled file as a new :class:`RawFile` (or return the one with its content).

    `record`, the :class:`analysis.readers.LogRecord` the request parsed from it with
    `read_options`, is kept next to it for the worker (:mod:`.parsecache`, entry
    ``summary["parsed"]``); a file stored before keeps its own summary, and the worker parses
    it again.
    """
    existing = RawFile.objects.filter(sha256=sp.sha256, size=sp.size).order_by("pk").first()
    if existing is not None:
        return existing
    summary = dict(summary or {})
    if record is not None:
        summary["parsed"] = parsecache.save_record(
            record, raw_sha256=sp.sha256, options=dict(read_options or {}), created=created)
    raw = RawFile(original_name=sp.name, size=sp.size, sha256=sp.sha256, role=role,
                  uploaded_by=user if getattr(user, "pk", None) else None,
                  summary=summary)
    with sp.path.open("rb") as fh:
        raw.file.save(sp.name, File(fh, name=sp.name), save=False)
    created.append(raw.file.name)
    raw.full_clean(exclude=[] if raw.uploaded_by_id else ["uploaded_by"])
    raw.save()
    return raw


@contextmanager
def stored_files_guard():
    """One transaction that removes the files it stored if, and only if, it does not commit.

    Yields the list the caller appends each newly stored storage name to (what
    :func:`store_spooled` does). An exception *before* the COMMIT rolls the rows back and
    deletes those files; once the COMMIT has happened the files belong to committed rows and
    are never deleted, whatever happens next (a broker that cannot take the analysis message
    after the commit is handled by :func:`send_task_on_commit`, which does not raise). Inside
    an outer transaction (a test, ``ATOMIC_REQUESTS``) "committed" means that outer COMMIT.
    """
    created: list[str] = []
    committed = False

    def _committed() -> None:
        nonlocal committed
        committed = True

    try:
        with transaction.atomic():
            # Registered first, so it runs before any other on-commit callback of the block.
            transaction.on_commit(_committed)
            yield created
    except BaseException:
        if not committed:
            delete_stored(created)
        else:  # an on-commit callback raised: the rows are committed, so are their files
            log.error("an error after COMMIT; the stored files %s are kept", created)
        raise


def replayed(model, *, user, scope: str, key: str | None, fingerprint: str):
    """The object an earlier request with idempotency `key` made (with ``replayed = True``),
    or None. Raises ValidationError when the key was used for other content."""
    obj_id = idempotency.replay(user=user, scope=scope, key=key, fingerprint=fingerprint)
    if obj_id is None:
        return None
    obj = model.objects.get(pk=obj_id)
    obj.replayed = True
    return obj


def delete_stored(names: list[str]) -> None:
    for name in names:
        try:
            default_storage.delete(name)
        except OSError:  # the original error matters more than a leftover file
            log.warning("could not remove %s after a failed upload", name)


def raw_file_open(*, raw_file: RawFile, user, via: str = "web"):
    """Open a stored raw file for download and record who took it in the audit trail.

    The stored bytes are hashed first and again while they are served
    (:class:`~.integrity.VerifiedStream`, an iterable of byte chunks): a file that no longer
    hashes to ``raw_file.sha256`` is refused and the failure audited. The caller checks the
    role.

    Raises
    ------
    IntegrityFailure
        Code ``raw_file_hash_mismatch`` or ``raw_file_missing``.
    """
    from dynerr_web.core.audit import audit_event

    from .integrity import IntegrityFailure, VerifiedStream, check_raw_file

    check = check_raw_file(raw_file)
    if not check.ok:
        raise IntegrityFailure(check)
    fh = raw_file.file.open("rb")
    audit_event(raw_file, "download", actor=user, via=via, sha256=raw_file.sha256)
    return VerifiedStream(raw_file, fh)


@contextmanager
def raw_file_local_path(raw: RawFile):
    """A local path to a stored raw file (the storage's own path, or a temporary copy).

    Workers on other hosts read the same files through Django storage (S3 in production);
    the copy keeps the original file name so reader messages name it.
    """
    try:
        path = Path(raw.file.path)
    except (NotImplementedError, AttributeError, ValueError):
        path = None
    if path is not None and path.exists():
        yield path
        return
    tmp = Path(tempfile.mkdtemp(prefix="dynerr-raw-"))
    try:
        target = tmp / raw.original_name
        with raw.file.open("rb") as src, target.open("wb") as dst:
            shutil.copyfileobj(src, dst, 1024 * 1024)
        yield target
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


# ---- bench runs ------------------------------------------------------------------------------

def _quantity(device: Device) -> str:
    return device.device_model.device_type.quantity


def _clean_params(params: dict | None) -> dict:
    params = dict(params or {})
    unknown = set(params) - _PARAM_KEYS
    if unknown:
        raise ValidationError({"params": _("Unknown analysis parameters: %(p)s.")
                               % {"p": ", ".join(sorted(unknown))}})
    est = params.setdefault("estimator", "blackman-tukey")
    if est not in ESTIMATORS:
        raise ValidationError({"params": _("Estimator must be one of %(e)s, not %(v)s.")
                               % {"e": ", ".join(ESTIMATORS), "v": est}})
    band = params.get("band")
    if band is not None:
        try:
            lo, hi = (float(v) for v in band)
        except (TypeError, ValueError):
            raise ValidationError({"params": _("A band is two frequencies [f1, f2] in Hz.")}) \
                from None
        if not 0 <= lo < hi:
            raise ValidationError({"params": _("The band must satisfy 0 ≤ f1 < f2.")})
        params["band"] = [lo, hi]
    return params


def read_pair(log_path, bench_path, *, quantity: str, heading: bool, params: dict,
              environment: dict | None = None):
    """Read the log(s) and align them. Returns (pair, {file name: reader summary}).

    `log_path` and `bench_path` are paths, or :class:`analysis.readers.LogRecord` already
    read (the parsed cache, :mod:`.parsecache`). ``environment``, a dict, receives the
    environmental columns found in the logs
    (:func:`analysis.environment.environment_from_channels`; the bench log's first).
    """
    pair, summaries, _records = read_pair_records(log_path, bench_path, quantity=quantity,
                                                  heading=heading, params=params,
                                                  environment=environment)
    return pair, summaries


def read_pair_records(log, bench, *, quantity: str, heading: bool, params: dict,
                      environment: dict | None = None):
    """:func:`read_pair` that also returns the records read, ``(log_rec, bench_rec)``."""
    read_kw = {k: v for k, v in parsecache.read_options(params).items() if v is not None}
    log_rec = log if isinstance(log, readers.LogRecord) else readers.read_log(log, **read_kw)
    bench_rec = bench
    if bench is not None and not isinstance(bench, readers.LogRecord):
        bench_rec = readers.read_log(bench, **read_kw)
    kw = {"quantity": quantity, "heading": heading}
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


@contextmanager
def parsed_record(raw: RawFile | None, *, params: dict):
    """The worker's record of `raw`: the request's parsed cache when it can be trusted
    (:func:`.parsecache.load_record`), else `raw`'s bytes parsed again. None for no file."""
    if raw is None:
        yield None
        return
    options = parsecache.read_options(params)
    try:
        shown = raw.file.path
    except (NotImplementedError, AttributeError, ValueError):
        shown = raw.original_name
    record = parsecache.load_record(raw, options=options, path=shown)
    if record is not None:
        yield record
        return
    read_kw = {k: v for k, v in options.items() if v is not None}
    with raw_file_local_path(raw) as path:
        yield readers.read_log(path, **read_kw)


def _field_of(err: AnalysisError, paths: dict[str, Path]) -> str:
    where = getattr(err, "path", None)
    for field, path in paths.items():
        if where is not None and Path(where).name == path.name and str(where) == str(path):
            return field
    return next(iter(paths))


def _pair_summary(pair) -> dict:
    return pair.to_dict(arrays=False)


def bench_run_create(*, device: Device, bench: Bench, operator, log, bench_log=None,
                     program: BenchProgram | None = None,
                     profile: SeaStateProfile | None = None, method: str = Method.SPECTRAL,
                     heading: bool | None = None, params: dict | None = None,
                     tested_at: dt.datetime | None = None,
                     idempotency_key: str | None = None,
                     environment: dict | None = None) -> BenchRun:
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
        ``compensate_latency``, ``max_gap_s``, ``window``.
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
        raise ValidationError({"method": _("A bench run uses the spectral method; harmonic runs "
                                           "are uploaded as a deterministic series.")})
    if program is not None:
        if profile is not None and profile.pk != program.profile_id:
            raise ValidationError({"profile": _("Program %(p)s was made from profile "
                                                "%(prof)s, not %(other)s.")
                                   % {"p": program.code, "prof": program.profile,
                                      "other": profile}})
        if program.bench_id != bench.pk:
            raise ValidationError({"program": _("Program %(p)s was made for bench %(b)s.")
                                   % {"p": program.code, "b": program.bench.code}})
        profile = program.profile
    if profile is None:
        raise ValidationError({"profile": _("Name the program or the sea-state profile the "
                                            "bench ran.")})
    if heading is None:
        heading = device.device_model.device_type.is_heading
    params = _clean_params(params)
    env = _clean_environment(environment)
    key = idempotency.clean_key(idempotency_key)
    tested_at = tested_at or timezone.now()
    if timezone.is_naive(tested_at):
        tested_at = timezone.make_aware(tested_at)

    with Spool() as spool:
        sp_log = spool.add(log)
        sp_bench = spool.add(bench_log) if bench_log is not None else None
        fp = idempotency.fingerprint("bench_run", device.pk, bench.pk, sp_log.sha256,
                                     sp_bench.sha256 if sp_bench else None,
                                     program.pk if program else None, profile.pk, params,
                                     *([env] if any(v is not None for v in env.values())
                                       else []))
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
                sp_log.path, sp_bench.path if sp_bench else None, quantity=_quantity(device),
                heading=heading, params=params, environment=from_log)
        except AnalysisError as err:
            raise ValidationError({_field_of(err, paths): refusal_error(err)}) from err
        refusal = _rate_refusal(pair, profile, sp_log, sp_bench)
        if refusal is not None:
            raise ValidationError({refusal["field"]: ValidationError(refusal["text"],
                                                                     code=refusal["code"])})

        try:
            with stored_files_guard() as created, audit_context(actor=operator):
                run = _bench_run_store(sp_log, sp_bench, summaries, created, device=device,
                                       bench=bench, program=program, profile=profile,
                                       method=method, heading=heading, operator=operator,
                                       tested_at=tested_at, params=params, records=records,
                                       environment=env, environment_log=from_log)
                idempotency.claim(**scope, object_id=run.pk)
        except idempotency.IdempotencyConflict:
            return replayed(BenchRun, **scope)
    return run


def _rate_refusal(pair, profile: SeaStateProfile, sp_log: Spooled,
                  sp_bench: Spooled | None) -> dict | None:
    """``{"code": "rate_below_band", "field", "text", ...}`` when the pair's rate cannot show
    the profile's motion band (Nyquist: fs/2 must exceed the band's upper edge), else None."""
    if profile.band_hi_hz < pair.fs / 2:
        return None
    # The pair lives at the instants of the sparser log (Pair.clock): name that file.
    on_bench = sp_bench is not None and getattr(pair, "clock", "reference") == "reference"
    clock, field = (sp_bench, "bench_log") if on_bench else (sp_log, "log")
    return {"code": "rate_below_band", "field": field,
            "text": _("%(name)s: sampled at %(fs).3g Hz, it cannot show the motion band up to "
                      "%(hi).3g Hz (expected a rate above %(need).3g Hz).")
            % {"name": clock.name, "fs": pair.fs, "hi": profile.band_hi_hz,
               "need": 2 * profile.band_hi_hz},
            "fs_hz": float(pair.fs), "band_hi_hz": float(profile.band_hi_hz),
            "two_clocks": sp_bench is not None}


# A record this much shorter than its program is warned about before it is stored.
PROGRAM_DURATION_SLACK = 0.95


def bench_run_check(*, device: Device, bench: Bench, log, bench_log=None,
                    program: BenchProgram | None = None,
                    profile: SeaStateProfile | None = None, heading: bool | None = None,
                    params: dict | None = None) -> dict:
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
            out["refusals"].append({"code": "program_mismatch", "field": "profile", "text": _(
                "Program %(p)s was made from profile %(prof)s, not %(other)s.")
                % {"p": program.code, "prof": program.profile, "other": profile}})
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
            pair, _summaries = read_pair(sp_log.path, sp_bench.path if sp_bench else None,
                                         quantity=_quantity(device), heading=heading,
                                         params=params)
        except RecordTooShortError as err:
            paths = {"log": sp_log.path, **({"bench_log": sp_bench.path} if sp_bench else {})}
            if sp_bench is None and err.duration_s is not None:
                # One file: there is no "overlap" of two records, only its length.
                text = _("%(name)s: the record is %(t).3g s long; the analysis needs at "
                         "least %(need).3g s.") % {"name": sp_log.name, "t": err.duration_s,
                                                   "need": err.required_s or 0}
            else:
                text = refusal_text(err)
            out["refusals"].append({"code": "record_too_short", "field": _field_of(err, paths),
                                    "text": text, "duration_s": err.duration_s,
                                    "required_s": err.required_s})
            out["ok"] = False
            return out
        except AnalysisError as err:
            paths = {"log": sp_log.path, **({"bench_log": sp_bench.path} if sp_bench else {})}
            # "code" stays "unreadable" for the form's script; "refusal" names the reader's.
            out["refusals"].append({"code": "unreadable", "field": _field_of(err, paths),
                                    "text": refusal_text(err), "refusal": err.code})
            out["ok"] = False
            return out
        out.update({"fs_hz": float(pair.fs), "n": len(pair.t),
                    "duration_s": float(pair.t[-1] - pair.t[0]) if len(pair.t) else 0.0})
        if profile is not None:
            refusal = _rate_refusal(pair, profile, sp_log, sp_bench)
            if refusal is not None:
                out["refusals"].append(refusal)
    if program is not None and program.duration_s:
        duration = out["duration_s"]
        if duration < PROGRAM_DURATION_SLACK * program.duration_s:
            out["findings"].append({
                "code": "shorter_than_program",
                "text": f"The record is {duration:.4g} s long but program {program.code} runs "
                        f"{program.duration_s:.4g} s: only "
                        f"{100.0 * duration / program.duration_s:.0f} % of the program was "
                        "recorded. Check that the whole log was chosen; a short record may "
                        "fail the certificate's record-length condition.",
                "duration_s": duration, "program_s": float(program.duration_s),
                "program": program.code})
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
    from dynerr_web.core.roles import ADMIN, QA_LEAD, has_role

    from .selectors import shared_log

    if not has_role(lead, [QA_LEAD, ADMIN]):
        raise ValidationError(_("Only a QA lead may justify certifying a shared log."),
                              code="not_a_lead")
    reason = (reason or "").strip()
    if len(reason) < 10:
        raise ValidationError({"reason": ValidationError(
            _("Say why in a sentence (at least 10 characters)."), code="reason_required")})
    with transaction.atomic(), audit_context(actor=lead, reason=reason):
        run = BenchRun.objects.select_for_update().get(pk=run.pk)
        shared = shared_log(run=run)
        if shared is None or not shared.other_devices:
            raise ValidationError(_("No run of another device holds this run's log: there is "
                                    "nothing to justify."), code="no_shared_log")
        justification = SharedLogJustification(run=run, other_run_ids=shared.other_device_ids,
                                               reason=reason, recorded_by=lead)
        justification.full_clean()
        justification.save()
    return justification


def _bench_run_store(sp_log, sp_bench, summaries, created, *, device, bench, program, profile,
                     method, heading, operator, tested_at, params,
                     records=(None, None), environment: dict | None = None,
                     environment_log: dict | None = None) -> BenchRun:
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
    files = [store_spooled(sp_log, role=RawFile.Role.LOG if sp_bench is None
                            else RawFile.Role.DEVICE_LOG, user=operator,
                            summary=summaries.get(sp_log.name), created=created,
                            record=records[0], read_options=options)]
    if sp_bench is not None:
        files.append(store_spooled(sp_bench, role=RawFile.Role.BENCH_LOG,
                                    user=operator,
                                    summary=summaries.get(sp_bench.name),
                                    created=created, record=records[1],
                                    read_options=options))
    run = BenchRun(
        device=device, bench=bench, program=program, profile=profile,
        method=method, heading=heading, operator=operator, tested_at=tested_at,
        params=params, status=Status.QUEUED, queued_at=timezone.now(),
        bench_in_calibration=_in_calibration(bench, timezone.localdate(tested_at)),
        **_environment_fields(environment), environment_log=log_env,
    )
    # motion_valid stays None (unknown) until the analysis; the field is not blank=True.
    run.full_clean(exclude=["motion_valid"])
    run.save()
    _freeze_references(run)
    run.raw_files.add(*files)
    send_task_on_commit("benchruns", "analyse_run", run.pk)
    return run


def _in_calibration(bench: Bench, on) -> bool:
    """The bench's own interval and every reference standard in use on it (issue 12)."""
    from dynerr_web.standards.services import references_in_calibration

    return bench.in_calibration(on) and references_in_calibration(bench=bench, on=on)


def _freeze_references(run: BenchRun) -> None:
    """The run → reference unit and calibration certificate link, frozen at test time."""
    from dynerr_web.standards.services import run_references_freeze

    run_references_freeze(run=run)


_ENV_FIELDS = {name: field for name, field, *_rest in ENV_QUANTITIES}


def _clean_environment(environment: dict | None) -> dict[str, float | None]:
    """``{"temperature", "humidity", "supply_voltage"}`` as floats or None; unknown keys and
    values that are not finite numbers are refused (code ``environment``)."""
    env = dict(environment or {})
    unknown = set(env) - set(_ENV_FIELDS)
    if unknown:
        raise ValidationError({"environment": _("Unknown environmental quantities: %(q)s")
                               % {"q": ", ".join(sorted(unknown))}}, code="environment")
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
            raise ValidationError({name: _("%(v)r is not a number.") % {"v": v}},
                                  code="environment")
        out[name] = f
    return out


def _environment_fields(env: dict) -> dict:
    return {_ENV_FIELDS[k]: v for k, v in env.items() if k in _ENV_FIELDS}


@transaction.atomic
def bench_run_record_environment(*, run: BenchRun, operator, temperature: float | None = None,
                                 humidity: float | None = None,
                                 supply_voltage: float | None = None,
                                 reason: str = "") -> BenchRun:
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
    env = _clean_environment({"temperature": temperature, "humidity": humidity,
                              "supply_voltage": supply_voltage})
    run = BenchRun.objects.select_for_update().get(pk=run.pk)
    fields = _environment_fields(env)
    changed = [f for f, v in fields.items() if getattr(run, f) is not None
               and getattr(run, f) != v]
    if changed and not reason.strip():
        raise ValidationError(_("Say why recorded conditions are changed."),
                              code="reason_required")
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
        raise ValidationError(exc.message_dict, code="environment") from exc
    with audit_context(actor=operator, reason=reason.strip() or _("conditions recorded")):
        run.save(update_fields=[*fields, "environment_log"])
    return run


def _run_files(run: BenchRun) -> tuple[RawFile, RawFile | None]:
    """(device or combined log, bench log or None). A deduplicated file keeps the role it was
    first stored with, so with two files the one that is not the bench log is the device's."""
    files = list(run.raw_files.all())
    if len(files) == 1:
        return files[0], None
    bench = [f for f in files if f.role == RawFile.Role.BENCH_LOG]
    if len(files) == 2 and len(bench) == 1:
        other = next(f for f in files if f.pk != bench[0].pk)
        return other, bench[0]
    raise AnalysisError(f"run {run.pk} has {len(files)} raw files; expected a log, or a device "
                        "log and a bench log")


def canonical_sha256(payload) -> str:
    """SHA-256 of the canonical JSON (sorted keys, no spaces) of `payload`."""
    body = json.dumps(payload, sort_keys=True, separators=(",", ":"), allow_nan=False,
                      default=str)
    return hashlib.sha256(body.encode()).hexdigest()


def mark_started(model, obj_id: int):
    """Lock, skip a finished object, else mark it running. Returns (obj, started).

    The start is the first heartbeat (see :func:`heartbeat`).
    """
    with transaction.atomic():
        obj = model.objects.select_for_update().get(pk=obj_id)
        if obj.status in (Status.DONE, Status.FAILED):
            return obj, False
        obj.status = Status.RUNNING
        obj.attempts += 1
        obj.started_at = obj.heartbeat_at = timezone.now()
        obj.error = ""
        obj.save(update_fields=["status", "attempts", "started_at", "heartbeat_at", "error"])
    return obj, True


@contextmanager
def heartbeat(model, obj_id: int, *, interval_s: float | None = None):
    """Write ``heartbeat_at = now`` on a running object every `interval_s` seconds meanwhile.

    A daemon thread of the worker process (its own database connection, closed at the end)
    does it, so it stops with the process: a worker SIGKILLed mid-analysis leaves a heartbeat
    that ages, and :func:`bench_run_requeue_stale` re-queues the work after
    ``DYNERR_STALE_RUN_SECONDS``. Off for eager tasks (tests) and `interval_s` ≤ 0. The
    heartbeat is a queryset ``UPDATE`` of one technical column, on purpose not an audited
    change.
    """
    import threading

    from django.db import connection as _connection

    interval = settings.DYNERR_HEARTBEAT_SECONDS if interval_s is None else interval_s
    if interval <= 0 or settings.CELERY_TASK_ALWAYS_EAGER:
        yield
        return
    stop = threading.Event()

    def _beat() -> None:
        try:
            while not stop.wait(interval):
                try:
                    model.objects.filter(pk=obj_id, status=Status.RUNNING).update(
                        heartbeat_at=timezone.now())
                except Exception:  # a missed beat is not fatal; the next one may pass
                    log.warning("heartbeat of %s %s failed", model.__name__, obj_id,
                                exc_info=True)
        finally:
            _connection.close()

    thread = threading.Thread(target=_beat, name=f"heartbeat-{model.__name__}-{obj_id}",
                              daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join(timeout=5)


def mark_failed(model, obj_id: int, message: str):
    with transaction.atomic():
        obj = model.objects.select_for_update().get(pk=obj_id)
        if obj.status == Status.DONE:
            return obj
        obj.status = Status.FAILED
        obj.error = message[:4000]
        obj.finished_at = timezone.now()
        obj.save(update_fields=["status", "error", "finished_at"])
    return obj


def analysis_profile(profile: SeaStateProfile) -> AnalysisProfile:
    """The :class:`analysis.profiles.SeaStateProfile` a stored profile holds."""
    d = dict(profile.spectrum)
    d.setdefault("name", profile.name)
    d.setdefault("axis", profile.axis)
    d.setdefault("band", [profile.band_lo_hz, profile.band_hi_hz])
    return AnalysisProfile.from_dict(d)


def _motion_check(run: BenchRun, pair):
    """The bench motion against what it should have been: the program's components when the
    run names a program, else the profile. Returns (summary dict, curve dict) or (None, None).
    """
    from dynerr_web.seastates.services import analysis_program

    from .curves import motion_curve

    if run.program is not None:
        target = analysis_program(run.program)
        alarm_db, abort_db = run.program.alarm_db, run.program.abort_db
    elif run.profile is not None:
        target = analysis_profile(run.profile)
        alarm_db, abort_db = 3.0, 6.0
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
    prof = analysis_profile(profile)
    try:
        pred = aresponse.predict_sigma(ev.response, profile_f=prof.f,
                                       profile_G=prof.density(prof.f))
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
    run, started = mark_started(BenchRun, run_id)
    if not started:
        return run
    if settings.DYNERR_TEST_ANALYSIS_DELAY_S:  # fault-injection tests only (settings.py)
        time.sleep(settings.DYNERR_TEST_ANALYSIS_DELAY_S)
    run = (BenchRun.objects.select_related("device__device_model__device_type", "program",
                                           "program__profile", "profile", "bench")
           .prefetch_related("raw_files").get(pk=run_id))
    params = dict(run.params or {})
    try:
        log_raw, bench_raw = _run_files(run)
        # the records the request parsed (or, without a trusted cache, the raw bytes again)
        with parsed_record(log_raw, params=params) as log_rec, \
                parsed_record(bench_raw, params=params) as bench_rec:
            pair, _ = read_pair(log_rec, bench_rec, quantity=_quantity(run.device),
                                 heading=run.heading, params=params)
        profile = run.profile or (run.program.profile if run.program else None)
        motion_band = (profile.band_lo_hz, profile.band_hi_hz) if profile else None
        ev_kw = {k: params[k] for k in ("max_lag_s", "resolution_hz", "nperseg", "detrend",
                                         "window") if params.get(k) is not None}
        if params.get("band"):
            ev_kw["band"] = tuple(params["band"])
        # evaluate_pair: the pair's own findings (time base, gaps, …) reach the result
        ev = evaluate_pair(pair, heading=run.heading,
                           method=params.get("estimator", "blackman-tukey"),
                           motion_band=motion_band, **ev_kw)
        summary = ev.to_dict(arrays=False)
        summary["pair"] = _pair_summary(pair)
        summary["latency"] = {"latency_s": float(pair.latency_s),
                              "compensated": bool(pair.latency_compensated)}
        motion_summary, motion_curve = _motion_check(run, pair)
        summary["prediction"] = _prediction(ev, profile)
        summary["budget"], summary["budget_reason"] = run_budget(
            bench=run.bench, device_model=run.device.device_model, pair=pair, evaluation=ev,
            on=timezone.localdate(run.tested_at))
        summary["software"] = software_versions()  # numpy/scipy too (in content_sha256)
        from .curves import build_curves

        curves = build_curves(ev=ev, t=pair.t, x=pair.x, y=pair.y, motion=motion_curve)
    except OperationalError:
        raise
    except AnalysisError as err:
        return _run_failed(run_id, str(err))
    except Exception as err:  # a bug must not leave the run "running" for ever
        log.exception("analysis of run %s failed", run_id)
        return _run_failed(run_id, f"internal error: {type(err).__name__}: {err}")

    version = analysis.__version__
    result_params = {**params, "method": ev.method, "window": ev.window,
                     "max_lag_s": ev.max_lag_s, "nperseg": ev.nperseg,
                     "resolution_hz": ev.resolution_hz,
                     "motion_band_hz": [float(ev.motion_band[0]), float(ev.motion_band[1])]}
    digest = canonical_sha256({"analysis_version": version, "params": result_params,
                               "summary": summary, "curves": curves,
                               "motion_check": motion_summary})
    with transaction.atomic():
        run = BenchRun.objects.select_for_update().get(pk=run_id)
        if run.status == Status.DONE or AnalysisResult.objects.filter(run_id=run_id).exists():
            return run
        result = AnalysisResult(
            run=run, analysis_version=version, params=result_params,
            sigma_deg=ev.sigma, mean_deg=ev.mean, rms_deg=ev.rms, sigma_time_deg=ev.sigma_time,
            sigma_ci_low_deg=ev.sigma_ci95[0], sigma_ci_high_deg=ev.sigma_ci95[1],
            dof=ev.dof, n=ev.n, fs_hz=ev.fs_hz, duration_s=ev.duration_s, summary=summary,
            curves=curves, motion_check=motion_summary, content_sha256=digest,
        )
        result.full_clean()
        result.save()
        run.status = Status.DONE
        run.sigma_deg = ev.sigma
        run.mean_deg = ev.mean
        run.motion_valid = None if motion_summary is None else bool(motion_summary["valid"])
        run.finished_at = timezone.now()
        run.error = ""
        run.save(update_fields=["status", "sigma_deg", "mean_deg", "motion_valid",
                                "finished_at", "error"])
        notify("run.done", run)
    return run


def _run_failed(run_id: int, message: str) -> BenchRun:
    with transaction.atomic():
        run = mark_failed(BenchRun, run_id, message)
        if run.status == Status.FAILED:
            notify("run.failed", run)
    return run


def bench_run_requeue_stale(*, older_than_s: float | None = None,
                            queued_older_than_s: float | None = None) -> int:
    """Send back to the queue the work a dead worker (or a lost message) left behind.

    Runs, deterministic series and sea-trial analyses ``running`` whose worker has not written
    a heartbeat (:func:`heartbeat`, or the start when there is none) for `older_than_s`
    seconds (default ``settings.DYNERR_STALE_RUN_SECONDS``, a minute) go back to ``queued`` and
    are sent again when the transaction commits; ones still ``queued`` for
    `queued_older_than_s` seconds (default `older_than_s` when that is given, else
    ``settings.DYNERR_QUEUED_RESEND_SECONDS``) are sent again, and their queue time is reset
    so each is re-sent at most once per period. The analysis is idempotent (a re-delivered
    message of finished work is a no-op; a result is written once, under ``SELECT … FOR
    UPDATE``), so a duplicate message is harmless. Rows another sweep holds are skipped
    (``skip_locked``). Returns how many were sent.
    """
    from dynerr_web.references.models import SeaTrialReference

    limit = settings.DYNERR_STALE_RUN_SECONDS if older_than_s is None else older_than_s
    if queued_older_than_s is None:
        queued_older_than_s = (settings.DYNERR_QUEUED_RESEND_SECONDS if older_than_s is None
                               else older_than_s)
    now = timezone.now()
    cutoff = now - dt.timedelta(seconds=float(limit))
    queued_cutoff = now - dt.timedelta(seconds=float(queued_older_than_s))
    count = 0
    targets = ((BenchRun, "queued_at", "benchruns", "analyse_run"),
               (DeterministicSeries, "created_at", "benchruns", "analyse_series"),
               (SeaTrialReference, "created_at", "references", "analyse_sea_trial"))
    lost = Q(heartbeat_at__lt=cutoff) | Q(heartbeat_at__isnull=True, started_at__lt=cutoff)
    with transaction.atomic(), audit_context(reason="stale analysis re-queued"):
        for model, queued_field, app, task in targets:
            running = (model.objects.select_for_update(skip_locked=True)
                       .filter(lost, status=Status.RUNNING))
            for obj in running:
                obj.status = Status.QUEUED
                update = ["status"]
                if queued_field == "queued_at":
                    obj.queued_at = now
                    update.append("queued_at")
                obj.save(update_fields=update)
                send_task_on_commit(app, task, obj.pk)
                count += 1
            waiting = (model.objects.select_for_update(skip_locked=True)
                       .filter(status=Status.QUEUED, **{f"{queued_field}__lt": queued_cutoff}))
            for obj in waiting:
                if queued_field == "queued_at":
                    obj.queued_at = now
                    obj.save(update_fields=["queued_at"])
                send_task_on_commit(app, task, obj.pk)
                count += 1
    if count:
        log.warning("re-sent %d stale analyses (no heartbeat for %s s, or queued for %s s)",
                    count, limit, queued_older_than_s)
    return count


def send_task_on_commit(app: str, task: str, obj_id: int) -> None:
    """Send ``dynerr_web.<app>.tasks.<task>(obj_id)`` to a worker once the transaction commits.

    Best effort: the rows are committed by then, so a broker that cannot take the message
    (down, restarting, full) is logged and the object stays ``queued``; the sweep
    (:func:`bench_run_requeue_stale`) sends it again. The caller's request still succeeds.
    """
    transaction.on_commit(lambda: send_task_now(app, task, obj_id))


def send_task_now(app: str, task: str, obj_id: int) -> bool:
    """Publish the task now; False (logged, never raised) when the broker refuses it."""
    import importlib

    fn = getattr(importlib.import_module(f"dynerr_web.{app}.tasks"), task)
    try:
        fn.delay(obj_id)
    except Exception as exc:
        if fn.app.conf.task_always_eager:  # no broker involved: the task itself raised
            raise
        log.warning("could not send %s.%s(%s) to the broker (%s: %s); it stays queued and the "
                    "stale-work sweep sends it again", app, task, obj_id, type(exc).__name__,
                    exc)
        return False
    return True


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
    raise ValidationError(_("%(name)s: cannot tell the amplitude and period of this harmonic run "
                            "(name the file like A5_T7.csv for ±5° and 7 s, or start it with "
                            "'# amplitude_deg=5 period_s=7').") % {"name": name})


def _first_line(path: Path) -> str:
    with path.open("rb") as fh:
        return fh.readline(500).decode("utf-8", "replace")


def deterministic_series_create(*, device: Device, bench: Bench, operator, files,
                                heading: bool | None = None,
                                tested_at: dt.datetime | None = None,
                                idempotency_key: str | None = None) -> DeterministicSeries:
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
        raise ValidationError({"files": _("Upload at least one harmonic log (or one zip).")})
    if heading is None:
        heading = device.device_model.device_type.is_heading
    key = idempotency.clean_key(idempotency_key)
    tested_at = tested_at or timezone.now()
    with Spool() as spool:
        spooled: list[Spooled] = []
        for f in files:
            sp = spool.add(f)
            if sp.name.lower().endswith(".zip"):
                spooled.extend(spool.add_zip(sp))
            else:
                spooled.append(sp)
        fp = idempotency.fingerprint("series", device.pk, bench.pk, heading,
                                     sorted(sp.sha256 for sp in spooled))
        scope = {"user": operator, "scope": "benchruns.deterministicseries", "key": key,
                 "fingerprint": fp}
        earlier = replayed(DeterministicSeries, **scope)
        if earlier is not None:
            return earlier
        cells: dict[tuple[float, float], Spooled] = {}
        for sp in spooled:
            cell = harmonic_cell_from_name(sp.name, _first_line(sp.path))
            if cell in cells:
                raise ValidationError({"files": _("%(a)s and %(b)s are both the run ±%(amp)g° "
                                                  "T=%(per)g s.")
                                       % {"a": cells[cell].name, "b": sp.name, "amp": cell[0],
                                          "per": cell[1]}})
            try:
                read_pair(sp.path, None, quantity=_quantity(device), heading=heading,
                           params={})
            except AnalysisError as err:
                raise ValidationError({"files": refusal_error(err)}) from err
            cells[cell] = sp

        try:
            with stored_files_guard() as created, audit_context(actor=operator):
                series = _series_store(cells, created, device=device, bench=bench,
                                       operator=operator, tested_at=tested_at, heading=heading)
                idempotency.claim(**scope, object_id=series.pk)
        except idempotency.IdempotencyConflict:
            return replayed(DeterministicSeries, **scope)
    return series


def _series_store(cells, created, *, device, bench, operator, tested_at, heading):
    """Store the series, its files and cells (inside the caller's transaction)."""
    series = DeterministicSeries(device=device, bench=bench, operator=operator,
                                 tested_at=tested_at, heading=heading,
                                 status=Status.QUEUED)
    series.full_clean()
    series.save()
    for (amp, per), sp in sorted(cells.items()):
        raw = store_spooled(sp, role=RawFile.Role.HARMONIC_LOG, user=operator,
                             created=created)
        cell = HarmonicRun(series=series, amplitude_deg=amp, period_s=per,
                           raw_file=raw)
        cell.full_clean()
        cell.save()
    send_task_on_commit("benchruns", "analyse_series", series.pk)
    return series


def deterministic_series_analyse(*, series_id: int) -> DeterministicSeries:
    """Fit the sine to each harmonic run and build the amplitude × period table. Idempotent."""
    series, started = mark_started(DeterministicSeries, series_id)
    if not started:
        return series
    series = (DeterministicSeries.objects.select_related("device__device_model__device_type")
              .get(pk=series_id))
    cells = list(series.runs.select_related("raw_file").order_by("amplitude_deg", "period_s"))
    fits = []
    try:
        for cell in cells:
            with raw_file_local_path(cell.raw_file) as path:
                pair, _ = read_pair(path, None, quantity=_quantity(series.device),
                                     heading=series.heading, params={})
            fits.append(adet.harmonic_run(pair.t, pair.x, pair.y, period_s=cell.period_s,
                                          amplitude_deg=cell.amplitude_deg,
                                          heading=series.heading,
                                          source=cell.raw_file.original_name))
        table = adet.deterministic_table(fits).to_dict()
    except OperationalError:
        raise
    except AnalysisError as err:
        return mark_failed(DeterministicSeries, series_id, str(err))
    except Exception as err:
        log.exception("analysis of deterministic series %s failed", series_id)
        return mark_failed(DeterministicSeries, series_id,
                            f"internal error: {type(err).__name__}: {err}")

    with transaction.atomic():
        series = DeterministicSeries.objects.select_for_update().get(pk=series_id)
        if series.status == Status.DONE:
            return series
        for cell, fit in zip(cells, fits, strict=True):
            cell.rms_error_deg = float(fit.rms_error_deg)
            cell.gain = float(fit.gain)
            cell.phase_lag_deg = float(fit.phase_lag_deg)
            cell.save(update_fields=["rms_error_deg", "gain", "phase_lag_deg"])
        series.table = {**table, "software": software_versions()}
        series.analysis_version = analysis.__version__
        series.status = Status.DONE
        series.finished_at = timezone.now()
        series.error = ""
        series.save(update_fields=["table", "analysis_version", "status", "finished_at",
                                   "error"])
    return series
