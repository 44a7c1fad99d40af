"""Bytes to text for every reader: what the file is, its encoding, its lines.

A log is read once into memory as bytes. Before anything is parsed, :func:`load` refuses what
is not a text log, naming it: compressed archives (gzip, zip, bzip2, xz, zstd, 7-Zip) by their
magic bytes — they are refused, not decompressed, so that the stored raw file is the one read —
images, PDF and other binaries by their magic bytes or by NUL and control bytes, and lines too
long for a log. UTF-16 text (with a BOM, or without one but with the NUL pattern of UTF-16
ASCII) is read: it is re-encoded to UTF-8 once and the record's ``encoding`` says
``"utf-16-le"``/``"utf-16-be"``. Other text is UTF-8 (with or without BOM) or, failing that,
Windows-1251.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from analysis.errors import LogFormatError

#: Longest line a log may have, characters. Longer lines are refused with their number.
MAX_LINE_CHARS = 100_000

# (magic bytes at offset 0, what the file is, what to do)
_MAGIC: tuple[tuple[bytes, str, str], ...] = (
    (b"\x1f\x8b", "a gzip-compressed file", "decompress it and upload the log itself"),
    (b"PK\x03\x04", "a zip archive", "extract the log and upload it"),
    (b"PK\x05\x06", "an empty zip archive", "extract the log and upload it"),
    (b"BZh", "a bzip2-compressed file", "decompress it and upload the log itself"),
    (b"\xfd7zXZ\x00", "an xz-compressed file", "decompress it and upload the log itself"),
    (b"(\xb5/\xfd", "a zstd-compressed file", "decompress it and upload the log itself"),
    (b"7z\xbc\xaf\x27\x1c", "a 7-Zip archive", "extract the log and upload it"),
    (b"Rar!\x1a\x07", "a RAR archive", "extract the log and upload it"),
    (b"\xff\xd8\xff", "JPEG image", ""),
    (b"\x89PNG\r\n\x1a\n", "PNG image", ""),
    (b"GIF87a", "GIF image", ""),
    (b"GIF89a", "GIF image", ""),
    (b"BM", "", ""),  # BMP: checked below (two letters are too common to trust alone)
    (b"II*\x00", "TIFF image", ""),
    (b"MM\x00*", "TIFF image", ""),
    (b"%PDF", "PDF document", ""),
    (b"\xd0\xcf\x11\xe0\xa1\xb1\x1a\xe1", "an old Microsoft Office document (.xls/.doc)", ""),
    (b"\x7fELF", "ELF executable", ""),
    (b"MZ", "", ""),  # Windows executable: checked below
    (b"SQLite format 3\x00", "SQLite database", ""),
    (b"\x93NUMPY", "numpy .npy array", ""),
    (b"\x89HDF\r\n\x1a\n", "HDF5 file", ""),
    (b"CDF\x01", "netCDF file", ""),
    (b"CDF\x02", "netCDF file", ""),
    (b"OggS", "Ogg media file", ""),
    (b"ID3", "MP3 audio", ""),
    (b"RIFF", "RIFF media file (WAV/AVI/WebP)", ""),
)

_TEXT_EXPECTED = "a text log: CSV/TSV or NMEA 0183 (UTF-8, UTF-16 or Windows-1251)"
# Bytes that never occur in a text log (controls other than tab, LF, VT, FF, CR, and DEL).
_CONTROL = np.zeros(256, dtype=bool)
_CONTROL[[b for b in range(32) if b not in (9, 10, 11, 12, 13)]] = True
_CONTROL[127] = True


@dataclass
class Source:
    """A log file read into memory and checked to be text.

    Attributes
    ----------
    path : Path
    data : bytes
        The content as UTF-8 or Windows-1251 bytes (UTF-16 files re-encoded to UTF-8), BOM
        removed.
    encoding : str
        What the file was decoded with: ``"utf-8"``, ``"cp1251"``, ``"utf-16-le"``,
        ``"utf-16-be"``.
    text : str
        `data` decoded.
    """

    path: Path
    data: bytes
    encoding: str
    _lines: list[str] | None = field(default=None, repr=False)
    _bounds: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)

    @property
    def codec(self) -> str:
        """The codec of `data` (``"utf-8"`` or ``"cp1251"``)."""
        return "cp1251" if self.encoding == "cp1251" else "utf-8"

    @cached_property
    def text(self) -> str:
        """`data` decoded (on first use: the fast paths read the bytes)."""
        return self.data.decode(self.codec, errors="replace")

    @property
    def lines(self) -> list[str]:
        """``text.splitlines()``: the physical lines, numbered from 1 by their index + 1."""
        if self._lines is None:
            self._lines = self.text.splitlines()
        return self._lines

    @cached_property
    def plain_breaks(self) -> bool:
        """True when ``\\n`` (optionally after ``\\r``) is the only line break in the text.

        Then the byte offsets of ``\\n`` give exactly the lines of ``str.splitlines``; the
        vectorised paths need it, and fall back to the line-by-line path otherwise.
        """
        d = self.data
        if not d:
            return True
        if any(c in d for c in (b"\x0b", b"\x0c", b"\x1c", b"\x1d", b"\x1e")):
            return False
        if self.encoding != "cp1251" and (
            (b"\xc2" in d and b"\xc2\x85" in d)
            or (b"\xe2" in d and (b"\xe2\x80\xa8" in d or b"\xe2\x80\xa9" in d))
        ):
            return False
        n_cr = d.count(b"\r")
        return n_cr == 0 or n_cr == d.count(b"\r\n")

    @cached_property
    def buf(self) -> np.ndarray:
        """`data` as a read-only uint8 array (no copy)."""
        return np.frombuffer(self.data, dtype=np.uint8)

    @cached_property
    def newlines(self) -> np.ndarray:
        """Byte offsets of every ``\\n``."""
        return np.flatnonzero(self.buf == 10)

    @cached_property
    def n_lines(self) -> int:
        """Physical lines (as ``len(text.splitlines())`` when :attr:`plain_breaks`)."""
        if self._lines is not None or not self.plain_breaks:
            return len(self.lines)
        nl = self.newlines
        return int(nl.size + (1 if self.data and self.data[-1:] != b"\n" else 0))

    def line_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Start and end byte offsets of each physical line (end excludes ``\\r\\n``/``\\n``).

        Only valid when :attr:`plain_breaks`. The arrays are shared: do not modify them.
        """
        if self._bounds is None:
            self._bounds = self._line_bounds()
        return self._bounds

    def _line_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        nl = self.newlines
        n = self.n_lines
        starts = np.empty(n, dtype=np.int64)
        starts[0] = 0
        starts[1:] = nl[: n - 1] + 1
        ends = np.empty(n, dtype=np.int64)
        ends[: nl.size] = nl[:n]
        if n > nl.size:
            ends[-1] = len(self.data)
        if b"\r" in self.data:
            has_cr = (ends > starts) & (self.buf[np.maximum(ends - 1, 0)] == 13)
            ends = ends - has_cr
        return starts, ends

    def head_lines(self, k: int) -> list[str]:
        """The first `k` physical lines, without splitting the whole text when it is long."""
        if self._lines is not None or not self.plain_breaks:
            return self.lines[:k]
        out: list[bytes] = []
        pos = 0
        data = self.data
        while len(out) < k and pos <= len(data):
            nl = data.find(b"\n", pos)
            if nl < 0:
                if pos < len(data):
                    out.append(data[pos:])
                break
            out.append(data[pos:nl])
            pos = nl + 1
        return [b.decode(self.codec, errors="replace").rstrip("\r") for b in out]


