"""Tables that are not logs: sea-state profile tables and wave-buoy spectra.

:func:`read_profile_table` reads a two-column ``f_hz, G_deg2_per_hz`` table and
:func:`read_buoy_spectra` the buoy formats of :data:`BUOY_FORMATS` (Sofar Spotter CSV,
Datawell SPT, TRIAXYS NONDIRSPEC); both go through the same byte checks as the logs
(:func:`analysis.readers._text.load`: binary, compressed and UTF-16 files, long lines) and
return plain arrays — the profile and spectrum objects and their maths are in
:mod:`analysis.profiles`. A new buoy format is one reader function and one line in
:data:`BUOY_FORMATS`.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from analysis.errors import AnalysisError, LogFormatError

from ._text import Source, load

__all__ = ["BUOY_FORMATS", "BuoyFormat", "read_buoy_spectra", "read_profile_table"]


def read_profile_table(path, *, delimiter: str | None = None):
    """Rows of a two-column table ``f_hz, G_deg2_per_hz``.

    Lines starting with ``#`` and blank lines are skipped; a first line whose first field is
    not a number is a header. The delimiter (comma, semicolon, tab or whitespace) is detected
    from each line unless given.

    Returns
    -------
    f : ndarray
        Frequencies, Hz, strictly increasing.
    G : ndarray
        One-sided PSD, deg²/Hz, >= 0.
    lines : ndarray of int64
        The 1-based line of each row.

    Raises
    ------
    LogFormatError
        A line that is not two numbers, a negative G or f, a non-increasing frequency, fewer
        than two rows, or a file that is not text; naming the file and line.
    """
    src = load(path)
    path = src.path
    fs_: list[float] = []
    gs: list = []
    rows: list = []
    header_seen = False
    for lineno, raw in enumerate(src.lines, start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        sep = delimiter or _guess_delimiter(line)
        parts = line.split() if sep == " " else [p.strip() for p in line.split(sep)]
        parts = [p for p in parts if p != ""]
        try:
            vals = [float(p) for p in parts]
        except ValueError:
            if not fs_ and not header_seen:
                header_seen = True
                continue
            raise LogFormatError(
                path, lineno, f"not a number in {line!r}", "two numbers: f_hz, G_deg2_per_hz"
            ) from None
        if len(vals) != 2:
            raise LogFormatError(
                path, lineno, f"{len(vals)} fields in {line!r}", "two numbers: f_hz, G_deg2_per_hz"
            )
        f_v, g_v = vals
        if not (math.isfinite(f_v) and math.isfinite(g_v)) or g_v < 0 or f_v < 0:
            raise LogFormatError(
                path, lineno, f"invalid value in {line!r}", "finite f >= 0 Hz and G >= 0"
            )
        if fs_ and f_v <= fs_[-1]:
            raise LogFormatError(
                path,
                lineno,
                f"frequency {f_v:g} Hz after {fs_[-1]:g} Hz",
                "strictly increasing frequencies",
            )
        fs_.append(f_v)
        gs.append(g_v)
        rows.append(lineno)
    if len(fs_) < 2:
        raise LogFormatError(path, None, f"{len(fs_)} data rows", "at least two rows f_hz, G")
    if len(fs_) < 2:
        raise LogFormatError(path, None, f"{len(fs_)} data rows", "at least two rows f_hz, G")
    return np.array(fs_, dtype=float), np.array(gs, dtype=float), np.array(rows, dtype=np.int64)


def _guess_delimiter(line: str) -> str:
    for sep in (",", ";", "\t"):
        if sep in line:
            return sep
    return " "


def read_buoy_spectra(path, *, fmt: str | None = None) -> list[tuple]:
    """Read buoy spectra: Sofar Spotter CSV, Datawell SPT, TRIAXYS NONDIRSPEC.

    Parameters
    ----------
    path : path-like
    fmt : {"spotter", "datawell", "triaxys"}, optional
        Detected from the content when omitted.

    Returns
    -------
    list of (f, S, df, meta)
        Bin centre frequencies (Hz), variance density (m²/Hz), bin widths (Hz) and what the
        file states of itself, one per record (Spotter files hold many, the others one).
        ``meta`` carries the buoy's own statistics: Spotter ``hs_m``, ``tp_s``, ``tm_s``
        (its Mean Period),
        ``epoch_s``; Datawell ``hm0_m`` (header, converted from cm), ``tz_s``, ``smax``;
        TRIAXYS ``date``.
    """
    src = load(path)
    path, lines = src.path, src.lines
    if fmt is None:
        fmt = next((b.name for b in BUOY_FORMATS if b.sniff(src)), None)
        if fmt is None:
            raise LogFormatError(
                path,
                1,
                "unknown wave-spectrum format",
                "Spotter CSV, Datawell .spt or TRIAXYS NONDIRSPEC",
            )
    for b in BUOY_FORMATS:
        if b.name == fmt:
            return b.read(path, lines)
    raise AnalysisError(f"wave-spectrum format {fmt!r} is not one of spotter, datawell, triaxys")


def _num(path, lineno, text, what):
    try:
        v = float(text)
    except ValueError:
        raise LogFormatError(
            path, lineno, f"{what} {text.strip()!r} is not a number", "a number"
        ) from None
    return v


def _read_spotter(path, lines):
    rows = list(csv.reader(lines))
    header = [c.strip() for c in rows[0]]
    try:
        i_hs = header.index("Significant Wave Height (m)")
        i_tp = header.index("Peak Period (s)")
        i_tm = header.index("Mean Period (s)")
        i_ep = header.index("Epoch Time")
    except ValueError as exc:
        raise LogFormatError(
            path, 1, f"header lacks a column: {exc}", "Spotter CSV header"
        ) from None
    i_f = [i for i, h in enumerate(header) if h.startswith("f_")]
    i_df = [i for i, h in enumerate(header) if h.startswith("df_")]
    i_s = [i for i, h in enumerate(header) if h.startswith("varianceDensity_")]
    if not (len(i_f) == len(i_df) == len(i_s) > 0):
        raise LogFormatError(
            path,
            1,
            "f_i, df_i and varianceDensity_i columns do not match",
            "as many f_, df_ and varianceDensity_ columns",
        )
    out = []
    for lineno, row in enumerate(rows[1:], start=2):
        if not row or not "".join(row).strip():
            continue
        if len(row) < len(header):
            raise LogFormatError(path, lineno, f"{len(row)} fields", f"{len(header)} fields")
        f = np.array([_num(path, lineno, row[i], "frequency") for i in i_f])
        df = np.array([_num(path, lineno, row[i], "bin width") for i in i_df])
        S = np.array([_num(path, lineno, row[i], "variance density") for i in i_s])
        meta = {
            "format": "spotter",
            "line": lineno,
            "hs_m": _num(path, lineno, row[i_hs], "Hs"),
            "tp_s": _num(path, lineno, row[i_tp], "Tp"),
            "tm_s": _num(path, lineno, row[i_tm], "Mean Period"),
            "epoch_s": _num(path, lineno, row[i_ep], "Epoch Time"),
        }
        out.append((f, S, df, meta))
    return out


def _read_datawell(path, lines):
    # SPT: 12 header values, one per line, then rows "f, S/Smax, dir, spread, skew, kurt".
    if len(lines) < 14:
        raise LogFormatError(path, None, f"{len(lines)} lines", "12 header lines and spectrum rows")
    head = [_num(path, i + 1, lines[i], "header value") for i in range(12)]
    smax = head[3]
    f, ratio = [], []
    for lineno, raw in enumerate(lines[12:], start=13):
        if not raw.strip():
            continue
        parts = raw.split(",")
        if len(parts) < 2:
            raise LogFormatError(path, lineno, f"{raw!r}", "f, S/Smax, dir, spread, skew, kurt")
        f.append(_num(path, lineno, parts[0], "frequency"))
        ratio.append(_num(path, lineno, parts[1], "S/Smax"))
    f_hz = np.array(f)
    S = np.array(ratio) * smax
    meta = {"format": "datawell", "hm0_m": head[1] / 100.0, "tz_s": head[2], "smax": smax}
    return [(f_hz, S, _bin_widths(f_hz), meta)]


def _read_triaxys(path, lines):
    meta = {"format": "triaxys"}
    f, S = [], []
    for lineno, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line:
            continue
        if "=" in line:
            key, _, value = line.partition("=")
            if key.strip() == "DATE":
                meta["date"] = value.strip()
            continue
        parts = line.split()
        if len(parts) == 2:
            try:
                fv, sv = float(parts[0]), float(parts[1])
            except ValueError:
                continue  # the title line
            f.append(fv)
            S.append(sv)
        elif f:
            raise LogFormatError(path, lineno, f"{line!r}", "frequency and spectral density")
    if len(f) < 2:
        raise LogFormatError(path, None, "no spectrum rows", "frequency and spectral density")
    f_hz = np.array(f)
    return [(f_hz, np.array(S), _bin_widths(f_hz), meta)]


def _bin_widths(f):
    """Widths of bins centred on f: half-way to each neighbour, mirrored at the ends."""
    edges = np.concatenate(
        ([f[0] - (f[1] - f[0]) / 2], (f[1:] + f[:-1]) / 2, [f[-1] + (f[-1] - f[-2]) / 2])
    )
    return np.diff(edges)


def _first_line(src: Source) -> str:
    head = src.head_lines(1)
    return head[0] if head else ""


@dataclass(frozen=True)
class BuoyFormat:
    """One buoy spectrum format: its name, how it is recognised, its reader."""

    name: str
    sniff: Callable[[Source], bool]
    read: Callable


#: The buoy spectrum formats, in the order they are sniffed.
BUOY_FORMATS: tuple[BuoyFormat, ...] = (
    BuoyFormat("spotter", lambda s: "Significant Wave Height" in _first_line(s), _read_spotter),
    BuoyFormat("triaxys", lambda s: "TRIAXYS" in _first_line(s), _read_triaxys),
    BuoyFormat("datawell", lambda s: s.path.suffix.lower() == ".spt", _read_datawell),
)
