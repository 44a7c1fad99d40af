"""NMEA 0183 logs: one sentence per line, after an optional data logger's timestamp.

Stages: :func:`sniff` (a line of the first 200 is ``$<talker><type>,`` or ``!…,`` after an
optional logger timestamp), tokenise + validate (:func:`_fast_pass`: the whole buffer at once
with numpy — line bounds, ``$``/``*``/``,`` offsets, the checksum as an XOR ``reduceat``, the
logger prefix parsed digit by digit from a fixed layout, numeric fields parsed from their
digits; :func:`_slow_pass`: the sentence-by-sentence decoders of :mod:`analysis.nmea` for
every line the fast pass does not vouch for) and :func:`_build` (choice of sentence kind per
quantity, time base, channels), shared by both.

The fast pass takes a line only when it is certain to decode it exactly as the slow pass
would: a logger prefix of the log's style laid out like the first one of its length, a
sentence of a common kind (HDT, HDG, HDM, THS, ROT, VTG, ``$PSXN,23``, the attitude variant
of ``$PASHR``, RMC and ZDA with their time fix, or a kind without heading/attitude that is
only counted, ``$PSXN,20``, GGA…), a valid checksum or none, plain decimal fields of at most
15 digits within range, valid status flags and dates. Everything else — XDR, PTNTHTM,
``$PSTI,036``, the ``$PASHR,ATT`` variant, bad checksums, empty or malformed fields, invalid
dates, comments, AIS, JSON — goes through the slow pass with its reasons, so the record
(channels, rejected lines and their reasons, counts, notes) does not depend on which pass read
a line. RMC/ZDA fixes from both passes are merged in line order; a fix is used when it is later
than every fix before it (the sentence pass's rule, as a running maximum).
"""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta

import numpy as np

from analysis.errors import LogFormatError
from analysis.nmea import (
    _DECODERS,
    _DOY_RE,
    _ISO_RE,
    _RANGES,
    QUANTITY_UNITS,
    SOURCE_PRIORITY,
    decode_sentence,
    nmea_checksum,
    parse_logger_prefix,
    split_sentence,
)

from ._records import Channel, LogRecord, RejectedLine
from ._text import Source, check_time

__all__ = ["preview_rows", "read", "sniff"]

NAME = "nmea"

_NMEA_LINE_RE = re.compile(r"[$!][A-Z0-9]{3,},")
_EPOCH = datetime(1970, 1, 1, tzinfo=UTC)
_US = timedelta(microseconds=1)

# Fast decoders: kind → (quantity, field index, optional) ... and status fields that must be
# one character other than V. Field indices count from 0 after the address.
_FAST_FIELDS: dict[str, tuple[tuple[str, int, bool], ...]] = {
    "HDT": (("heading", 0, False),),
    "HDG": (("heading", 0, False),),
    "HDM": (("heading", 0, False),),
    "VTG": (("course", 0, False),),
    "RMC": (("course", 7, False),),  # logs with logger stamps only: the fix is not used
    "THS": (("heading", 0, False),),
    "ROT": (("rot", 0, False),),
    "PSXN,23": (
        ("roll", 1, False),
        ("pitch", 2, False),
        ("heading", 3, False),
        ("heave", 4, False),
    ),
    "PASHR": (("heading", 1, False), ("roll", 3, False), ("pitch", 4, False), ("heave", 5, True)),
}
_FAST_STATUS: dict[str, int] = {"THS": 1, "ROT": 1, "RMC": 1}
_MAX_DIGITS = 15  # m / 10**d is then the correctly rounded float of the decimal, as float()
_POW10 = np.array([float(10**k) for k in range(_MAX_DIGITS + 1)])  # exact


def sniff(src: Source) -> bool:
    """True when a line of the first 200 (comments and blanks skipped) is an NMEA sentence."""
    seen = 0
    for line in src.head_lines(5000):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        try:
            _, rest, _ = parse_logger_prefix(s)
        except ValueError:  # an invalid ISO date before a sentence is still a logger prefix
            rest = s.split(None, 1)[-1]
        if _NMEA_LINE_RE.match(rest):
            return True
        seen += 1
        if seen >= 200:
            break
    return False


def preview_rows(src: Source, rows: int) -> dict:
    """The first `rows` non-blank lines."""
    out = []
    for ln in src.head_lines(max(5000, rows)):
        if ln.strip():
            out.append(ln)
            if len(out) >= rows:
                break
    return {"rows": out}


def _wanted(path, quantity) -> tuple[str, ...]:
    if quantity is None:
        return tuple(QUANTITY_UNITS)
    if quantity not in QUANTITY_UNITS:
        raise LogFormatError(
            path, None, f"quantity={quantity!r}", expected="one of " + ", ".join(QUANTITY_UNITS)
        )
    return (quantity,)


@dataclass
class _Acc:
    """What the passes found, merged: counts, rejects, samples, problems, time fixes."""

    wanted: tuple[str, ...]
    style: str | None
    rejects: dict[int, tuple[str, list[str], str]] = field(default_factory=dict)
    counts: Counter = field(default_factory=Counter)
    first_of_key: dict[str, int] = field(default_factory=dict)
    n_sent: int = 0
    n_bad: int = 0
    n_missing: int = 0
    first_bad: int | None = None
    first_bad_reason: str = ""
    # samples[q][kind] = list of chunks (lines, stamps in µs or None, values)
    samples: dict = field(default_factory=dict)
    first_of_kind: dict = field(default_factory=dict)
    problems: dict = field(default_factory=dict)
    # RMC/ZDA time fixes (logs without logger stamps), from both passes: (lines, µs) chunks;
    # the fixes used are those later than every fix before them (see _kept_fixes)
    fix_chunks: list = field(default_factory=list)
    # 0-based index of the first line of the block the fast pass is decoding
    line0: int = 0

    def __post_init__(self):
        self.samples = {q: {} for q in self.wanted}
        self.problems = {q: {} for q in self.wanted}
        self.first_of_kind = {q: {} for q in self.wanted}

    def reject(self, no, text, reason, kind):
        if no in self.rejects:
            self.rejects[no][1].append(reason)
        else:
            self.rejects[no] = (text[:200], [reason], kind)

    def count(self, key: str, n: int, first_line: int):
        self.counts[key] += n
        if key not in self.first_of_key or first_line < self.first_of_key[key]:
            self.first_of_key[key] = first_line

    def add(self, q: str, kind: str, lines, stamps, values):
        self.samples[q].setdefault(kind, []).append((lines, stamps, values))
        first = int(lines[0])
        if first < self.first_of_kind[q].get(kind, 1 << 62):
            self.first_of_kind[q][kind] = first


