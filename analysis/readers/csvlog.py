"""CSV/TSV logs: a header naming the columns, then one row per sample.

Stages: :func:`sniff` (the fallback format: anything that is not NMEA), :func:`tokenise`
(pandas' C tokeniser with explicit dtypes over the whole file — the fast path — or, when the
fast path meets anything it cannot vouch for, the line-by-line ``csv`` module path that names
the first offending line), validation (field counts, finite numbers, strictly increasing
time: vectorised on the fast path) and :func:`_build` (roles, units, time base, channels),
shared by both paths so that a file gives the same record whichever path read it.

The fast path never decides an error: on any doubt (a quote in the data, a field count other
than the header's, a non-numeric or non-finite value, line breaks other than LF/CRLF, too
many comment lines to sniff the decimal separator) it hands the file to the slow path, whose
messages (file, line, column, what was expected) are the reference.
"""

from __future__ import annotations

import csv
import io
import math
import re
from dataclasses import dataclass

import numpy as np
import pandas as pd

from analysis.errors import LogFormatError

from ._records import Channel, LogRecord
from ._text import Source, check_time

__all__ = ["ANGLE_UNITS", "preview_rows", "read", "sniff", "tokenise"]

NAME = "csv"

#: Angle units a reader accepts and the factor that converts each to degrees.
ANGLE_UNITS: dict[str, float] = {
    "deg": 1.0,
    "degree": 1.0,
    "degrees": 1.0,
    "rad": 180.0 / math.pi,
    "mrad": 0.18 / math.pi,
    "arcmin": 1.0 / 60.0,
    "arcsec": 1.0 / 3600.0,
}
# Non-angular units kept as they are (rates, heave, dimensionless counts).
_OTHER_UNITS = {"deg/s": "deg/s", "dps": "deg/s", "deg/min": "deg/min", "m": "m", "1": "1"}
_TIME_UNITS = {"s": 1.0, "sec": 1.0, "ms": 1e-3, "min": 60.0}

_TIME_NAMES = {
    "t",
    "time",
    "timestamp",
    "datetime",
    "date_time",
    "utc",
    "time_utc",
    "sec",
    "seconds",
    "elapsed",
    # Russian (as a Russian Excel export or a bench program writes them)
    "время",
    "время_utc",
    "метка_времени",
    "дата_время",
    "дата_и_время",
    "секунды",
}
_REF_NAMES = {
    "x",
    "ref",
    "reference",
    "bench",
    "x_ref",
    "stand",
    "эталон",
    "эталонный",
    "эталонное",
    "эталонная",
    "опорный",
    "опорное",
    "опора",
    "стенд",
}
_DEV_NAMES = {
    "y",
    "device",
    "dut",
    "output",
    "y_dev",
    "measured",
    "прибор",
    "устройство",
    "датчик",
    "изделие",
    "испытуемый",
    "измеренный",
    "измеренное",
}
_ROLE_NAMES = _TIME_NAMES | _REF_NAMES | _DEV_NAMES
#: Russian spellings of the units above → the English key of ANGLE_UNITS/_TIME_UNITS/_OTHER_UNITS.
_RU_UNITS = {
    "с": "s",
    "сек": "s",
    "мс": "ms",
    "мин": "min",
    "град": "deg",
    "градус": "deg",
    "градусы": "deg",
    "градусов": "deg",
    "°": "deg",
    "рад": "rad",
    "мрад": "mrad",
    "угл_мин": "arcmin",
    "угл.мин": "arcmin",
    "угл._мин": "arcmin",
    "′": "arcmin",
    "угл_сек": "arcsec",
    "угл.сек": "arcsec",
    "угл._сек": "arcsec",
    "″": "arcsec",
    "град/с": "deg/s",
    "°/с": "deg/s",
    "град/мин": "deg/min",
    "м": "m",
}


def _key(name: str) -> str:
    """A column name or unit as it is compared: lower case, ё → е, blanks/hyphens → ``_``."""
    return re.sub(r"[\s\-]+", "_", name.strip().lower().replace("ё", "е"))


def _canon_unit(unit: str) -> str | None:
    """The English unit key of `unit` (``"рад"`` → ``"rad"``), None when it is not a unit."""
    u = _key(unit)
    u = _RU_UNITS.get(u, u)
    if u in ANGLE_UNITS or u in _TIME_UNITS or u in _OTHER_UNITS:
        return u
    return None


