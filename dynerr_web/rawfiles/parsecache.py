"""The parsed-log cache: one read per upload.

The request reads each uploaded log once to check it (``benchruns.services.read_pair``); what it
parsed is kept next to the raw file as the :class:`analysis.readers.LogRecord` in ``.npz``
(:meth:`~analysis.readers.LogRecord.to_npz`), named by the raw file's SHA-256 and by a digest
of what produced it (the reader options and the analysis version), and described in the raw
file's ``summary["parsed"]``::

    {"name": "raw/ab/ab12…/parsed-<key>.npz", "sha256": "<of the .npz>", "key": "<key>",
     "raw_sha256": "ab12…", "options": {"max_gap_s": null}, "analysis_version": "0.1.0"}

The worker loads that record instead of parsing the log again (:func:`parsed_record`,
:func:`load_record`). A cache
that is missing, was made with other options or another analysis version, or no longer hashes
to its recorded SHA-256 is not used: the worker then parses the raw bytes, which are the only
source of truth (the result, and its ``content_sha256``, is the same either way).
"""

from __future__ import annotations

import dataclasses
import hashlib
import logging
import tempfile
from collections.abc import Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from django.core.files.storage import default_storage

import analysis
from analysis import readers
from analysis.errors import LogFormatError
from analysis.options import AnalysisOptions
from dynerr_web.core.audit import audit_event
from dynerr_web.core.canonical import sha256_of

from .local import raw_file_local_path, raw_file_shown_path
from .storage import save_exact

__all__ = ["cache_key", "load_record", "parsed_record", "read_options", "save_record"]

log = logging.getLogger(__name__)

_CHUNK = 1024 * 1024


def read_options(
    params: AnalysisOptions | Mapping[str, Any] | None, *, columns: bool = True
) -> dict:
    """The options of :func:`analysis.readers.read_log` a run's parameters imply, as the cache
    key holds them (``max_gap_s`` always, a float or None).

    `params` is the run's :class:`~analysis.options.AnalysisOptions`, or its stored ``params``
    (read through it: :class:`~analysis.errors.OptionError` for a refused option).
    `columns`: include the column choices (``time_col``, ``reference_col``, ``device_col``,
    only those given, :data:`~analysis.options.COLUMN_OPTIONS`); they name the columns of the
    run's first log, so its bench log (``columns=False``) is read by its column names.
    """
    if not isinstance(params, AnalysisOptions):
        params = AnalysisOptions.from_params(params)
    kw = params.read_kwargs(columns=columns)
    gap = kw.pop("max_gap_s", None)
    return {"max_gap_s": None if gap is None else float(gap), **kw}


def cache_key(raw_sha256: str, options: dict) -> str:
    """Digest of what a cached record depends on: the raw bytes (by their SHA-256), the reader
    options and the analysis version (a new reader may parse the same bytes differently)."""
    return sha256_of(
        {"raw_sha256": raw_sha256, "options": options, "analysis_version": analysis.__version__}
    )[:32]


def _storage_name(raw_sha256: str, key: str) -> str:
    # next to the raw file (see models.raw_file_path)
    return f"raw/{raw_sha256[:2]}/{raw_sha256}/parsed-{key}.npz"


def save_record(record, *, raw_sha256: str, options: dict, created: list[str]) -> dict:
    """Store `record` as the parsed cache of the raw file `raw_sha256`; return the entry for
    the raw file's ``summary["parsed"]``. The stored name is appended to `created` (so
    :func:`~.services.stored_files_guard` removes it with the rows when they do not commit)."""
    key = cache_key(raw_sha256, options)
    # The cache holds what the bytes say, not where this request spooled them: two uploads of
    # one log (same bytes, other names or temporary paths) must write the same .npz, or the
    # second finds the first's file "written concurrently with other bytes". The reader's
    # path and file name are put back on load (load_record).
    neutral = _renamed(record, path="", source="")
    with tempfile.TemporaryDirectory(prefix="dynerr-parsed-") as tmp:
        path = neutral.to_npz(Path(tmp) / "record.npz")
        digest = _sha256_of(path.open("rb"))
        name = _storage_name(raw_sha256, key)
        # under exactly its name, all or nothing: no truncated .npz on a full disk
        with path.open("rb") as fh:
            save_exact(name, fh, sha256=digest, created=created)
    return {
        "name": name,
        "sha256": digest,
        "key": key,
        "raw_sha256": raw_sha256,
        "options": options,
        "analysis_version": analysis.__version__,
    }