def read(
    src: Source,
    *,
    quantity=None,
    max_gap_s=None,
    max_bad_checksum_rate=0.01,
    max_reject_rate=0.5,
    fs=None,
    sentence=None,
    fast: bool = True,
) -> LogRecord:
    """Read an NMEA 0183 log (see :func:`analysis.readers.read_log` for the options)."""
    path = src.path
    wanted = _wanted(path, quantity)
    acc = _Acc(wanted, _log_style(src))
    if fast and src.plain_breaks:
        starts, ends = src.line_bounds()
        slow = _fast_pass_chunked(src, acc, starts, ends)

        def text_of(no: int) -> str:
            return src.data[starts[no - 1] : ends[no - 1]].decode(src.codec, errors="replace")

        _slow_pass(acc, ((int(i) + 1, text_of(int(i) + 1)) for i in slow))
    else:

        def text_of(no: int) -> str:
            return src.lines[no - 1]

        _slow_pass(acc, enumerate(src.lines, 1))
    return _build(
        src,
        acc,
        text_of,
        quantity=quantity,
        max_gap_s=max_gap_s,
        max_bad_checksum_rate=max_bad_checksum_rate,
        max_reject_rate=max_reject_rate,
        fs=fs,
        sentence=sentence,
    )


def _log_style(src: Source) -> str | None:
    """The timing style the log's first sentence or prefixed line sets."""
    for lines in (src.head_lines(5000), None):
        lines = src.lines if lines is None else lines
        for raw in lines:
            s = raw.strip()
            if not s:
                continue
            try:
                _, rest, st = parse_logger_prefix(s)
            except ValueError:
                return "iso8601"  # only ISO prefixes can hold an invalid date
            if st is not None or rest[:1] in ("$", "!"):
                return st or "none"
        if len(lines) < 5000:
            break
    return None


# --- the slow pass: one line at a time ------------------------------------------------------