def _is_role_name(base: str, name: str, accepted: set[str]) -> bool:
    return _key(base) in accepted or _key(name) in accepted


_BRACKET_RE = re.compile(r"(.*?)\s*[\[(]\s*([^\])]*?)\s*[\])]")
_COMMA_UNIT_RE = re.compile(r"(.*?\S)\s*,\s*(\S.*)")  # "Время, с" (a ';'-separated file)
_DECIMAL_COMMA_RE = re.compile(r"[+-]?\d*,\d+(?:[eE][+-]?\d+)?")
_DELIMITER_NAMES = {",": "comma", ";": "semicolon", "\t": "tab", None: "whitespace"}


@dataclass
class _CsvLayout:
    header_line: int
    delimiter: str | None
    decimal: str
    header: list[str]
    rows: list[tuple[int, list[str]]]


def _split_row(path, no: int, text: str, delimiter: str | None) -> list[str]:
    if delimiter is None:
        return text.split()
    try:
        return next(csv.reader([text], delimiter=delimiter))
    except csv.Error as exc:  # e.g. a field longer than csv.field_size_limit()
        raise LogFormatError(
            path,
            no,
            f"the line cannot be split into fields: {exc}",
            expected=f"{_DELIMITER_NAMES[delimiter]}-separated fields",
        ) from None


def _csv_layout(path, lines, delimiter, decimal, *, head: bool = False) -> _CsvLayout:
    """Header, delimiter, decimal and the split rows of `lines` (the file's first lines).

    With ``head=True`` `lines` may be only the beginning of the file (the fast path reads
    the header and sniffs the decimal separator from it); the rows are those of `lines`.
    """
    body = [
        (i, ln) for i, ln in enumerate(lines, 1) if ln.strip() and not ln.lstrip().startswith("#")
    ]
    if not body and head and len(lines) >= _HEAD_LINES:
        raise _SlowPath("no header in the head")
    if not body:
        raise LogFormatError(path, None, "no header line", expected="a header naming the columns")
    header_line, header_text = body[0]
    delimiter = _layout_delimiter(path, delimiter, header_text)
    split = _split_row(path, header_line, header_text, delimiter)
    header = [h.strip().strip('"').strip() for h in split]
    header = [h or f"column {k + 1}" for k, h in enumerate(header)]
    if all(_looks_numeric(h) for h in header):
        raise LogFormatError(
            path,
            header_line,
            f"the first line holds numbers ({header_text.strip()[:40]!r}), not column names",
            expected="a header line naming the columns, e.g. t,x,y",
            code="header_is_numbers",
        )
    rows = _layout_rows(path, body[1:], header, header_line, delimiter)
    if not rows and head and len(lines) >= _HEAD_LINES:
        raise _SlowPath("no data row in the head")
    if not rows:
        raise LogFormatError(
            path,
            header_line + 1,
            "no data rows after the header",
            expected="at least one data row",
            code="no_data_rows",
        )
    if decimal is None:
        if head and len(rows) < _SNIFF_ROWS and len(lines) >= _HEAD_LINES:
            raise _SlowPath("too few data rows in the head to sniff the decimal separator")
        decimal = _sniff_decimal(delimiter, rows)
    elif decimal not in (".", ","):
        raise LogFormatError(path, None, f"decimal={decimal!r} option", expected="'.' or ','")
    return _CsvLayout(header_line, delimiter, decimal, header, rows)


def _layout_delimiter(path, delimiter, header_text: str) -> str | None:
    """The delimiter option resolved (None: whitespace), sniffed from the header if not given."""
    if delimiter in (" ", "whitespace"):
        return None
    if delimiter is None:
        for cand in ("\t", ";", ","):
            if cand in header_text:
                return cand
        return None
    if delimiter not in ("\t", ";", ","):
        raise LogFormatError(
            path, None, f"delimiter={delimiter!r} option", expected="',', ';', tab or ' '"
        )
    return delimiter


