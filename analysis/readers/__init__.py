"""Readers of bench and device logs: one table of formats, each a module with the same stages.

:func:`read_log` returns a :class:`LogRecord` whose :class:`Channel` objects hold a time base
in seconds, the values in degrees (radians are converted on input), the absolute start time
when the log has one, and the file line of each sample. :func:`preview` describes a file for
the upload page; :func:`sniff_format` says which format :func:`read_log` would read.

Formats (:data:`FORMATS`, tried in order by their ``sniff``): ``"nmea"`` (NMEA 0183,
:mod:`.nmealog`) and ``"csv"`` (CSV/TSV, :mod:`.csvlog`, the fallback) for logs; the buoy
wave spectra and profile tables (:mod:`.tables`) for :mod:`analysis.profiles`. Each log
module has the stages *sniff* → *tokenise* → *validate* → *build channels* and a ``read``
taking a checked :class:`~analysis.readers._text.Source`; a new format is one module and
one line in :data:`FORMATS`.

Bad input raises :class:`analysis.errors.LogFormatError` naming the file, the 1-based line
and what was expected. In NMEA logs a line whose field cannot be used (empty, non-numeric,
out of range, flagged not valid, bad checksum, not NMEA at all) is recorded in
``LogRecord.rejected`` with its reason instead; only too many of them, or nothing usable
left, raise.

:meth:`LogRecord.to_npz` / :func:`read_npz` save and load a record's parsed channels.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import import_module
from pathlib import Path
from types import ModuleType

from analysis.errors import LogFormatError

from ._records import Channel, LogRecord, RejectedLine, _json_float, read_npz
from ._text import MAX_LINE_CHARS, error_dict, load

__all__ = [
    "ANGLE_UNITS",
    "FORMATS",
    "MAX_LINE_CHARS",
    "Channel",
    "LogFormat",
    "LogRecord",
    "RejectedLine",
    "preview",
    "read_log",
    "read_npz",
    "sniff_format",
]


@dataclass(frozen=True)
class LogFormat:
    """One entry of the table of log formats.

    Attributes
    ----------
    name : str
        The ``fmt`` value and ``LogRecord.fmt``.
    module : module
        Has ``sniff(src) -> bool``, ``read(src, **options) -> LogRecord`` and
        ``preview_rows(src, rows, ...) -> dict``.
    description : str
    """

    name: str
    module_name: str
    description: str

    @property
    def module(self) -> ModuleType:
        """The format's module, imported on first use (pandas only for CSV, pynmea2 only
        for rare NMEA sentences)."""
        return import_module(f"{__name__}.{self.module_name}")


#: The log formats, in the order they are sniffed (the last one is the fallback).
FORMATS: tuple[LogFormat, ...] = (
    LogFormat("nmea", "nmealog", "NMEA 0183 sentences, optionally after a logger timestamp"),
    LogFormat("csv", "csvlog", "CSV/TSV table with a header naming the columns"),
)
_BY_NAME = {f.name: f for f in FORMATS}
_CSV_OPTIONS = (
    "unit",
    "max_gap_s",
    "fs",
    "delimiter",
    "decimal",
    "time_col",
    "reference_col",
    "device_col",
)
_NMEA_OPTIONS = (
    "quantity",
    "max_gap_s",
    "max_bad_checksum_rate",
    "max_reject_rate",
    "fs",
    "sentence",
)


def read_log(
    path,
    *,
    fmt: str | None = None,
    unit: str | None = None,
    quantity: str | None = None,
    max_gap_s: float | None = None,
    max_bad_checksum_rate: float = 0.01,
    max_reject_rate: float = 0.5,
    fs: float | None = None,
    delimiter: str | None = None,
    decimal: str | None = None,
    time_col: str | None = None,
    reference_col: str | None = None,
    device_col: str | None = None,
    sentence: str | None = None,
    unit_csv_only: bool = False,
) -> LogRecord:
    """Read a bench or device log.

    Parameters
    ----------
    path : str or os.PathLike
        The file. UTF-8 (with or without BOM), UTF-16 (with or without BOM) or, failing
        that, Windows-1251 text. Compressed files, archives and binary files are refused by
        name (see :mod:`analysis.readers._text`).
    fmt : {"csv", "nmea"}, optional
        Format; sniffed from the content when None (NMEA if sentences ``$<talker><type>,`` or
        ``!<talker><type>,`` start lines, after an optional logger timestamp).
    unit : str, optional
        CSV: the unit of value columns whose header carries none (``deg``, ``rad``, ``mrad``,
        ``arcmin``, ``arcsec``; ``m``, ``deg/s``, ``deg/min``, ``1`` kept unconverted). Without
        it and without a header suffix, degrees are assumed and a note says so. NMEA sends
        degrees: any other value is refused.
    quantity : {"heading", "roll", "pitch", "heave", "rot", "course"}, optional
        NMEA: return only this channel and raise when it cannot be read. By default every
        channel found is returned.
    max_gap_s : float, optional
        Refuse a time step longer than this, s.
    max_bad_checksum_rate : float
        NMEA: refuse the file when more than this fraction of sentences have a wrong checksum.
    max_reject_rate : float
        NMEA: for a returned channel, the largest fraction of its sentences whose field may be
        unusable. Above it the file is refused when `quantity` was asked for; otherwise the
        channel is dropped and a note says why.
    fs : float, optional
        Sample rate, Hz, for a file without time: ``t = k / fs``. NMEA logs without logger
        timestamps use it to place the sentences that follow an RMC/ZDA fix at
        ``t_fix + j / fs``.
    delimiter : {",", ";", "\\t", " "}, optional
        CSV delimiter; sniffed from the header when None (tab, then ``;``, then ``,``, else
        whitespace). ``" "`` means runs of whitespace.
    decimal : {".", ","}, optional
        CSV decimal separator; ``","`` is sniffed when the delimiter is not a comma and data
        fields look like ``0,125``.
    time_col, reference_col, device_col : str, optional
        CSV: name the columns instead of detecting them by name (time: ``t``, ``time``,
        ``time_s``, ``timestamp``, ``t_s``...; reference: ``x``, ``ref``, ``reference``,
        ``bench``; device: ``y``, ``device``, ``dut``, ``output``).
    sentence : str, optional
        NMEA: read the channels from this sentence kind only (``"HDT"``, ``"PSXN,23"``,
        ``"XDR"``...) instead of the best one found (:data:`analysis.nmea.SOURCE_PRIORITY`).
    unit_csv_only : bool
        `unit` is meant for a CSV only (one option for both files of a CSV/NMEA pair): an
        NMEA log ignores it instead of refusing it. The file is still loaded once.

    Returns
    -------
    LogRecord

    Raises
    ------
    LogFormatError
        Not a text log (compressed, archive, image, PDF, NUL bytes), a line longer than
        100 000 characters, empty file, no header, missing column, unknown unit,
        non-numeric value, time not
        strictly increasing or duplicated, a gap longer than `max_gap_s`, too many bad
        checksums, no usable data. The message names the file and the 1-based line.

    Notes
    -----
    CSV time is seconds (header suffix ``_ms``/``_min`` scale it) or ISO-8601 timestamps
    (naive ones are UTC); with timestamps, ``t0`` is the first and ``t`` counts from it.

    NMEA time is the logger's prefix on each line (ISO-8601 with any number of decimals, or
    the OpenRVDAS day-of-year form ``19+085:10:05:54.447``). A log without prefixes is timed
    by its RMC and ZDA sentences: the *j*-th of the *n* samples of a channel between fix
    *k* (time :math:`T_k`) and the next fix gets :math:`T_k + j (T_{k+1} - T_k)/n` — the
    samples are taken as evenly spaced between fixes — or :math:`T_k + j/f_s` when `fs` is
    given; after the last fix the median fix interval is used. Samples before the first fix
    are rejected. Time fields inside other sentences (PASHR, GGA) are not used.
    """
    path = Path(path)
    src = load(path)
    fmt = fmt or _sniff(src)
    if unit_csv_only and fmt != "csv":
        unit = None
    opts = {
        "unit": unit,
        "quantity": quantity,
        "max_gap_s": max_gap_s,
        "max_bad_checksum_rate": max_bad_checksum_rate,
        "max_reject_rate": max_reject_rate,
        "fs": fs,
        "delimiter": delimiter,
        "decimal": decimal,
        "time_col": time_col,
        "reference_col": reference_col,
        "device_col": device_col,
        "sentence": sentence,
    }
    return _read(src, fmt, opts)


def _read(src, fmt: str, opts: dict, *, fast: bool = True) -> LogRecord:
    if fmt == "csv":
        csvlog = _BY_NAME["csv"].module
        return csvlog.read(src, fast=fast, **{k: opts.get(k) for k in _CSV_OPTIONS})
    if fmt == "nmea":
        unit = opts.get("unit")
        if unit is not None and unit != "deg":
            raise LogFormatError(
                src.path,
                None,
                f"unit={unit!r} given for an NMEA 0183 log",
                expected="no unit option: NMEA 0183 sends degrees",
            )
        kw = {k: opts[k] for k in _NMEA_OPTIONS if k in opts}
        return _BY_NAME["nmea"].module.read(src, fast=fast, **kw)
    raise LogFormatError(src.path, None, f"unknown format {fmt!r}", expected='"csv" or "nmea"')


def _sniff(src) -> str:
    for f in FORMATS[:-1]:  # the last one is the fallback: its module is not imported here
        if f.module.sniff(src):
            return f.name
    return FORMATS[-1].name


def preview(path, *, rows: int = 10, **kw) -> dict:
    """Describe a log for the upload page, without raising on bad content.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    rows : int
        How many first data rows (CSV) or lines (NMEA) to show.
    **kw
        Options of :func:`read_log`.

    Returns
    -------
    dict
        JSON-safe: ``format``, ``encoding``, ``delimiter`` (``"comma"``, ``"semicolon"``,
        ``"tab"``, ``"whitespace"``), ``decimal``, ``columns`` (list of ``{"name", "role",
        "unit"}``), ``rows`` (CSV: lists of field strings; NMEA: raw lines), ``header_line``,
        ``sentence_counts``, ``channels`` (unit, n, fs_hz, duration_s, t0, source),
        ``fs_hz`` (the rate of the first channel), ``n_lines``, ``n_rejected``,
        ``rejected_first``, ``notes`` and ``error`` (None, or ``{"message", "line",
        "expected", "text"}`` of the :class:`LogFormatError` that :func:`read_log` raised).
    """
    path = Path(path)
    out: dict = {
        "source": path.name,
        "format": None,
        "encoding": None,
        "delimiter": None,
        "decimal": None,
        "columns": [],
        "rows": [],
        "header_line": None,
        "sentence_counts": {},
        "channels": {},
        "fs_hz": None,
        "n_lines": 0,
        "n_rejected": 0,
        "rejected_first": [],
        "notes": [],
        "error": None,
    }
    try:
        src = load(path)
    except LogFormatError as exc:
        out["error"] = error_dict(exc)
        return out
    fmt = kw.pop("fmt", None) or _sniff(src)
    out.update(format=fmt, encoding=src.encoding, n_lines=src.n_lines)
    if fmt == "csv":
        try:
            csvlog = _BY_NAME["csv"].module
            out.update(csvlog.preview_rows(src, rows, kw.get("delimiter"), kw.get("decimal")))
        except LogFormatError as exc:
            out["error"] = error_dict(exc)
            return out
    else:
        out.update(_BY_NAME["nmea"].module.preview_rows(src, rows))
    try:
        record = _read(src, fmt, kw)
    except LogFormatError as exc:
        out["error"] = error_dict(exc)
        return out
    summary = record.summary()
    if fmt == "csv":
        out["columns"] = [
            {"name": n, "role": record.roles.get(n, "other"), "unit": record.units.get(n)}
            for n in record.columns
        ]
    else:
        out["columns"] = [
            {"name": name, "role": "other", "unit": ch.unit, "sentence": record.sources[name]}
            for name, ch in record.channels.items()
        ]
    out.update(
        channels=summary["channels"],
        sentence_counts=summary["sentence_counts"],
        n_rejected=summary["n_rejected"],
        rejected_first=summary["rejected_first"],
        notes=summary["notes"],
        timebase=record.timebase,
        n_bad_checksum=record.n_bad_checksum,
        n_missing_checksum=record.n_missing_checksum,
    )
    first = next(iter(record.channels.values()), None)
    out["fs_hz"] = _json_float(first.fs) if first is not None else None
    return out


def sniff_format(path) -> str:
    """``"nmea"`` or ``"csv"``: the format :func:`read_log` would read `path` as.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    str
        ``"nmea"`` when a line of the first 200 (comments and blanks skipped) is a sentence
        ``$<talker><type>,``/``!<talker><type>,`` after an optional logger timestamp,
        else ``"csv"``.

    Raises
    ------
    LogFormatError
        When the file is not a text log (see :func:`read_log`).
    """
    return _sniff(load(Path(path)))


def __getattr__(name: str):
    if name == "ANGLE_UNITS":
        return _BY_NAME["csv"].module.ANGLE_UNITS
    if name in ("csvlog", "nmealog", "tables"):
        return import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