def _slow_pass(acc: _Acc, numbered_lines) -> None:
    style, wanted = acc.style, acc.wanted
    found: dict[tuple[str, str], tuple[list, list, list]] = {}
    fix_lines: list[int] = []
    fix_us: list[int] = []
    for no, raw in numbered_lines:
        s = raw.strip()
        if not s:
            continue
        try:
            stamp, rest, _ = parse_logger_prefix(s)
        except ValueError as exc:
            acc.reject(no, s, str(exc), "time")
            continue
        refused = _not_a_sentence(rest, stamp, style)
        if refused is not None:
            acc.reject(no, s, *refused)
            continue
        try:
            sen = split_sentence(rest)
        except ValueError as exc:
            acc.reject(no, s, f"not an NMEA 0183 sentence: {exc}", "not-nmea")
            continue
        acc.n_sent += 1
        acc.count(sen.key, 1, no)
        if sen.checksum_ok is False:
            _bad_checksum(acc, no, s, sen)
            continue
        if sen.checksum_ok is None:
            acc.n_missing += 1
        dec = decode_sentence(sen)
        if dec is None:
            continue
        if style == "none":
            if dec.fix is not None:
                fix_lines.append(no)
                fix_us.append((dec.fix - _EPOCH) // _US)
            elif dec.fix_problem:
                acc.reject(no, s, f"time fix unusable: {dec.fix_problem}", "time")
        us = None if stamp is None else (stamp - _EPOCH) // _US
        _slow_values(acc, found, wanted, dec, no, s, us)
    for (q, kind), (lines, stamps, values) in found.items():
        acc.add(q, kind, lines, None if style == "none" else stamps, values)
    if fix_lines:
        acc.fix_chunks.append((np.array(fix_lines, dtype=np.int64), np.array(fix_us, np.int64)))


def _not_a_sentence(rest: str, stamp, style) -> tuple[str, str] | None:
    """``(reason, kind)`` refusing a line (after its prefix) before it is split, or None."""
    if rest.startswith("#"):
        return "comment line", "comment"
    if rest.startswith("{"):
        return "JSON line (gpsd dump), not an NMEA 0183 sentence", "json"
    if rest.startswith("!"):
        return "AIS/encapsulated sentence (!), carries no heading or attitude", "ais"
    if not rest.startswith("$"):
        return "not an NMEA 0183 sentence (no '$')", "not-nmea"
    if style != "none" and stamp is None:
        return f"no logger timestamp ({style} stamps on the other lines)", "time"
    if style == "none" and stamp is not None:
        return "logger timestamp on a log whose first sentence had none", "time"
    return None


def _bad_checksum(acc: _Acc, no: int, s: str, sen) -> None:
    """Count and reject a sentence whose checksum does not match; keep the first one."""
    acc.n_bad += 1
    body = sen.text[1 : sen.text.rfind("*")]
    reason = f"bad checksum *{sen.checksum}, computed *{nmea_checksum(body)}"
    if acc.first_bad is None or no < acc.first_bad:
        acc.first_bad, acc.first_bad_reason = no, reason
    acc.reject(no, s, reason, "checksum")


def _slow_values(acc: _Acc, found: dict, wanted, dec, no: int, s: str, us) -> None:
    """File a decoded sentence's wanted values (or their problems) under (quantity, kind)."""
    for q in wanted:
        if q in dec.values:
            rows = found.setdefault((q, dec.kind), ([], [], []))
            rows[0].append(no)
            rows[1].append(us)
            rows[2].append(dec.values[q])
        elif q in dec.problems:
            acc.problems[q].setdefault(dec.kind, []).append(no)
            acc.reject(no, s, f"{q}: {dec.problems[q]}", "field")


# --- the fast pass: the whole buffer at once -------------------------------------------------


#: Lines the fast pass decodes at a time: its working arrays are a few tens of bytes per
#: byte of the block, so a block bounds the memory a long log needs (a 100 MB log read whole
#: took 0.6 GB more than its bytes), at no cost in speed.
FAST_BLOCK_LINES = 1 << 17


def _fast_pass_chunked(src: Source, acc: _Acc, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """:func:`_fast_pass` on consecutive blocks of `FAST_BLOCK_LINES` lines; the 0-based lines
    left over for the slow pass. A line is decoded the same in any block (the fast pass takes
    only what it decodes exactly as the slow pass would), so the record does not depend on
    the block size."""
    left = []
    try:
        for a in range(0, starts.size, FAST_BLOCK_LINES):
            b = min(a + FAST_BLOCK_LINES, starts.size)
            acc.line0 = a
            left.append(_fast_pass(src, acc, starts[a:b], ends[a:b]) + a)
    finally:
        acc.line0 = 0
    return np.concatenate(left) if left else np.empty(0, dtype=np.int64)


def _fast_pass(src: Source, acc: _Acc, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Decode every line of a block (bounds `starts`, `ends`, whole lines, its first line
    ``acc.line0``) it can vouch for into `acc`; return the block's lines left over (0-based
    within the block)."""
    buf = src.buf
    n = starts.size
    if n == 0:
        return np.empty(0, dtype=np.int64)
    lo, hi = int(starts[0]), int(ends[-1])
    block = buf[lo:hi]
    starts, ends = _stripped(buf, starts, ends)
    ok = ends - starts >= 10
    dpos = np.flatnonzero(block == 36) + lo  # '$'
    spos = np.flatnonzero(block == 42) + lo  # '*'
    cpos = np.flatnonzero(block == 44) + lo  # ','
    if dpos.size == 0 or cpos.size == 0:
        return np.arange(n)
    di = np.searchsorted(dpos, starts)
    dollar = dpos[np.minimum(di, dpos.size - 1)]
    ok &= (di < dpos.size) & (dollar < ends)
    if spos.size:
        si = np.searchsorted(spos, ends) - 1
        found = spos[np.maximum(si, 0)]
        has_star = (si >= 0) & (found > dollar)
    else:
        found, has_star = ends, np.zeros(n, dtype=bool)
    # without '*' the sentence has no checksum (accepted, counted) and ends with the line
    star = np.where(has_star, found, ends)
    ok &= np.where(has_star, (star > dollar + 4) & (star + 3 == ends), ends > dollar + 4)
    ci = np.searchsorted(cpos, dollar)
    comma1 = cpos[np.minimum(ci, cpos.size - 1)]
    ok &= (ci < cpos.size) & (comma1 < star)
    prefix_len = dollar - starts
    if acc.style == "none":
        ok &= prefix_len == 0
    elif acc.style in ("iso8601", "doy"):
        ok &= prefix_len > 0
    else:
        return np.arange(n)
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        return np.arange(n)
    idx = idx[_checksums_ok(buf, dollar[idx], star[idx], has_star[idx])]
    if idx.size == 0:
        return np.arange(n)
    # logger prefix
    stamps = None
    if acc.style != "none":
        stamps, good = _prefix_stamps(src, starts[idx], prefix_len[idx])
        idx, stamps = idx[good], stamps[good]
        if idx.size == 0:
            return np.arange(n)
    missing = ~has_star[idx]
    nc = np.searchsorted(cpos, star[idx]) - ci[idx]  # fields after the address
    taken = np.zeros(n, dtype=bool)
    lines = (idx, stamps, cpos, ci, star, nc, missing)
    _fast_by_address(src, acc, lines, comma1[idx] - dollar[idx] - 1, dollar, comma1, taken)
    return np.flatnonzero(~taken)


def _stripped(buf, starts, ends):
    """Line bounds without leading and trailing spaces and tabs (a few), as str.strip."""
    starts, ends = starts.copy(), ends.copy()
    for _ in range(4):
        lead = (starts < ends) & (
            (buf[np.minimum(starts, buf.size - 1)] == 32)
            | (buf[np.minimum(starts, buf.size - 1)] == 9)
        )
        trail = (ends > starts) & (
            (buf[np.maximum(ends - 1, 0)] == 32) | (buf[np.maximum(ends - 1, 0)] == 9)
        )
        if not (lead.any() or trail.any()):
            break
        starts += lead
        ends -= trail
    return starts, ends


def _checksums_ok(buf, dollar, star, has_star) -> np.ndarray:
    """Per sentence: no checksum, or two hex digits equal to the XOR of the body."""
    hexval = np.full(256, -1, dtype=np.int16)
    for c in b"0123456789ABCDEF":
        hexval[c] = int(chr(c), 16)
    for c in b"abcdef":
        hexval[c] = int(chr(c), 16)
    top = buf.size - 1
    h1 = hexval[buf[np.minimum(star + 1, top)]]
    h2 = hexval[buf[np.minimum(star + 2, top)]]
    pairs = np.empty(2 * dollar.size, dtype=np.int64)
    pairs[0::2] = dollar + 1
    pairs[1::2] = np.minimum(star, top)
    xor = np.bitwise_xor.reduceat(buf, pairs)[0::2]
    return ~has_star | ((h1 >= 0) & (h2 >= 0) & (h1 * 16 + h2 == xor))


def _fast_by_address(src, acc, lines, addr_len, dollar, comma1, taken) -> None:
    """Decode the checked lines one address (3 to 7 letters/digits) at a time; mark `taken`.

    `lines` is ``(idx, stamps, cpos, ci, star, nc, missing)`` of :func:`_fast_kind`.
    """
    buf = src.buf
    idx, stamps, cpos, ci, star, nc, missing = lines
    for length in range(3, 8):  # addresses of 3 to 7 letters/digits, as split_sentence reads
        sel = np.flatnonzero(addr_len == length)
        if not sel.size:
            continue
        start = dollar[idx[sel]] + 1
        codes, valid = _codes(buf, start, np.full(sel.size, length))
        for code in _distinct(codes, valid):
            address = _decode_code(code)
            g = sel[valid & (codes == code)]
            if address in ("PSXN", "PSTI"):
                # the message number is part of the kind: "PSXN,23", "PSTI,036"
                lo = comma1[idx[g]] + 1
                hi = np.where(
                    nc[g] > 1, cpos[np.minimum(ci[idx[g]] + 1, cpos.size - 1)], star[idx[g]]
                )
                sub, ok = _codes(buf, lo, hi - lo)
                ok &= (hi - lo >= 1) & (hi - lo <= 3)
                for sc in _distinct(sub, ok):
                    h = g[ok & (sub == sc)]
                    kind = f"{address},{_decode_code(sc)}"
                    args = (h, idx, stamps, cpos, ci, star, nc, missing)
                    done = _fast_kind(src, acc, kind, kind, *args)
                    taken[idx[h[done]]] = True
                continue
            kind, key = (address, address) if address.startswith("P") else (address[-3:], address)
            done = _fast_kind(src, acc, kind, key, g, idx, stamps, cpos, ci, star, nc, missing)
            taken[idx[g[done]]] = True


def _codes(buf, start, width):
    """Each span ``buf[start:start + width]`` (1–7 bytes) as one integer (its bytes, big-endian,
    behind a leading 1 so that lengths differ) and whether it is all upper-case letters/digits."""
    n = start.size
    codes = np.ones(n, dtype=np.int64)
    valid = (width >= 1) & (width <= 7)
    w = int(min(width.max(initial=0), 7))
    mat = _byte_matrix(buf, start, w)
    for c in range(w):
        inside = width > c
        b = mat[:, c].astype(np.int64)
        valid &= ~inside | (b >= 48) & (b <= 57) | (b >= 65) & (b <= 90)
        codes = np.where(inside, codes * 256 + b, codes)
    return codes, valid


def _decode_code(code) -> str:
    """The text of a code from :func:`_codes`."""
    code = int(code)
    raw = code.to_bytes((code.bit_length() + 7) // 8, "big")
    return raw[1:].decode("ascii")


def _distinct(codes, valid) -> list:
    """The distinct valid codes (fast when they are all one)."""
    if not valid.any():
        return []
    first = codes[np.argmax(valid)]
    if (codes[valid] == first).all():
        return [first]
    return np.unique(codes[valid]).tolist()


def _fast_kind(src, acc, kind, key, g, idx, stamps, cpos, ci, star, nc, missing) -> np.ndarray:
    """Decode the lines ``idx[g]`` of one sentence kind; a mask of those taken."""
    buf = src.buf
    rows = idx[g]
    lines = rows + 1 + acc.line0
    fix = None
    if kind in ("RMC", "ZDA") and acc.style == "none":
        fix, fix_ok = _fast_fix(buf, kind, rows, nc[g], cpos, ci, star)
        if kind == "ZDA":
            take = fix_ok
            if take.any():
                acc.n_sent += int(take.sum())
                acc.n_missing += int(missing[g][take].sum())
                acc.count(key, int(take.sum()), int(lines[take][0]))
                acc.fix_chunks.append((lines[take], fix[take]))
            return take
    elif kind in ("RMC", "ZDA") and acc.style not in ("iso8601", "doy"):
        return np.zeros(rows.size, dtype=bool)
    if kind not in _DECODERS or kind == "ZDA":
        # a kind without heading or attitude (ZDA: its fix is unused beside logger stamps):
        # counted, nothing else
        acc.n_sent += rows.size
        acc.n_missing += int(missing[g].sum())
        acc.count(key, rows.size, int(lines[0]))
        return np.ones(rows.size, dtype=bool)
    spec = _FAST_FIELDS.get(kind)
    if spec is None:
        return np.zeros(rows.size, dtype=bool)
    field = (cpos, ci, star, nc[g], rows)
    keep = np.ones(rows.size, dtype=bool) if fix is None else fix_ok.copy()
    keep &= _fast_flags_ok(buf, kind, field)
    values, ok = _fast_values(buf, spec, field)
    keep &= ok
    if not keep.any():
        return keep
    took = np.flatnonzero(keep)
    lines_k = lines[took]
    if fix is not None:
        acc.fix_chunks.append((lines_k, fix[took]))
    acc.n_sent += took.size
    acc.n_missing += int(missing[g][took].sum())
    acc.count(key, took.size, int(lines_k[0]))
    st = None if stamps is None else stamps[g][took]
    _fast_add(acc, kind, values, took, lines_k, st)
    return keep


def _fast_flags_ok(buf, kind, field: tuple) -> np.ndarray:
    """PASHR's time field starts with a digit; a status field is one byte, not V (void)."""
    cpos, ci, star, nf, rows = field
    ok = np.ones(rows.size, dtype=bool)
    if kind == "PASHR":
        lo, hi, have = _field_bounds(cpos, ci, star, nf, rows, 0)
        first = buf[np.minimum(lo, buf.size - 1)]
        ok &= have & (hi > lo) & (first >= 48) & (first <= 57)
    status = _FAST_STATUS.get(kind)
    if status is not None:
        lo, hi, have = _field_bounds(cpos, ci, star, nf, rows, status)
        flag = buf[np.minimum(lo, buf.size - 1)]
        ok &= have & (hi - lo == 1) & (flag > 32) & (flag < 127) & (flag != 86) & (flag != 118)
    return ok


def _fast_values(buf, spec, field: tuple):
    """The value fields of `spec` ``(quantity, field, optional)``: ``{q: (v, present)}`` and
    whether each row's fields parse (a required one present) and lie in range."""
    cpos, ci, star, nf, rows = field
    ok = np.ones(rows.size, dtype=bool)
    values = {}
    for q, j, optional in spec:
        lo, hi, have = _field_bounds(cpos, ci, star, nf, rows, j)
        present = have & (hi > lo)
        v, parsed = _parse_decimals(buf, lo, hi)
        if optional:
            ok &= ~present | parsed
        else:
            ok &= present & parsed
        if q in _RANGES:
            a, b = _RANGES[q]
            ok &= ~present | ((v >= a) & (v <= b))
        values[q] = (v, present)
    return values, ok


def _fast_add(acc, kind, values, took, lines_k, st) -> None:
    """Add the wanted values of the rows `took` (those present) as a chunk of each channel."""
    for q, (v, present) in values.items():
        if q not in acc.wanted:
            continue
        p = present[took]
        if p.all():
            acc.add(q, kind, lines_k, st, v[took])
        elif p.any():
            acc.add(q, kind, lines_k[p], None if st is None else st[p], v[took][p])


def _field_bounds(cpos, ci, star, nf, rows, j):
    """Byte span of field j (0-based after the address) of each row; start == end if absent."""
    have = nf > j
    lo = cpos[np.minimum(ci[rows] + j, cpos.size - 1)] + 1
    hi = np.where(nf > j + 1, cpos[np.minimum(ci[rows] + j + 1, cpos.size - 1)], star[rows])
    return np.where(have, lo, 0), np.where(have, hi, 0), have


def _fast_fix(buf, kind, rows, nf, cpos, ci, star):
    """RMC/ZDA time fixes in µs since 1970 and whether each was read exactly as the sentence
    pass would (``hhmmss`` or ``hhmmss.f…``, RMC date ``ddmmyy``, ZDA day, month, year as
    plain digits; a valid calendar date). Any other form is left to the sentence pass."""
    n = rows.size
    top = buf.size - 1

    def digits(lo, width):
        v = np.zeros(n, dtype=np.int64)
        ok = np.ones(n, dtype=bool)
        for c in range(int(width.max(initial=0))):
            inside = width > c
            b = buf[np.minimum(lo + c, top)].astype(np.int64)
            ok &= ~inside | ((b >= 48) & (b <= 57))
            v = np.where(inside, v * 10 + b - 48, v)
        return v, ok

    lo, hi, have = _field_bounds(cpos, ci, star, nf, rows, 0)
    width = hi - lo
    point = buf[np.minimum(lo + 6, top)] == 46
    ok = have & ((width == 6) | ((width >= 8) & point))
    two = np.full(n, 2)
    hh, o1 = digits(lo, two)
    mm, o2 = digits(lo + 2, two)
    ss, o3 = digits(lo + 4, two)
    fw = np.clip(width - 7, 0, 7)  # fraction digits used (the first 7)
    frac, o4 = digits(lo + 7, np.where(width >= 8, fw, 0))
    ok &= o1 & o2 & o3 & o4
    ok &= (width <= 7) | (width - 7 <= 7) | _all_digits(buf, lo + 14, hi - (lo + 14))
    f7 = frac * 10 ** (7 - fw)
    q, r = np.divmod(f7, 10)
    micro = np.where(width >= 8, q + (r > 5) + ((r == 5) & (q % 2 == 1)), 0)
    if kind == "RMC":
        dlo, dhi, dhave = _field_bounds(cpos, ci, star, nf, rows, 8)
        ok &= dhave & (dhi - dlo == 6)
        day, d1 = digits(dlo, two)
        mon, d2 = digits(dlo + 2, two)
        year, d3 = digits(dlo + 4, two)
        ok &= d1 & d2 & d3
    else:
        vals = []
        for j in (1, 2, 3):
            flo, fhi, fhave = _field_bounds(cpos, ci, star, nf, rows, j)
            w = fhi - flo
            v, o = digits(flo, np.clip(w, 0, 4))
            ok &= fhave & (w >= 1) & (w <= 4) & o
            vals.append(v)
        day, mon, year = vals
    year = np.where(year < 100, year + 2000, year)
    leap = (year % 4 == 0) & ((year % 100 != 0) | (year % 400 == 0))
    mdays = np.array([31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31])
    dim = mdays[np.clip(mon - 1, 0, 11)] + ((mon == 2) & leap)
    ok &= (mon >= 1) & (mon <= 12) & (day >= 1) & (day <= dim) & (year >= 1) & (year <= 9999)
    days = _days_from_civil(year, np.clip(mon, 1, 12), np.clip(day, 1, 31))
    us = (days * 86400 + hh * 3600 + mm * 60 + ss) * 1_000_000 + micro
    return us, ok


def _all_digits(buf, lo, width):
    """Whether every byte of each span is a digit (spans of width <= 0 are)."""
    ok = np.ones(lo.size, dtype=bool)
    top = buf.size - 1
    for c in range(int(width.max(initial=0))):
        inside = width > c
        b = buf[np.minimum(lo + c, top)]
        ok &= ~inside | ((b >= 48) & (b <= 57))
    return ok


def _kept_fixes(acc: _Acc) -> tuple[np.ndarray, np.ndarray]:
    """The fixes used, in line order: each later than every fix before it (µs, lines).

    Sequentially a fix is kept when it is later than the last kept one; the last kept fix is
    the largest of all fixes before, so the rule is ``fix[i] > max(fix[:i])``.
    """
    if not acc.fix_chunks:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    lines = np.concatenate([c[0] for c in acc.fix_chunks])
    us = np.concatenate([c[1] for c in acc.fix_chunks])
    order = np.argsort(lines, kind="stable")
    lines, us = lines[order], us[order]
    before = np.maximum.accumulate(us)
    keep = np.ones(us.size, dtype=bool)
    keep[1:] = us[1:] > before[:-1]
    return us[keep], lines[keep]


def _parse_decimals(buf, lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """Plain decimals ``[+-]ddd.ddd`` in the byte spans ``buf[lo:hi]``: values and validity.

    A span is valid when it is an optional sign, digits with at most one point, at least one
    digit and at most 15 digits; then ``value = ± m / 10**d`` with the integer ``m`` of all
    its digits and ``d`` digits after the point, which is the correctly rounded binary value
    of the decimal (``m < 2**53`` and ``10**d`` are exact), as ``float()`` gives.
    """
    n = lo.size
    width = hi - lo
    w = int(min(width.max(initial=0), 20))
    valid = (width >= 1) & (width <= 20)
    if n == 0 or w == 0:
        return np.zeros(n), valid & False
    m = np.zeros(n, dtype=np.int64)
    frac = np.zeros(n, dtype=np.int64)
    nd = np.zeros(n, dtype=np.int64)
    points = np.zeros(n, dtype=np.int64)
    negative = np.zeros(n, dtype=bool)
    mat = _byte_matrix(buf, lo, w)
    for c in range(w):
        inside = width > c
        ch = mat[:, c]
        d = inside & (ch >= 48) & (ch <= 57)
        p = inside & (ch == 46)
        sg = inside & ((ch == 43) | (ch == 45))
        valid &= ~(inside & ~d & ~p & ~sg)
        if c == 0:
            negative = ch == 45
        else:
            valid &= ~sg
        m = np.where(d, m * 10 + (ch.astype(np.int64) - 48), m)
        frac += d & (points > 0)
        nd += d
        points += p
    valid &= (points <= 1) & (nd >= 1) & (nd <= _MAX_DIGITS)
    value = m / _POW10[frac]
    value = np.where(negative, -value, value)
    return value, valid


def _byte_matrix(buf: np.ndarray, lo: np.ndarray, width: int) -> np.ndarray:
    """``out[i, c] = buf[lo[i] + c]`` (0 past the end of `buf`), an ``n × width`` uint8 array.

    Gathered as rows of a sliding-window view of `buf` (one fancy index of `n` rows of
    `width` bytes, no index matrix), which is several times faster than `width` gathers.
    """
    n, size = lo.size, buf.size
    width = max(int(width), 1)
    if size < width:
        out = np.zeros((n, width), dtype=np.uint8)
        for c in range(width):
            pos = lo + c
            out[:, c] = np.where(pos < size, buf[np.minimum(pos, size - 1)], 0)
        return out
    win = np.lib.stride_tricks.sliding_window_view(buf, width)
    top = size - width
    out = win[np.minimum(lo, top)]
    tail = np.flatnonzero(lo > top)
    for i in tail:  # the last few rows run past the end: shift them by hand
        row = np.zeros(width, dtype=np.uint8)
        rest = buf[lo[i] : lo[i] + width]
        row[: rest.size] = rest
        out[i] = row
    return out


class _Columns:
    """The byte matrix of fixed-layout lines starting at `starts`, read as ``m[:, c]``."""

    def __init__(self, buf, starts, width):
        self.mat = _byte_matrix(buf, starts, width)
        self.shape = self.mat.shape

    def __getitem__(self, key):
        return self.mat[key]


def _digits(mat, a, b):
    """The integer written by the digit columns ``a:b`` of a byte matrix, per row."""
    v = np.zeros(mat.shape[0], dtype=np.int64)
    for c in range(a, b):
        v = v * 10 + (mat[:, c].astype(np.int64) - 48)
    return v


def _days_from_civil(y, m, d):
    """Days since 1970-01-01 of the proleptic Gregorian date (H. Hinnant's algorithm)."""
    y = y - (m <= 2)
    era = np.floor_divide(y, 400)
    yoe = y - era * 400
    mp = (m + 9) % 12
    doy = (153 * mp + 2) // 5 + d - 1
    doe = yoe * 365 + yoe // 4 - yoe // 100 + doy
    return era * 146097 + doe - 719468


def _days_by_runs(y, m, d):
    """:func:`_days_from_civil` computed once per run of equal dates (logs are in order)."""
    code = (y * 100 + m) * 100 + d
    cut = np.flatnonzero(code[1:] != code[:-1]) + 1
    if cut.size > code.size // 8:
        return _days_from_civil(y, m, d)
    first = np.r_[0, cut]
    days = _days_from_civil(y[first], m[first], d[first])
    return np.repeat(days, np.diff(np.r_[first, code.size]))


def _prefix_stamps(src: Source, starts: np.ndarray, plen: np.ndarray):
    """Logger prefixes → µs since 1970 (UTC) and validity, one fixed layout per length.

    The layout is that of the first line of each prefix length, parsed by
    :func:`analysis.nmea.parse_logger_prefix`'s expressions; a line is valid when its
    non-digit bytes are the same and its digits are digits. The instant is then computed
    as the slow path does: ISO fields (fraction rounded to the microsecond half to even,
    offset subtracted) or OpenRVDAS ``YY+DDD:hh:mm:ss`` counted from 1 January 20YY.
    """
    buf = src.buf
    n = starts.size
    out = np.zeros(n, dtype=np.int64)
    valid = np.zeros(n, dtype=bool)
    if n == 0:
        return out, valid
    lengths = [plen[0]] if (plen == plen[0]).all() else np.unique(plen).tolist()
    for length in lengths:
        sel = np.flatnonzero(plen == length)
        length = int(length)
        i0 = sel[0]
        head = bytes(buf[starts[i0] : starts[i0] + length + 1])
        text = head.decode("ascii", errors="replace")
        m_iso, m_doy = _ISO_RE.fullmatch(text), _DOY_RE.fullmatch(text)
        m = m_iso or m_doy
        if m is None or m.lastindex is None or m.start(m.lastindex) != length:
            continue
        pattern = np.frombuffer(head[:length], dtype=np.uint8)
        mat = _Columns(buf, starts[sel], length)
        isdig = (pattern >= 48) & (pattern <= 57)
        good = ((mat[:, isdig] - np.uint8(48)) < 10).all(axis=1)
        good &= (mat[:, ~isdig] == pattern[~isdig]).all(axis=1)
        if m is m_iso:
            us, ok = _iso_prefix_us(mat, m, pattern)
            good &= ok
        else:
            us = _doy_prefix_us(mat, m)
        out[sel] = us
        valid[sel] = good
    return out, valid


def _prefix_frac_us(mat, m, group):
    """µs of a prefix's fraction group: its first 7 digits / 10, rounded half to even."""
    if m.group(group) is None:
        return 0
    a, b = m.span(group)
    k = min(b - a, 7)
    f7 = _digits(mat, a, a + k) * 10 ** (7 - k)
    q, r = np.divmod(f7, 10)
    return q + (r > 5) + ((r == 5) & (q % 2 == 1))


def _iso_prefix_us(mat, m, pattern):
    """ISO-8601 prefixes of one layout (match `m` of the first): µs and a valid date/time."""
    year, mon, day, hh, mm, ss = (_digits(mat, *m.span(g)) for g in range(1, 7))
    leap = (year % 4 == 0) & ((year % 100 != 0) | (year % 400 == 0))
    mdays = np.array([31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31])
    dim = mdays[np.clip(mon - 1, 0, 11)] + ((mon == 2) & leap)
    good = (mon >= 1) & (mon <= 12) & (day >= 1) & (day <= dim) & (year >= 1)
    good &= (hh < 24) & (mm < 60) & (ss < 60)
    days = _days_by_runs(year, np.clip(mon, 1, 12), day)
    us = ((days * 86400 + hh * 3600 + mm * 60 + ss) * 1_000_000) + _prefix_frac_us(mat, m, 7)
    tz = m.group(8)
    if tz and tz != "Z":
        a = m.start(8)
        sgn = np.where(mat[:, a] == 43, 1, -1)
        pos = [c for c in range(a + 1, m.end(8)) if pattern[c] != 58]
        th = _digits(mat, pos[0], pos[0] + 2)
        tm = _digits(mat, pos[2], pos[2] + 2)
        us = us - sgn * (th.astype(np.int64) * 3600 + tm.astype(np.int64) * 60) * 10**6
    return us, good


def _doy_prefix_us(mat, m):
    """OpenRVDAS ``YY+DDD:hh:mm:ss`` prefixes of one layout: µs since 1970."""
    yy, doy, hh, mm, ss = (_digits(mat, *m.span(g)) for g in range(1, 6))
    one = np.ones_like(yy)
    days = _days_by_runs(2000 + yy, one, one) + doy - 1
    return (days * 86400 + hh * 3600 + mm * 60 + ss) * 1_000_000 + _prefix_frac_us(mat, m, 6)


# --- stage 4: channels ------------------------------------------------------------------------


def _merged(chunks):
    """Chunks (lines, stamps, values) of one kind → arrays sorted by line."""
    lines = np.concatenate([np.asarray(c[0], dtype=np.int64) for c in chunks])
    values = np.concatenate([np.asarray(c[2], dtype=np.float64) for c in chunks])
    if chunks[0][1] is None:
        stamps = None
    else:
        stamps = np.concatenate([np.asarray(c[1], dtype=np.int64) for c in chunks])
    if len(chunks) > 1:
        order = np.argsort(lines, kind="stable")
        lines, values = lines[order], values[order]
        stamps = None if stamps is None else stamps[order]
    return lines, stamps, values


def _build(
    src,
    acc: _Acc,
    text_of,
    *,
    quantity,
    max_gap_s,
    max_bad_checksum_rate,
    max_reject_rate,
    fs,
    sentence,
) -> LogRecord:
    path = src.path
    style, wanted = acc.style, acc.wanted
    n_sent, n_bad = acc.n_sent, acc.n_bad
    if n_sent and n_bad / n_sent > max_bad_checksum_rate:
        raise LogFormatError(
            path,
            acc.first_bad,
            f"{n_bad} of {n_sent} sentences ({n_bad / n_sent:.1%}) have a bad checksum, "
            f"the first here ({acc.first_bad_reason})",
            expected=f"at most {max_bad_checksum_rate:.1%} (max_bad_checksum_rate)",
        )
    fix_us, fix_lines = _kept_fixes(acc)
    fixes = (fix_us, fix_lines) if fix_us.size else None
    notes: list[str] = []
    channels: dict[str, Channel] = {}
    sources: dict[str, str] = {}
    used = []
    timebase = {"iso8601": "iso8601", "doy": "doy"}.get(style or "", "rmc-zda")
    if style == "none" and not fixes:
        timebase = "fs"
    for q in wanted:
        order = sorted(acc.samples[q], key=acc.first_of_kind[q].__getitem__)
        found = {k: _merged(acc.samples[q][k]) for k in order}
        kind = _choose_kind(q, found, sentence)
        if kind is None:
            continue
        lines, stamps, values = found[kind]
        if _too_many_rejects(path, acc, q, kind, lines.size, quantity, max_reject_rate, notes):
            continue
        when = stamps if style != "none" else np.searchsorted(fix_lines, lines, "right") - 1
        t, t0, line_of, values, dropped = _nmea_time(path, lines, when, values, style, fixes, fs)
        for no in dropped:
            acc.reject(no, text_of(no).strip(), f"{q}: before the first RMC/ZDA time fix", "time")
        if t.size == 0:
            continue
        check_time(path, t, line_of, max_gap_s, f"{q} ({kind})")
        channels[q] = Channel(q, t, values, QUANTITY_UNITS[q], t0, path.name, line_of)
        sources[q] = kind
        used.append(line_of)
        others = [f"{k} ({v[0].size})" for k, v in found.items() if k != kind]
        notes.append(
            f"{q} from {kind} ({t.size} samples)"
            + (f"; also in {', '.join(others)}" if others else "")
        )
    rejected = tuple(
        RejectedLine(no, text, "; ".join(reasons), kind)
        for no, (text, reasons, kind) in sorted(acc.rejects.items())
    )
    if not channels:
        raise _no_usable_data(path, rejected, notes, quantity, n_sent)
    timing = _timing_note(style, fixes, fix_us, fs)
    if timing is not None:
        notes.append(timing)
    counts = {k: acc.counts[k] for k in sorted(acc.counts, key=acc.first_of_key.__getitem__)}
    mask = np.zeros(src.n_lines + 1, dtype=bool)
    for line_of in used:
        mask[line_of] = True
    n_used = int(mask.sum())
    return LogRecord(
        source=path.name,
        fmt="nmea",
        channels=channels,
        n_lines=src.n_lines,
        n_used=n_used,
        rejected=rejected,
        columns=tuple(counts),
        path=str(path),
        timebase=timebase,
        sentence_counts=counts,
        n_bad_checksum=n_bad,
        n_missing_checksum=acc.n_missing,
        sources=sources,
        encoding=src.encoding,
        notes=tuple(notes),
    )


def _too_many_rejects(path, acc, q, kind, n_rows, quantity, max_reject_rate, notes) -> bool:
    """Whether too many `kind` sentences had an unusable `q` field: refused when the quantity
    was asked for, else the channel is dropped with a note."""
    probs = sorted(acc.problems[q].get(kind, ()))
    n_prob = len(probs)
    rate = n_prob / (n_prob + n_rows)
    if not rate > max_reject_rate:
        return False
    first = probs[0]
    if quantity is not None:
        raise LogFormatError(
            path,
            first,
            f"{n_prob} of {n_prob + n_rows} {kind} sentences ({rate:.0%}) have an "
            f"unusable {q} field, the first here ({acc.rejects[first][1][0]})",
            expected=f"at most {max_reject_rate:.0%} (max_reject_rate)",
        )
    notes.append(
        f"{q} dropped: {n_prob} of {n_prob + n_rows} {kind} sentences have an "
        f"unusable field (above max_reject_rate {max_reject_rate:.0%})"
    )
    return True


def _no_usable_data(path, rejected, notes, quantity, n_sent) -> LogFormatError:
    """The error of a log without any usable channel, at its first line rejected as data."""
    # point at the first line that failed as data, not at a comment
    first_reject = next(
        (r.line for r in rejected if r.kind in ("field", "checksum", "time")),
        rejected[0].line if rejected else None,
    )
    kinds = Counter(r.kind for r in rejected)
    what = quantity or "heading or attitude"
    detail = ", ".join(f"{v} {k}" for k, v in kinds.items()) or "no rejected lines"
    detail += "".join(f"; {n}" for n in notes if " dropped: " in n)
    return LogFormatError(
        path,
        first_reject,
        f"no usable {what} data in {n_sent} sentences ({detail})",
        expected="sentences "
        + ", ".join(
            SOURCE_PRIORITY[quantity]
            if quantity
            else ("HDT", "HDG", "HDM", "THS", "PSXN,23", "PASHR", "XDR")
        )
        + " with valid fields",
    )


def _timing_note(style, fixes, fix_us, fs) -> str | None:
    """How the samples were timed, when not by logger timestamps alone."""
    if style == "none":
        if fixes:
            return (
                f"no logger timestamps: timed by {fix_us.size} RMC/ZDA fixes, samples between "
                + ("fixes spaced 1/fs" if fs else "fixes spread evenly")
            )
        return f"no time in the log: t = k / fs with fs = {fs:g} Hz"
    if fs is not None:
        return f"fs={fs:g} Hz ignored: the lines carry logger timestamps"
    return None


def _choose_kind(q: str, found: dict, sentence: str | None) -> str | None:
    """The sentence kind a channel is read from: `sentence` if given, else by priority."""
    if sentence is not None:
        s = sentence.upper().lstrip("$")
        for kind in found:
            if s == kind or (len(s) == 5 and s[2:] == kind) or s.replace(" ", "") == kind:
                return kind
        return None
    for kind in SOURCE_PRIORITY[q]:
        if kind in found and found[kind][0].size:
            return kind
    return None


def _nmea_time(path, line_of, when, values, style, fixes, fs):
    """Samples → t, t0, lines, values, lines dropped (before a fix).

    `when` is the logger stamp in µs since 1970 (prefix styles) or the index of the last
    RMC/ZDA fix at or before the sample's line (no prefixes); `fixes` is None or the kept
    fixes ``(µs since 1970, lines)``.
    """
    if style in ("iso8601", "doy"):
        us0 = int(when[0])
        t0 = _EPOCH + timedelta(microseconds=us0)
        t = (when - us0) / 1e6
        return t, t0, line_of, values, []
    if not fixes:
        if fs is None:
            raise LogFormatError(
                path,
                None,
                "no time source: no logger timestamps and no RMC/ZDA sentences",
                expected="a logger timestamp on each line, RMC/ZDA sentences, or the fs= option",
            )
        if not fs > 0:
            raise LogFormatError(path, None, f"fs={fs!r}", expected="a sample rate > 0 Hz")
        return np.arange(values.size) / float(fs), None, line_of, values, []
    k = np.asarray(when, dtype=np.int64)
    dropped = [int(x) for x in line_of[k < 0]]
    keep = k >= 0
    line_of, values, k = line_of[keep], values[keep], k[keep]
    if values.size == 0:
        return np.array([]), None, line_of, values, dropped
    fix_us, fix_lines = fixes
    t0 = _EPOCH + timedelta(microseconds=int(fix_us[0]))
    fix_t = (fix_us - fix_us[0]) / 1e6
    spans = np.diff(fix_t)
    last_span = float(np.median(spans)) if spans.size else None
    t = np.empty(values.size)
    bounds = np.flatnonzero(np.diff(k)) + 1  # k is non-decreasing: samples follow the lines
    for lo, hi in zip(np.r_[0, bounds], np.r_[bounds, k.size], strict=True):
        fix_index = int(k[lo])
        size = hi - lo
        if fs is not None:
            step = 1.0 / float(fs)
        else:
            span = spans[fix_index] if fix_index < spans.size else last_span
            if span is None:
                if size > 1:
                    raise LogFormatError(
                        path,
                        int(fix_lines[fix_index]),
                        f"only one RMC/ZDA time fix: cannot time the {size} samples after it",
                        expected="two or more fixes, logger timestamps, or the fs= option",
                    )
                span = 0.0
            step = span / size
        t[lo:hi] = fix_t[fix_index] + step * np.arange(size)
    shift = t[0]
    t0 = t0 + timedelta(seconds=float(shift))
    return t - shift, t0, line_of, values, dropped