def _layout_rows(path, body, header, header_line: int, delimiter) -> list:
    """The data lines ``(no, text)`` split into as many fields as the header has."""
    rows = []
    for no, text in body:
        fields = [f.strip() for f in _split_row(path, no, text, delimiter)]
        while len(fields) > len(header) and fields[-1] == "":
            fields.pop()  # Excel writes trailing delimiters
        if len(fields) != len(header):
            raise LogFormatError(
                path,
                no,
                f"{len(fields)} fields",
                expected=f"{len(header)} fields as in the header on line {header_line} "
                f"({_DELIMITER_NAMES[delimiter]}-separated)",
                code="field_count",
                params={"fields": len(fields), "expected": len(header), "header_line": header_line},
            )
        rows.append((no, fields))
    return rows


def _sniff_decimal(delimiter, rows) -> str:
    """``","`` when a field of the first rows is a decimal-comma number (not in a CSV)."""
    if delimiter != ",":
        for _, fields in rows[:_SNIFF_ROWS]:
            if any(_DECIMAL_COMMA_RE.fullmatch(f) for f in fields):
                return ","
    return "."


def _looks_numeric(text: str) -> bool:
    try:
        float(text.replace(",", "."))
    except ValueError:
        return False
    return True


def _split_unit(path, line: int, name: str) -> tuple[str, str | None]:
    """Split ``"x_deg"``, ``"x [rad]"``, ``"time (s)"``, ``"Время, с"`` into name and unit.

    The unit comes back as its English key (``"град"`` → ``"deg"``, ``"С"`` → ``"s"``).
    """
    m = _BRACKET_RE.fullmatch(name)
    if m:
        base, unit = m.group(1).strip(), m.group(2).strip()
        return base, _check_unit_known(path, line, name, unit)
    m = _COMMA_UNIT_RE.fullmatch(name)
    if m:
        base, unit = m.group(1).strip(), m.group(2).strip()
        canon = _canon_unit(unit)
        if canon is not None:
            return base, canon
        if _key(base) in _ROLE_NAMES:
            _check_unit_known(path, line, name, unit)
    if "_" in name:
        base, suffix = name.rsplit("_", 1)
        canon = _canon_unit(suffix)
        if canon is not None:
            return base, canon
        if _key(base) in _ROLE_NAMES and _key(name) not in _ROLE_NAMES:
            _check_unit_known(path, line, name, suffix)
    return name, None


def _check_unit_known(path, line, name, unit) -> str:
    """`unit`'s English key; a :class:`LogFormatError` naming the column when it is unknown."""
    canon = _canon_unit(unit)
    if canon is None:
        raise LogFormatError(
            path,
            line,
            f"column {name!r}: unknown unit {unit!r}",
            expected="one of "
            + ", ".join(["deg", "rad", "mrad", "arcmin", "arcsec"])
            + " (angles), s, ms, min (time), "
            + ", ".join(_OTHER_UNITS)
            + " (or in Russian: град, рад, мрад, с, мс, мин)",
        )
    return canon


def _to_float(strings, decimal: str) -> np.ndarray:
    if isinstance(strings, np.ndarray) and strings.dtype.kind == "f":
        values = strings.astype(np.float64, copy=True)
        values[~np.isfinite(values)] = np.nan
        return values
    s = pd.Series(strings, dtype=object)
    if decimal == ",":
        s = s.str.replace(",", ".", regex=False)
    values = pd.to_numeric(s, errors="coerce").to_numpy(dtype=float)
    values[~np.isfinite(values)] = np.nan
    return values


def _build(
    src: Source,
    table: _Table,
    *,
    unit,
    max_gap_s,
    fs,
    time_col,
    reference_col,
    device_col,
) -> LogRecord:
    """Stage 4: roles, units, time base and channels from a validated table."""
    path = src.path
    layout = table.layout
    hl = layout.header_line
    notes: list[str] = []
    if unit is not None and unit.lower() not in ANGLE_UNITS and unit.lower() not in _OTHER_UNITS:
        raise LogFormatError(
            path,
            None,
            f"unknown unit {unit!r} (unit= option)",
            expected="one of deg, rad, mrad, arcmin, arcsec, " + ", ".join(_OTHER_UNITS),
        )
    bases, col_units = [], []
    for name in layout.header:
        base, u = _split_unit(path, hl, name)
        bases.append(base)
        col_units.append(u)
    explicit = {"time": time_col, "reference": reference_col, "device": device_col}
    roles = _column_roles(path, layout, bases, explicit)
    line_of = table.lines
    columns = table.columns
    n = int(line_of.size)
    t, t0, timebase = _build_time(path, layout, roles, col_units, line_of, columns, fs, notes)
    check_time(
        path,
        t,
        line_of,
        max_gap_s,
        f"column {layout.header[roles.index('time')]!r}" if "time" in roles else "time",
    )
    channels, sources, units_read = _build_channels(
        path, layout, roles, bases, col_units, columns, line_of, (t, t0, timebase), unit, notes
    )
    if not channels:
        raise LogFormatError(
            path,
            hl,
            "no numeric value column",
            expected="a reference and/or device column",
            code="no_value_column",
        )
    return LogRecord(
        source=path.name,
        fmt="csv",
        channels=channels,
        n_lines=src.n_lines,
        n_used=n,
        rejected=(),
        columns=tuple(layout.header),
        path=str(path),
        timebase=timebase,
        sources=sources,
        roles=dict(zip(layout.header, roles, strict=True)),
        units=units_read,
        delimiter=layout.delimiter,
        decimal=layout.decimal,
        header_line=hl,
        encoding=src.encoding,
        notes=tuple(notes),
    )


