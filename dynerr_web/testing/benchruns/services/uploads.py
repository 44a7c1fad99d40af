"""Checks before anything is stored: log preview, binary refusal, idempotent replay, the pair."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from django.utils.translation import gettext as _
from django.utils.translation import pgettext

from analysis import readers
from analysis.environment import environment_from_channels
from analysis.errors import AnalysisError, LogFormatError
from analysis.options import COLUMN_OPTIONS, AnalysisOptions
from analysis.prepare import load_pair
from dynerr_web.core import idempotency
from dynerr_web.core.wording import log_format_text, unit_text
from dynerr_web.rawfiles import parsecache
from dynerr_web.rawfiles.services import (
    validate_role,
)
from dynerr_web.rawfiles.uploads import Spool, Spooled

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
        chosen = {k: v for k, v in (columns or {}).items() if k in COLUMN_OPTIONS and v}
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


def read_pair(
    log_path,
    bench_path,
    *,
    quantity: str,
    heading: bool,
    options: AnalysisOptions,
    environment: dict | None = None,
):
    """Read the log(s) and align them. Returns (pair, {file name: reader summary}).

    `log_path` and `bench_path` are paths, or :class:`analysis.readers.LogRecord` already
    read (the parsed cache, :mod:`.parsecache`). `options` gives the reader's options
    (:meth:`~analysis.options.AnalysisOptions.read_kwargs`, the column choices for the first
    log only) and the pair's (:meth:`~analysis.options.AnalysisOptions.pair_kwargs`).
    ``environment``, a dict, receives the environmental columns found in the logs
    (:func:`analysis.environment.environment_from_channels`; the bench log's first).
    """
    pair, summaries, _records = read_pair_records(
        log_path,
        bench_path,
        quantity=quantity,
        heading=heading,
        options=options,
        environment=environment,
    )
    return pair, summaries


def read_pair_records(
    log,
    bench,
    *,
    quantity: str,
    heading: bool,
    options: AnalysisOptions,
    environment: dict | None = None,
):
    """:func:`read_pair` that also returns the records read, ``(log_rec, bench_rec)``."""
    read_kw = {k: v for k, v in parsecache.read_options(options).items() if v is not None}
    log_rec = log if isinstance(log, readers.LogRecord) else readers.read_log(log, **read_kw)
    bench_rec = bench
    if bench is not None and not isinstance(bench, readers.LogRecord):
        bench_kw = parsecache.read_options(options, columns=False)
        bench_rec = readers.read_log(bench, **{k: v for k, v in bench_kw.items() if v is not None})
    kw: dict[str, Any] = {"quantity": quantity, "heading": heading, **options.pair_kwargs()}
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