def load(path) -> Source:
    """Read `path`, refuse what is not a text log, decode it.

    Raises
    ------
    LogFormatError
        Unreadable or empty file; a compressed file or archive; an image, PDF or other
        binary file; a line longer than :data:`MAX_LINE_CHARS`.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise LogFormatError(path, None, f"cannot read the file: {exc.strerror}") from exc
    if not data or data.isspace():
        raise LogFormatError(
            path, None, "empty file", expected="a header and data rows or NMEA", code="empty_file"
        )
    data, encoding = _utf16(path, data)
    _refuse_binary(path, data)
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    if data.isascii():
        encoding = encoding or "utf-8"
    else:
        try:
            data.decode("utf-8")
            encoding = encoding or "utf-8"
        except UnicodeDecodeError:
            encoding = "cp1251"  # Russian Excel exports are Windows-1251.
    src = Source(path, data, encoding)
    _refuse_long_lines(src)
    return src


def _utf16(path: Path, data: bytes) -> tuple[bytes, str | None]:
    """UTF-16 (BOM, or the NUL pattern of UTF-16 ASCII) → UTF-8 bytes and the encoding."""
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        codec = "utf-16-le" if data[:2] == b"\xff\xfe" else "utf-16-be"
        body = data[2:]
    else:
        head = data[:4096]
        if len(head) < 4 or head.count(0) < len(head) // 4:
            return data, None
        even, odd = head[0::2], head[1::2]
        if odd.count(0) > 0.9 * len(odd) and even.count(0) < 0.1 * len(even):
            codec, body = "utf-16-le", data
        elif even.count(0) > 0.9 * len(even) and odd.count(0) < 0.1 * len(odd):
            codec, body = "utf-16-be", data
        else:
            return data, None
    try:
        text = body.decode(codec)
    except UnicodeDecodeError as exc:
        line = body[: exc.start].decode(codec, errors="replace").count("\n") + 1
        raise LogFormatError(
            path,
            line,
            f"a {codec.upper()} text file with an invalid byte sequence at byte {exc.start}",
            expected="valid UTF-16 text, or save the log as UTF-8",
        ) from None
    return text.encode("utf-8"), codec


def _refuse_binary(path: Path, data: bytes) -> None:
    for magic, what, todo in _MAGIC:
        if not data.startswith(magic):
            continue
        if magic == b"BM" and not (len(data) > 14 and data[6:10] == b"\x00\x00\x00\x00"):
            continue
        if magic == b"MZ" and b"\x00" not in data[:64]:
            continue
        what = what or ("BMP image" if magic == b"BM" else "Windows executable")
        if todo:
            raise LogFormatError(
                path,
                1,
                f"{what}: {todo}",
                expected=_TEXT_EXPECTED,
                code="compressed",
                params={"what": what, "archive": "archive" in what},
            )
        raise LogFormatError(
            path,
            1,
            f"not a text log (looks like {what})",
            expected=_TEXT_EXPECTED,
            code="binary_file",
            params={"what": what},
        )
    head = np.frombuffer(data[:65536], dtype=np.uint8)
    nul = np.flatnonzero(head == 0)
    if nul.size:
        at = int(nul[0])
        raise LogFormatError(
            path,
            data[:at].count(b"\n") + 1,
            f"not a text log (NUL byte at byte {at}: a binary file)",
            expected=_TEXT_EXPECTED,
            code="binary_nul",
            params={"byte": at},
        )
    ctrl = np.flatnonzero(_CONTROL[head])
    if ctrl.size > max(8, head.size // 100):
        at = int(ctrl[0])
        raise LogFormatError(
            path,
            data[:at].count(b"\n") + 1,
            f"not a text log ({ctrl.size} control bytes in the first {head.size} bytes, "
            f"the first 0x{int(head[at]):02x} at byte {at}: a binary file)",
            expected=_TEXT_EXPECTED,
            code="binary_control",
            params={"byte": at},
        )


def _refuse_long_lines(src: Source) -> None:
    if len(src.data) <= MAX_LINE_CHARS:
        return
    if src.plain_breaks:
        nl = src.newlines
        gaps = np.diff(nl, prepend=-1, append=len(src.data))
        if int(gaps.max()) - 1 <= MAX_LINE_CHARS:
            return
        starts, ends = src.line_bounds()
        lengths = ends - starts
        long = np.flatnonzero(lengths > MAX_LINE_CHARS)
        if not long.size:
            return
        i = int(long[0])
        # lengths in bytes; count characters of that line
        n = len(src.data[starts[i] : ends[i]].decode(src.codec, errors="replace"))
        if n <= MAX_LINE_CHARS:
            return
    else:
        hits = [(i, len(s)) for i, s in enumerate(src.lines) if len(s) > MAX_LINE_CHARS]
        if not hits:
            return
        i, n = hits[0]
    raise LogFormatError(
        src.path,
        i + 1,
        f"a line of {n} characters",
        expected=f"a text log with lines of at most {MAX_LINE_CHARS} characters",
    )


def check_time(path, t: np.ndarray, line_of: np.ndarray, max_gap_s: float | None, what: str):
    """Refuse time that is not strictly increasing, or has a step above `max_gap_s`."""
    if t.size < 2:
        return
    dt = np.diff(t)
    bad = np.flatnonzero(~(dt > 0))
    if bad.size:
        i = int(bad[0])
        prev_line, this_line = int(line_of[i]), int(line_of[i + 1])
        if dt[i] == 0:
            msg = f"{what}: duplicated time {t[i + 1]:.6g} s (same as line {prev_line})"
        else:
            msg = f"{what}: time {t[i + 1]:.6g} s goes back from {t[i]:.6g} s (line {prev_line})"
        raise LogFormatError(
            path,
            this_line,
            msg,
            expected="strictly increasing time",
            code="time_duplicated" if dt[i] == 0 else "time_backwards",
            params={
                "what": what,
                "t_s": float(t[i + 1]),
                "prev_t_s": float(t[i]),
                "prev_line": prev_line,
            },
        )
    if max_gap_s is not None:
        gaps = np.flatnonzero(dt > max_gap_s)
        if gaps.size:
            i = int(gaps[0])
            raise LogFormatError(
                path,
                int(line_of[i + 1]),
                f"{what}: gap of {dt[i]:.6g} s after line {int(line_of[i])}",
                expected=f"time steps of at most max_gap_s = {max_gap_s:g} s",
                code="time_gap",
                params={
                    "what": what,
                    "gap_s": float(dt[i]),
                    "prev_line": int(line_of[i]),
                    "max_gap_s": max_gap_s,
                },
            )


def error_dict(exc: LogFormatError) -> dict:
    """The fields of a :class:`LogFormatError` for JSON."""
    return {
        "message": exc.message,
        "line": exc.line,
        "expected": exc.expected,
        "text": str(exc),
        "code": exc.code,
        "params": dict(exc.params),
    }