def _column_roles(path, layout: _CsvLayout, bases, explicit: dict) -> list[str]:
    """Each column's role: named by the ``*_col=`` options, else recognised by its name."""
    hl = layout.header_line
    roles = ["other"] * len(layout.header)
    for role, wanted in explicit.items():
        if wanted is None:
            continue
        k = _find_column(path, hl, layout.header, bases, wanted)
        roles[k] = role
    names = {"time": _TIME_NAMES, "reference": _REF_NAMES, "device": _DEV_NAMES}
    for role, accepted in names.items():
        if explicit[role] is not None:
            continue
        hits = [
            k
            for k, b in enumerate(bases)
            if roles[k] == "other" and _is_role_name(b, layout.header[k], accepted)
        ]
        if len(hits) > 1:
            raise LogFormatError(
                path,
                hl,
                f"{len(hits)} {role} columns: " + ", ".join(repr(layout.header[k]) for k in hits),
                expected=f"one {role} column, or name it with {role}_col=",
                code="ambiguous_column",
                params={"role": role, "columns": [layout.header[k] for k in hits]},
            )
        if hits:
            roles[hits[0]] = role
    return roles


def _build_time(path, layout: _CsvLayout, roles, col_units, line_of, columns, fs, notes):
    """The time base ``(t, t0, timebase)``: the time column, or ``k / fs``."""
    if "time" in roles:
        k = roles.index("time")
        t, t0, timebase = _csv_time(path, layout, k, col_units[k], line_of, columns[k])
        if fs is not None:
            notes.append(f"fs={fs:g} Hz ignored: the file has a time column {layout.header[k]!r}")
        return t, t0, timebase
    if fs is not None:
        if not fs > 0:
            raise LogFormatError(path, None, f"fs={fs!r}", expected="a sample rate > 0 Hz")
        notes.append(f"no time column: t = k / fs with fs = {fs:g} Hz")
        return np.arange(int(line_of.size)) / float(fs), None, "fs"
    raise LogFormatError(
        path,
        layout.header_line,
        "missing column: no time column among " + ", ".join(repr(h) for h in layout.header),
        expected="a column named t, time, time_s, t_s, timestamp or время (Время, с), time_col=, "
        "or the fs= option for a file without time",
        code="no_time_column",
        params={"columns": list(layout.header)},
    )


def _build_channels(
    path, layout: _CsvLayout, roles, bases, col_units, columns, line_of, time, unit, notes
):
    """The value columns as channels; a non-numeric other column is skipped (`roles` says so).

    Returns ``(channels, sources, units_read)``.
    """
    t, t0, timebase = time
    channels: dict[str, Channel] = {}
    sources: dict[str, str] = {}
    units_read: dict[str, str] = {}
    for k, name in enumerate(layout.header):
        role = roles[k]
        if role == "time":
            units_read[name] = col_units[k] or ("iso8601" if timebase == "iso8601" else "s")
            continue
        values = _to_float(columns[k], layout.decimal)
        bad = np.flatnonzero(np.isnan(values))
        if bad.size:
            _not_a_number(path, layout, name, role, columns[k], line_of, int(bad[0]), notes)
            roles[k] = "skipped"
            continue
        u = _column_unit(path, layout.header_line, name, col_units[k], unit, notes)
        units_read[name] = u
        if u in ANGLE_UNITS:
            values, out_unit = values * ANGLE_UNITS[u], "deg"
        else:
            out_unit = _OTHER_UNITS[u]
        ch_name = role if role in ("reference", "device") else bases[k]
        if ch_name in channels:
            ch_name = name
        channels[ch_name] = Channel(ch_name, t, values, out_unit, t0, path.name, line_of)
        sources[ch_name] = name
    return channels, sources, units_read


