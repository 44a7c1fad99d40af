"""The records readers return: :class:`Channel`, :class:`RejectedLine`, :class:`LogRecord`.

:meth:`LogRecord.to_npz` and :func:`read_npz` keep a record's parsed channels in one ``.npz``
file (uncompressed numpy arrays plus a JSON header) so that a caller that has parsed a log once
can hand the channels on without parsing the text again.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from dataclasses import dataclass, field, fields
from datetime import datetime
from pathlib import Path

import numpy as np

from analysis.errors import LogFormatError

__all__ = ["Channel", "LogRecord", "RejectedLine", "read_npz"]

_DELIMITER_NAMES = {",": "comma", ";": "semicolon", "\t": "tab", None: "whitespace"}
_NPZ_VERSION = 1


@dataclass(frozen=True, eq=False)
class Channel:
    """One quantity sampled in time.

    Attributes
    ----------
    name : str
        ``"reference"``, ``"device"`` (CSV role columns), ``"heading"``, ``"roll"``,
        ``"pitch"``, ``"heave"``, ``"rot"``, ``"course"`` (NMEA), or a CSV column's name.
    t : ndarray of float64
        Time, s, strictly increasing. Relative to `t0` when `t0` is not None (then
        ``t[0] == 0``); otherwise as written in the file (or ``k / fs``).
    values : ndarray of float64
        Samples in `unit`; angles are always in degrees.
    unit : str
        ``"deg"`` for angles; ``"m"``, ``"deg/min"``, ``"deg/s"`` or ``"1"`` otherwise.
    t0 : datetime or None
        UTC instant of ``t == 0`` when the log carries absolute time.
    source : str
        The file name.
    lines : ndarray of int64 or None
        The 1-based physical line of the file each sample was read from (CSV and NMEA
        readers fill it), so a later stage can name the line of a gap or a jump; None for
        channels built from arrays.
    """

    name: str
    t: np.ndarray
    values: np.ndarray
    unit: str
    t0: datetime | None
    source: str
    lines: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def duration_s(self) -> float:
        """Time from the first to the last sample, s."""
        return float(self.t[-1] - self.t[0]) if self.t.size else 0.0

    @property
    def fs(self) -> float:
        """Mean sample rate ``(n - 1) / (t[-1] - t[0])``, Hz (nan for fewer than 2 samples)."""
        span = self.duration_s
        return (self.t.size - 1) / span if span > 0 else float("nan")


@dataclass(frozen=True)
class RejectedLine:
    """A line of a log that was not used, and why.

    Attributes
    ----------
    line : int
        1-based physical line number.
    text : str
        The line, stripped (cut to 200 characters).
    reason : str
        Why it was not used, with the offending value.
    kind : str
        A short category: ``"comment"``, ``"json"``, ``"ais"``, ``"not-nmea"``,
        ``"checksum"``, ``"field"``, ``"time"``.
    """

    line: int
    text: str
    reason: str
    kind: str = "field"


@dataclass(frozen=True, eq=False)
class LogRecord:
    """What a reader found in one log file.

    Attributes
    ----------
    source : str
        The file name.
    fmt : {"csv", "nmea"}
    channels : dict of str to Channel
    n_lines : int
        Physical lines in the file.
    n_used : int
        Lines that gave at least one sample to a returned channel.
    rejected : tuple of RejectedLine
        Every line refused, in file order (NMEA; a CSV reader raises instead).
    columns : tuple of str
        CSV: the header names. NMEA: the sentence keys found (``"HEHDT"``, ``"PSXN,23"``),
        in order of first appearance.
    path : str
        The full path read.
    timebase : str
        Where time came from: ``"column"`` (CSV time in s), ``"iso8601"`` (CSV timestamps or
        logger prefix), ``"doy"`` (day-of-year logger prefix), ``"rmc-zda"`` (fixes inside
        the log), ``"fs"`` (sample index over the `fs` option).
    sentence_counts : dict of str to int
        NMEA: sentences per key.
    n_bad_checksum, n_missing_checksum : int
        NMEA sentences with a wrong checksum (refused) and with none (accepted).
    sources : dict of str to str
        Channel name to what it was read from: a CSV column name or an NMEA sentence kind.
    roles : dict of str to str
        CSV column name to ``"time"``, ``"reference"``, ``"device"`` or ``"other"``.
    units : dict of str to str
        CSV column name to the unit as read from the file or option (before conversion).
    delimiter : str or None
        CSV delimiter (None = runs of whitespace).
    decimal : str or None
        CSV decimal separator, ``"."`` or ``","``.
    header_line : int or None
        CSV: line number of the header.
    encoding : str
        The text encoding the file was decoded with.
    notes : tuple of str
        Plain sentences on the choices made (assumed unit, chosen sentence, timing rule).
    """

    source: str
    fmt: str
    channels: dict[str, Channel]
    n_lines: int
    n_used: int
    rejected: tuple[RejectedLine, ...]
    columns: tuple[str, ...]
    path: str = ""
    timebase: str = ""
    sentence_counts: dict[str, int] = field(default_factory=dict)
    n_bad_checksum: int = 0
    n_missing_checksum: int = 0
    sources: dict[str, str] = field(default_factory=dict)
    roles: dict[str, str] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    delimiter: str | None = None
    decimal: str | None = None
    header_line: int | None = None
    encoding: str = "utf-8"
    notes: tuple[str, ...] = ()

    def to_npz(self, path) -> Path:
        """Save the parsed channels and every other field to `path` (``.npz``).

        Parameters
        ----------
        path : str or os.PathLike
            The file to write; ``.npz`` is not appended.

        Returns
        -------
        pathlib.Path
            `path`. :func:`read_npz` gives back an equal record: the same arrays bit for bit
            (``t``, ``values``, ``lines`` as float64/int64), ``t0`` to the microsecond, and the
            same scalar fields, rejected lines and notes.
        """
        path = Path(path)
        arrays: dict[str, np.ndarray] = {}
        meta: dict = {"version": _NPZ_VERSION, "channels": []}
        for k, (name, ch) in enumerate(self.channels.items()):
            arrays[f"t{k}"] = np.asarray(ch.t, dtype=np.float64)
            arrays[f"v{k}"] = np.asarray(ch.values, dtype=np.float64)
            if ch.lines is not None:
                arrays[f"l{k}"] = np.asarray(ch.lines, dtype=np.int64)
            meta["channels"].append(
                {
                    "key": name,
                    "name": ch.name,
                    "unit": ch.unit,
                    "t0": ch.t0.isoformat() if ch.t0 is not None else None,
                    "source": ch.source,
                }
            )
        for f in fields(self):
            if f.name == "channels":
                continue
            value = getattr(self, f.name)
            if f.name == "rejected":
                value = [[r.line, r.text, r.reason, r.kind] for r in value]
            elif isinstance(value, tuple):
                value = list(value)
            meta[f.name] = value
        arrays["meta"] = np.frombuffer(json.dumps(meta).encode("utf-8"), dtype=np.uint8)
        with path.open("wb") as fh:
            np.savez(fh, allow_pickle=True, **arrays)
        return path

    def summary(self) -> dict:
        """JSON-safe description: format, columns, channels with unit, n, fs, rejects.

        Returns
        -------
        dict
            Plain Python values only (str, int, float, None, lists, dicts).
        """
        channels = {}
        for name, ch in self.channels.items():
            channels[name] = {
                "unit": ch.unit,
                "n": len(ch),
                "fs_hz": _json_float(ch.fs),
                "duration_s": _json_float(ch.duration_s),
                "t0": ch.t0.isoformat() if ch.t0 is not None else None,
                "source": self.sources.get(name, ""),
            }
        kinds = Counter(r.kind for r in self.rejected)
        return {
            "source": self.source,
            "format": self.fmt,
            "timebase": self.timebase,
            "encoding": self.encoding,
            "columns": list(self.columns),
            "roles": dict(self.roles),
            "units": dict(self.units),
            "delimiter": _DELIMITER_NAMES.get(self.delimiter) if self.fmt == "csv" else None,
            "decimal": self.decimal,
            "channels": channels,
            "n_lines": self.n_lines,
            "n_used": self.n_used,
            "n_rejected": len(self.rejected),
            "rejected_by_kind": dict(kinds),
            "rejected_first": [
                {"line": r.line, "text": r.text, "reason": r.reason, "kind": r.kind}
                for r in self.rejected[:20]
            ],
            "sentence_counts": dict(self.sentence_counts),
            "n_bad_checksum": self.n_bad_checksum,
            "n_missing_checksum": self.n_missing_checksum,
            "notes": list(self.notes),
        }


def read_npz(path) -> LogRecord:
    """Load a :class:`LogRecord` written by :meth:`LogRecord.to_npz`.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    LogRecord

    Raises
    ------
    LogFormatError
        When the file is not such an ``.npz`` (or of another version).
    """
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(bytes(z["meta"]).decode("utf-8"))
            arrays = {k: z[k] for k in z.files if k != "meta"}
    except (OSError, ValueError, KeyError) as exc:
        raise LogFormatError(
            path, None, f"not a saved log record: {exc}", expected="a file of LogRecord.to_npz"
        ) from None
    if meta.get("version") != _NPZ_VERSION:
        raise LogFormatError(
            path,
            None,
            f"saved log record version {meta.get('version')!r}",
            expected=f"version {_NPZ_VERSION}",
        )
    channels = {}
    for k, c in enumerate(meta.pop("channels")):
        t0 = datetime.fromisoformat(c["t0"]) if c["t0"] is not None else None
        channels[c["key"]] = Channel(
            c["name"],
            arrays[f"t{k}"],
            arrays[f"v{k}"],
            c["unit"],
            t0,
            c["source"],
            arrays.get(f"l{k}"),
        )
    meta.pop("version")
    kw = {}
    for f in fields(LogRecord):
        if f.name == "channels" or f.name not in meta:
            continue
        value = meta[f.name]
        if f.name == "rejected":
            value = tuple(RejectedLine(*r) for r in value)
        elif f.name in ("columns", "notes"):
            value = tuple(value)
        kw[f.name] = value
    return LogRecord(channels=channels, **kw)


def _json_float(x: float) -> float | None:
    return float(x) if x is not None and math.isfinite(x) else None