def load_record(raw, *, options: dict, path: str):
    """The record the request parsed from `raw`, or None when it cannot be trusted.

    Parameters
    ----------
    raw : RawFile
    options : dict
        The reader options the caller would parse with (:func:`read_options`).
    path : str
        The path messages should name (the raw file's local path or its name): the cached
        record's own path is the request's temporary one.

    Returns
    -------
    LogRecord or None
        None (with the reason logged) when there is no cache, it was made for other options
        or another analysis version, or its bytes do not hash to the recorded SHA-256.
    """
    entry = (raw.summary or {}).get("parsed")
    if not isinstance(entry, dict) or not entry.get("name"):
        return None
    key = cache_key(raw.sha256, options)
    if entry.get("key") != key or entry.get("raw_sha256") != raw.sha256:
        log.info("parsed cache of raw file %s is stale (options or version): re-parsing", raw.pk)
        return None
    try:
        with (
            default_storage.open(entry["name"], "rb") as fh,
            tempfile.TemporaryDirectory(prefix="dynerr-parsed-") as tmp,
        ):
            local = Path(tmp) / "record.npz"
            h = hashlib.sha256()
            with local.open("wb") as out:
                for chunk in iter(lambda: fh.read(_CHUNK), b""):
                    h.update(chunk)
                    out.write(chunk)
            if h.hexdigest() != entry.get("sha256"):
                log.warning("parsed cache of raw file %s fails its hash: re-parsing", raw.pk)
                _audit_rejected(
                    raw, entry, code=PARSE_CACHE_HASH_MISMATCH, actual=h.hexdigest(), text=""
                )
                return None
            record = readers.read_npz(local)
    except (OSError, LogFormatError) as exc:
        log.warning("parsed cache of raw file %s unusable (%s): re-parsing", raw.pk, exc)
        _audit_rejected(raw, entry, code=PARSE_CACHE_UNUSABLE, actual="", text=str(exc))
        return None
    return _renamed(record, path=str(path), source=Path(str(path)).name)


def _renamed(record, *, path: str, source: str):
    """`record` as read from `path` (file name `source`): the record's and its channels'
    file name replaced where they named the file read (a channel's source is that name)."""
    channels = {
        key: dataclasses.replace(ch, source=source) if ch.source == record.source else ch
        for key, ch in record.channels.items()
    }
    return dataclasses.replace(record, path=path, source=source, channels=channels)


#: A cache whose bytes do not hash to the SHA-256 recorded for it (swapped or corrupted).
PARSE_CACHE_HASH_MISMATCH = "parse_cache_hash_mismatch"
#: A cache that is missing from storage or cannot be read as a record.
PARSE_CACHE_UNUSABLE = "parse_cache_unusable"


def _audit_rejected(raw, entry: dict, *, code: str, actual: str, text: str) -> None:
    """A cache the worker refused is an audit event of its raw file (``parse_cache_rejected``,
    with the code), not only a log line: a swapped cache is a change of stored data. The
    worker then parses the raw bytes, so the result is unaffected."""
    try:
        audit_event(
            raw,
            "parse_cache_rejected",
            code=code,
            name=entry.get("name", ""),
            expected=entry.get("sha256", ""),
            actual=actual,
            text=text,
        )
    except Exception:  # the analysis goes on from the raw bytes; the log line stays
        log.exception("could not audit the rejected parse cache of raw file %s", raw.pk)


@contextmanager
def parsed_record(
    raw,
    *,
    params: AnalysisOptions | Mapping[str, Any],
    name: str | None = None,
    columns: bool = True,
):
    """The worker's record of `raw` (a :class:`~.models.RawFile`, or None): the request's
    parsed cache when it can be trusted (:func:`load_record`), else `raw`'s bytes parsed
    again. None for no file. `name` is the name the run or trial gave the file (its link):
    the record's path, and so every message and summary, names it. `columns`: see
    :func:`read_options`."""
    if raw is None:
        yield None
        return
    options = read_options(params, columns=columns)
    record = load_record(raw, options=options, path=raw_file_shown_path(raw, name=name))
    if record is not None:
        yield record
        return
    read_kw = {k: v for k, v in options.items() if v is not None}
    with raw_file_local_path(raw, name=name) as path:
        yield readers.read_log(path, **read_kw)


def _sha256_of(fh) -> str:
    h = hashlib.sha256()
    with fh:
        for chunk in iter(lambda: fh.read(_CHUNK), b""):
            h.update(chunk)
    return h.hexdigest()