def _not_a_number(path, layout: _CsvLayout, name, role, column, line_of, i: int, notes) -> None:
    """Row `i` of a column is not a number: refuse a reference/device, note a skipped other."""
    raw = column[i]
    if role in ("reference", "device"):
        raise LogFormatError(
            path,
            int(line_of[i]),
            f"column {name!r}: {'empty value' if raw == '' else repr(raw)} is not a number",
            expected=f"a finite number with decimal {layout.decimal!r}",
            code="not_a_number",
            params={"column": name, "value": raw, "decimal": layout.decimal},
        )
    notes.append(f"column {name!r} skipped: line {int(line_of[i])} holds {raw!r}, not a number")


def _column_unit(path, hl: int, name, u, unit, notes) -> str:
    """A value column's unit: its header's, else the unit= option, else degrees."""
    if u is None:
        u = unit.lower() if unit is not None else "deg"
        if unit is None:
            notes.append(f"column {name!r} has no unit: degrees assumed")
    elif unit is not None and u != unit.lower():
        notes.append(f"column {name!r}: header unit {u!r} used, not unit={unit!r}")
    if u in _TIME_UNITS:
        raise LogFormatError(
            path,
            hl,
            f"column {name!r} has the time unit {u!r} but is not the time column",
            expected="an angle unit (deg, rad...) or time_col=",
        )
    return u


def _find_column(path, hl, header, bases, wanted: str) -> int:
    if wanted in header:
        return header.index(wanted)
    for k, (h, b) in enumerate(zip(header, bases, strict=True)):
        if wanted.lower() in (h.lower(), b.lower()):
            return k
    raise LogFormatError(
        path,
        hl,
        f"missing column: no column named {wanted!r}",
        expected="one of " + ", ".join(repr(h) for h in header),
        code="unknown_column",
        params={"column": wanted, "columns": list(header)},
    )


def _csv_time(path, layout, k, unit, line_of, strings):
    """Time column → (t in s, t0, timebase). Numbers are seconds; otherwise ISO-8601."""
    name = layout.header[k]
    if isinstance(strings, np.ndarray) and strings.dtype.kind == "f":
        numeric = strings[:1]  # the fast path read the column as numbers
    else:
        numeric = _to_float([strings[0]], layout.decimal)
    if not np.isnan(numeric[0]):
        t = _to_float(strings, layout.decimal)
        bad = np.flatnonzero(np.isnan(t))
        if bad.size:
            i = int(bad[0])
            raise LogFormatError(
                path,
                int(line_of[i]),
                f"time column {name!r}: {strings[i]!r} is not a number",
                expected="time in seconds, as on the first data row",
                code="time_not_a_number",
                params={"column": name, "value": strings[i]},
            )
        if unit is not None and unit not in _TIME_UNITS:
            raise LogFormatError(
                path,
                layout.header_line,
                f"time column {name!r} has the unit {unit!r}",
                expected="s, ms or min",
            )
        return t * _TIME_UNITS.get(unit or "s", 1.0), None, "column"
    stamps = pd.to_datetime(
        pd.Series(strings, dtype=object), format="ISO8601", utc=True, errors="coerce"
    )
    bad = np.flatnonzero(stamps.isna().to_numpy())
    if bad.size:
        i = int(bad[0])
        raise LogFormatError(
            path,
            int(line_of[i]),
            f"time column {name!r}: {strings[i]!r} is neither seconds nor an ISO-8601 timestamp",
            expected="seconds (e.g. 0.125) or ISO-8601 (e.g. 2024-05-01T10:00:00.125Z)",
            code="time_not_a_number",
            params={"column": name, "value": str(strings[i])},
        )
    ns = stamps.to_numpy(dtype="datetime64[ns]").astype("int64")
    t = (ns - ns[0]) / 1e9
    return t, stamps.iloc[0].to_pydatetime(), "iso8601"


# --- stages ------------------------------------------------------------------------------

_HEAD_LINES = 1000  # lines the fast path reads in Python for the header and the decimal
_SNIFF_ROWS = 200  # data rows that decide a decimal comma
_MAX_EXTRA_FIELDS = 3  # trailing (empty) fields the fast path accepts beyond the header's


class _SlowPath(Exception):
    """Internal: the fast path cannot vouch for this file; read it line by line."""


@dataclass
class _Table:
    """A tokenised, validated table: the layout, the line of each row, one array per column.

    A column is float64 (fast path, all finite) or a sequence of stripped field strings.
    """

    layout: _CsvLayout
    lines: np.ndarray
    columns: list


def sniff(src: Source) -> bool:
    """CSV is the fallback: every text file that is not another format is read as CSV."""
    return True


def read(src: Source, **opts) -> LogRecord:
    """Read a CSV/TSV log (see :func:`analysis.readers.read_log` for the options)."""
    delimiter, decimal = opts.pop("delimiter", None), opts.pop("decimal", None)
    table = tokenise(src, delimiter, decimal, fast=opts.pop("fast", True))
    return _build(src, table, **opts)


def tokenise(src: Source, delimiter=None, decimal=None, *, fast: bool = True) -> _Table:
    """Stages 2–3: split the file into validated columns (fast path, else line by line)."""
    if fast:
        try:
            return _tokenise_fast(src, delimiter, decimal)
        except _SlowPath:
            pass
    layout = _csv_layout(src.path, src.lines, delimiter, decimal)
    line_of = np.array([no for no, _ in layout.rows], dtype=np.int64)
    columns = [list(c) for c in zip(*(fields for _, fields in layout.rows), strict=True)]
    return _Table(layout, line_of, columns)


def preview_rows(src: Source, rows: int, delimiter=None, decimal=None) -> dict:
    """Header, delimiter and the first `rows` data rows, from the head of the file only."""
    head = src.head_lines(max(_HEAD_LINES, rows + 1))
    try:
        layout = _csv_layout(src.path, head, delimiter, decimal, head=True)
    except _SlowPath:
        layout = _csv_layout(src.path, src.lines, delimiter, decimal)
    return {
        "delimiter": _DELIMITER_NAMES.get(layout.delimiter),
        "decimal": layout.decimal,
        "header_line": layout.header_line,
        "rows": [r for _, r in layout.rows[:rows]],
        "columns": [{"name": n, "role": None, "unit": None} for n in layout.header],
    }


def _tokenise_fast(src: Source, delimiter, decimal) -> _Table:
    """pandas' C tokeniser over the whole file; raise :class:`_SlowPath` on any doubt."""
    if not src.plain_breaks:
        raise _SlowPath("line breaks other than LF/CRLF")
    path, data, buf = src.path, src.data, src.buf
    try:
        layout = _csv_layout(path, src.head_lines(_HEAD_LINES), delimiter, decimal, head=True)
    except LogFormatError:
        raise _SlowPath("the head has an error: the slow path words it") from None
    hl, sep, header = layout.header_line, layout.delimiter, layout.header
    starts, ends = src.line_bounds()
    if b'"' in data[ends[hl - 1] :]:
        raise _SlowPath("quoted fields")
    if sep is None and (b"\xa0" in data or b"\x1f" in data):
        raise _SlowPath("Unicode whitespace in a whitespace-separated file")
    skip = _skipped_lines(src, starts, ends, hl)
    data_idx = np.flatnonzero(~skip)
    if data_idx.size == 0:
        raise _SlowPath("no data rows")
    first_row = layout.rows[0][1]
    roles = _header_roles(path, header)
    time_k = roles.index("time") if "time" in roles else None
    time_numeric = time_k is not None and not np.isnan(
        _to_float([first_row[time_k]], layout.decimal)[0]
    )
    skiprows = set(np.flatnonzero(skip).tolist())
    k = len(header)

    def parse(names: int, dtype: dict):
        return pd.read_csv(
            io.BytesIO(data),
            sep=sep if sep is not None else r"\s+",
            decimal=layout.decimal,
            header=None,
            names=list(range(names)),
            dtype=dtype,
            skiprows=skiprows,
            skip_blank_lines=True,
            na_filter=False,
            index_col=False,
            encoding=src.codec,
            engine="c",
            quoting=csv.QUOTE_NONE,
        )

    if time_k is None or time_numeric:
        # All numbers: pandas itself refuses a row with more fields than the header's (a
        # tokenising error) or fewer (an empty field is not a float), so no counting.
        columns = _all_float_columns(parse, k, data_idx.size)
        if columns is not None:
            return _Table(layout, data_idx + 1, columns)
    counts = _field_counts(buf, sep, starts[data_idx], ends[data_idx])
    cmin, cmax = int(counts.min()), int(counts.max())
    if cmin < k or cmax > k + _MAX_EXTRA_FIELDS:
        raise _SlowPath("field counts differ from the header's")
    df = _parse_typed(parse, cmax, k, roles, None if time_numeric else time_k)
    if len(df) != data_idx.size:
        raise _SlowPath("rows do not match the data lines")
    return _Table(layout, data_idx + 1, _typed_columns(df, cmax, k))


def _skipped_lines(src: Source, starts, ends, hl: int) -> np.ndarray:
    """Which lines are not data: the header and those before it, blank lines, comments."""
    buf, data = src.buf, src.data
    empty = ends <= starts
    first = buf[np.minimum(starts, buf.size - 1)]
    skip = empty | (first == 35)  # '#'
    for i in np.flatnonzero(~empty & ((first == 32) | (first == 9) | (first >= 128))):
        text = data[starts[i] : ends[i]].decode(src.codec, errors="replace")
        skip[i] = not text.strip() or text.lstrip().startswith("#")
    skip[:hl] = True
    return skip


def _all_float_columns(parse, k: int, n_rows: int) -> list | None:
    """All `k` columns read as floats, or None unless every row parsed to finite numbers."""
    try:
        df = parse(k, dict.fromkeys(range(k), np.float64))
    except (ValueError, pd.errors.ParserError, UnicodeDecodeError, OverflowError):
        return None
    if len(df) != n_rows:
        return None
    columns = [df[j].to_numpy() for j in range(k)]
    del df
    if all(np.isfinite(c).all() for c in columns):
        return columns
    return None


def _field_counts(buf, sep, starts, ends) -> np.ndarray:
    """Fields per line ``[starts, ends)``, vectorised (`sep` None: whitespace-separated)."""
    if sep is None:
        ws = np.isin(buf, np.frombuffer(b" \t\r\n\x0b\x0c", dtype=np.uint8))
        tok = np.flatnonzero(~ws & np.concatenate(([True], ws[:-1])))
    else:
        tok = np.flatnonzero(buf == ord(sep))
    counts = np.searchsorted(tok, ends) - np.searchsorted(tok, starts)
    if sep is not None:
        counts += 1
    return counts


def _parse_typed(parse, cmax: int, k: int, roles, text_time_k):
    """Parse with value columns as floats (then also other columns as text); else slow path.

    `text_time_k` is the time column when it holds text (ISO times), else None.
    """
    for others_as_text in (False, True):
        dtype = {}
        for j in range(cmax):
            text = j >= k or j == text_time_k
            text = text or (roles[j] == "other" and others_as_text)
            dtype[j] = object if text else np.float64
        try:
            return parse(cmax, dtype)
        except (ValueError, pd.errors.ParserError, UnicodeDecodeError, OverflowError):
            continue
    raise _SlowPath("a field that is not a number")


def _typed_columns(df, cmax: int, k: int) -> list:
    """The header's `k` columns of a typed parse; extra fields must be empty."""
    columns: list = []
    for j in range(cmax):
        col = df[j].to_numpy()
        if j >= k:
            if col.size and not (pd.Series(col, dtype=object).str.strip() == "").all():
                raise _SlowPath("a non-empty field beyond the header's columns")
            continue
        if col.dtype.kind == "f":
            if not np.isfinite(col).all():
                raise _SlowPath("a value that is not finite")
        else:
            col = pd.Series(col, dtype=object).str.strip().to_numpy(dtype=object)
        columns.append(col)
    return columns


def _header_roles(path, header) -> list[str]:
    """Roles by name only (no options): which columns the fast path must read as numbers."""
    out = []
    for name in header:
        try:
            base = _split_unit(path, 0, name)[0]
        except LogFormatError:
            base = name
        if _is_role_name(base, name, _TIME_NAMES):
            out.append("time")
        elif _is_role_name(base, name, _REF_NAMES | _DEV_NAMES):
            out.append("value")
        else:
            out.append("other")
    if out.count("time") > 1:
        out = ["other" if r == "time" else r for r in out]
    return out
