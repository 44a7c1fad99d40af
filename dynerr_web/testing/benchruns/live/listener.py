"""The UDP/TCP listener of live runs (``manage.py bench_listen``).

A bench controller or logger sends NMEA 0183 sentences while the bench runs:

* UDP, IEC 61162-450-style datagrams: the header ``UdPbC\\0``, then lines each with a tag
  block ``\\s:<source>,c:<UNIX time>,n:<count>*hh\\`` before the sentence;
* TCP: lines, with or without such a tag block (a line without one belongs to the source of
  the last tagged line of its connection, or the listener's default source).

The tag block is transport: each sentence is kept as received, after the instant the tag's
``c:`` names written in front of it as a data logger does (``2025-03-01T10:00:00.020000Z
$HEHDT,…``, the prefix :func:`analysis.nmea.parse_logger_prefix` reads), or — without ``c:``
and without a logger stamp of its own — the instant it arrived. Lines are routed to the
recording :class:`~.models.LiveRun` whose ``source`` is the tag's ``s:`` and written to its
journal as one chunk per source every :data:`FLUSH_S` (:func:`~.services.live_chunk_append`:
committed before the next is taken), so a web or worker restart loses nothing. Lines of a
source no run records are counted (``unrouted``), never stored.
"""

from __future__ import annotations

import datetime as dt
import logging
import math
import socketserver
import threading
import time
from collections import defaultdict
from dataclasses import dataclass
from typing import Any, NamedTuple

from django.core.exceptions import ValidationError
from django.db import close_old_connections

from .models import LiveRun, LiveState, Stream, Transport
from .services import (
    MAX_CHUNK_BYTES,
    StreamCounts,
    live_chunk_append,
    live_next_seq,
    live_run_count_stream,
)
from .state import forget_monitor, watch

__all__ = [
    "FLUSH_S",
    "REORDER_S",
    "UDP_HEADER",
    "Listener",
    "ListenerCounts",
    "Tagged",
    "parse_line",
    "parse_tagged",
    "tag_checksum",
]

log = logging.getLogger("dynerr.live")

#: How often the received lines become a chunk of their run's journal, s.
FLUSH_S = 0.25
#: How long a line after a gap in the tag block's ``n:`` waits for the lines of the gap
#: (arriving out of order) before they count as lost, s.
REORDER_S = 0.5
#: Counts of lost lines remembered per source, to tell a late line from a repeat.
LOST_KEPT = 10_000
#: The IEC 61162-450 header of a sentence datagram.
UDP_HEADER = b"UdPbC\x00"


def tag_checksum(body: bytes) -> str:
    """The tag block's checksum: XOR of its bytes between ``\\`` and ``*``, two hex digits."""
    acc = 0
    for b in body:
        acc ^= b
    return f"{acc:02X}"


@dataclass
class ListenerCounts:
    """What the listener received and did with it (lines)."""

    received: int = 0
    stored: int = 0
    unrouted: int = 0
    bad_tag: int = 0
    chunks: int = 0
    refused: int = 0
    lost: int = 0
    duplicates: int = 0
    reordered: int = 0
    late: int = 0

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def _stamp(seconds: float) -> bytes:
    t = dt.datetime.fromtimestamp(seconds, tz=dt.UTC)
    return t.strftime("%Y-%m-%dT%H:%M:%S.%fZ").encode()


def parse_line(line: bytes, *, arrived: float) -> tuple[str | None, bytes | None]:
    """``(source or None, journal line or None)`` of one received line (without its end).

    None as the line: a tag block with a wrong checksum or no sentence after it."""
    tagged = parse_tagged(line, arrived=arrived)
    return tagged.source, tagged.line


class Tagged(NamedTuple):
    """One received line: its source (``s:``), line count (``n:``) and time (``c:``, UNIX
    s) — each None without it — and the line as journaled (None: not taken)."""

    source: str | None
    n: int | None
    line: bytes | None
    c: float | None = None


_NOTHING = Tagged(None, None, None)


def parse_tagged(line: bytes, *, arrived: float) -> Tagged:
    """:func:`parse_line` with the tag block's ``n:`` (None without one, or when it is not a
    count ≥ 0) and ``c:``."""
    line = line.rstrip(b"\r\n")
    if not line.strip():
        return _NOTHING
    source = None
    stamp = None
    count = None
    if line.startswith(b"\\"):
        end = line.find(b"\\", 1)
        if end < 0:
            return _NOTHING
        tag, line = line[1:end], line[end + 1 :]
        body, _, check = tag.partition(b"*")
        if check and check.decode("ascii", "replace").upper() != tag_checksum(body):
            return _NOTHING
        for item in body.split(b","):
            key, _, value = item.partition(b":")
            if key == b"s":
                source = value.decode("ascii", "replace")
            elif key == b"c":
                try:
                    c = float(value)
                except ValueError:
                    return _NOTHING
                stamp = c / 1000.0 if c > 1e11 else c  # seconds, or milliseconds
            elif key == b"n" and value.isdigit():
                count = int(value)
        if not line:
            return _NOTHING
    if line[:1].isdigit():  # a logger's stamp of its own: kept as it is
        return Tagged(source, count, line + b"\r\n", stamp)
    out = _stamp(arrived if stamp is None else stamp) + b" " + line + b"\r\n"
    return Tagged(source, count, out, stamp)


class _Sequence:
    """One source's lines in the order of their tag block's line count ``n:``.

    IEC 61162-450 counts the lines of a source 1…999 and wraps to 1; a sender that counts
    from 0 wraps after 999 to 0 (seen once 0 arrives), and one that counts past 999 never
    wraps. A count is unwrapped by its time ``c:`` when the line is newer than the highest
    seen: to the value of its residue nearest the count the source's rate so far predicts
    (so a gap of any number of periods is counted); else (no ``c:``, or an older line) to the
    nearest value within half a period of the highest seen. Each line is held (:meth:`take`)
    until every line before it was released, or, after a gap, until the line after the gap
    has waited :data:`REORDER_S` (then the lines of the gap are lost); a count already
    released or held is a repeat, dropped (or, for a line of a gap already written, late);
    a count below the highest seen is a reordered line, put in its place."""

    def __init__(self) -> None:
        self.period: int | None = 999
        self.top: int | None = None  # highest unwrapped count seen
        self.top_raw = 0
        self.top_c: float | None = None
        self.first: tuple[int, float] | None = None  # (count, c) of the first timed line
        self.last: int | None = None  # the (unwrapped) count of the last line released
        self.last_raw = 0
        self.held: dict[int, tuple[bytes, float, int]] = {}
        self.lost_recent: set[int] = set()
        self.counts = StreamCounts()

    def _rate(self) -> float | None:
        """Lines per second of ``c:`` so far (None before 1 s and 10 lines of it)."""
        if self.first is None or self.top is None or self.top_c is None:
            return None
        span = self.top_c - self.first[1]
        lines = self.top - self.first[0]
        return lines / span if span >= 1.0 and lines >= 10 else None

    def _unwrap(self, n: int, c: float | None) -> int:
        if n > 999:
            self.period = None
        elif n == 0 and self.period == 999:
            self.period = 1000
        if self.top is None:
            return n
        if self.period is None:
            return self.top + (n - self.top_raw)
        period = self.period
        d = (n - self.top_raw) % period
        rate = self._rate()
        if c is not None and rate is not None and self.top_c is not None and c > self.top_c:
            expected = self.top + (c - self.top_c) * rate
            return self.top + d + period * round((expected - self.top - d) / period)
        return self.top + (d - period if d > period // 2 else d)

    def take(self, n: int, line: bytes, arrived: float, c: float | None = None) -> str:
        """Hold one line; ``"held"``, ``"reordered"``, ``"duplicate"`` or ``"late"``."""
        u = self._unwrap(n, c)
        if u in self.held or (self.last is not None and u <= self.last):
            late = u in self.lost_recent
            if not late:
                self.counts = self.counts + StreamCounts(duplicates=1)
            return "late" if late else "duplicate"
        what = "held"
        if self.top is not None and u < self.top:
            what = "reordered"
            self.counts = self.counts + StreamCounts(reordered=1)
        if self.top is None or u > self.top:
            self.top, self.top_raw = u, n
            if c is not None:
                self.top_c = c
                if self.first is None:
                    self.first = (u, c)
        self.held[u] = (line, arrived, n)
        return what

    def release(self, now: float, *, final: bool = False) -> list[bytes]:
        """The lines that may go to the journal now, in count order (`final`: all of them,
        the gaps before them lost)."""
        out = []
        for u in sorted(self.held):
            line, arrived, raw = self.held[u]
            if self.last is not None and u > self.last + 1:
                if not final and now - arrived < REORDER_S:
                    break
                missing = u - self.last - 1
                gap = {"after_n": self.last_raw, "missing": missing, "at": _iso(line)}
                self.counts = self.counts + StreamCounts(lost=missing, gaps=(gap,))
                self.lost_recent.update(range(max(self.last + 1, u - LOST_KEPT), u))
            del self.held[u]
            out.append(line)
            self.last, self.last_raw = u, raw
        if len(self.lost_recent) > 4 * LOST_KEPT:
            floor = (self.last or 0) - LOST_KEPT
            self.lost_recent = {v for v in self.lost_recent if v > floor}
        return out

    def take_counts(self) -> StreamCounts:
        counts, self.counts = self.counts, StreamCounts()
        return counts


def _iso(line: bytes) -> str:
    """The logger stamp in front of a journal line (``2025-…Z``), or ""."""
    head = line.split(b" ", 1)[0]
    return head.decode("ascii", "replace") if head[:1].isdigit() else ""


def _pieces(data: bytes, limit: int = MAX_CHUNK_BYTES) -> list[bytes]:
    """`data` cut at line ends into chunks of at most `limit` bytes (a line longer than the
    limit is cut where it must)."""
    out = []
    while len(data) > limit:
        cut = data.rfind(b"\n", 0, limit) + 1 or limit
        out.append(data[:cut])
        data = data[cut:]
    if data:
        out.append(data)
    return out


def _address(server: socketserver.BaseServer) -> tuple[str, int]:
    address: Any = server.server_address  # (host, port) of an AF_INET server
    host, port = address[0], address[1]
    return (host.decode() if isinstance(host, (bytes, bytearray)) else str(host), int(port))


class Listener:
    """UDP and TCP servers feeding the journals of recording runs.

    Parameters
    ----------
    host : str
        Address to bind (``127.0.0.1``; ``0.0.0.0`` on a bench network).
    udp_port, tcp_port : int or None
        Ports; 0 picks a free one (tests), None serves no such socket.
    default_source : str
        Source of TCP lines with no tag block on their connection.

    The servers only buffer lines in memory; :meth:`flush` writes them (the flusher thread of
    :meth:`serve_forever`, or a test's own thread).
    """

    def __init__(
        self,
        *,
        host: str = "127.0.0.1",
        udp_port: int | None = None,
        tcp_port: int | None = None,
        default_source: str = "",
    ) -> None:
        self.counts = ListenerCounts()
        self.default_source = default_source
        self._pending: dict[str, bytearray] = defaultdict(bytearray)
        self._pending_lines: dict[str, int] = defaultdict(int)
        self._pending_counts: dict[str, StreamCounts] = defaultdict(StreamCounts)
        self._sequences: dict[str, _Sequence] = {}
        self._lock = threading.Lock()
        self._next_seq: dict[int, int] = {}
        self._state_at: dict[int, float] = {}
        self._servers: list[socketserver.BaseServer] = []
        self._threads: list[threading.Thread] = []
        self._stop = threading.Event()
        listener = self

        class _UDP(socketserver.BaseRequestHandler):
            def handle(self):
                listener.take_datagram(self.request[0], arrived=time.time())

        class _TCP(socketserver.StreamRequestHandler):
            def handle(self):
                source = listener.default_source
                for raw in self.rfile:
                    if not raw.endswith(b"\n"):
                        break  # the connection dropped inside a line: it is not taken
                    source = listener.take_line(raw, arrived=time.time(), default=source)

        class _ThreadingTCP(socketserver.ThreadingTCPServer):
            allow_reuse_address = True
            daemon_threads = True

        self._udp = socketserver.UDPServer((host, udp_port), _UDP) if udp_port is not None else None
        self._tcp = _ThreadingTCP((host, tcp_port), _TCP) if tcp_port is not None else None
        self._servers = [s for s in (self._udp, self._tcp) if s is not None]

    @property
    def udp_address(self) -> tuple[str, int] | None:
        """The bound UDP (host, port), None without UDP."""
        return None if self._udp is None else _address(self._udp)

    @property
    def tcp_address(self) -> tuple[str, int] | None:
        """The bound TCP (host, port), None without TCP."""
        return None if self._tcp is None else _address(self._tcp)

    # ---- receiving (server threads: memory only) ---------------------------------------------

    def take_datagram(self, data: bytes, *, arrived: float) -> None:
        """One UDP datagram: the 61162-450 header (if any) and its lines."""
        if data.startswith(UDP_HEADER):
            data = data[len(UDP_HEADER) :]
        source = self.default_source
        for raw in data.splitlines():
            source = self.take_line(raw, arrived=arrived, default=source)

    def take_line(self, raw: bytes, *, arrived: float, default: str) -> str:
        """Buffer one line for its source; returns the source it belonged to. A line with a
        line count ``n:`` waits in its source's :class:`_Sequence` (order, repeats, gaps);
        one without goes in the order it arrived."""
        source, count, line, c = parse_tagged(raw, arrived=arrived)
        with self._lock:
            if line is None:
                if raw.strip():
                    self.counts.received += 1
                    self.counts.bad_tag += 1
                return default
            self.counts.received += 1
            source = source or default
            if count is None:
                self._pending[source] += line
                self._pending_lines[source] += 1
                return source
            seq = self._sequences.get(source)
            if seq is None:
                seq = self._sequences[source] = _Sequence()
            what = seq.take(count, line, arrived, c)
            if what == "duplicate":
                self.counts.duplicates += 1
            elif what == "late":
                self.counts.late += 1
            elif what == "reordered":
                self.counts.reordered += 1
        return source

    def _release(self, *, final: bool) -> None:
        """Move the lines each source's sequence may release into the pending buffers, with
        what the transport did to them (under the lock)."""
        now = time.time()
        for source, seq in self._sequences.items():
            lines = seq.release(now, final=final)
            for line in lines:
                self._pending[source] += line
            self._pending_lines[source] += len(lines)
            counts = seq.take_counts()
            if counts:
                self.counts.lost += counts.lost
                self._pending_counts[source] = self._pending_counts[source] + counts

    # ---- writing (one thread) -----------------------------------------------------------------

    def flush(self, *, final: bool = False) -> int:
        """Write each source's buffered lines as one chunk of its recording run, with what
        the transport lost, repeated or reordered up to them (:class:`~.services.
        StreamCounts`, stored with the chunk); returns the chunks written. Lines of a source
        no run records are counted and dropped. `final`: the lines held behind a gap go too
        (the gap is lost), as when the listener stops."""
        with self._lock:
            self._release(final=final)
            pending, self._pending = self._pending, defaultdict(bytearray)
            lines, self._pending_lines = self._pending_lines, defaultdict(int)
            counts, self._pending_counts = self._pending_counts, defaultdict(StreamCounts)
        for source in counts:
            pending.setdefault(source, bytearray())
        if not pending:
            return 0
        runs = {
            r.source: r
            for r in LiveRun.objects.filter(
                state=LiveState.RECORDING, source__in=list(pending)
            ).select_related("operator")
        }
        written = 0
        todo = list(pending.items())
        try:
            while todo:
                source, data = todo[0]
                live = runs.get(source)
                told = counts.get(source) or StreamCounts()
                if live is None:
                    self.counts.unrouted += lines[source]
                elif not data:
                    live_run_count_stream(live=live, counts=told)  # only repeats came
                else:
                    pieces = _pieces(bytes(data))
                    # the counts go with the last piece: stored once, with the lines after them
                    done = [
                        self._append(live, p, told if k == len(pieces) - 1 else None)
                        for k, p in enumerate(pieces)
                    ]
                    if all(done):
                        self.counts.stored += lines[source]
                        written += len(pieces)
                    else:
                        self.counts.refused += lines[source]
                todo.pop(0)
                counts.pop(source, None)
        finally:
            # a database outage: what was not written goes back in front of what came since
            with self._lock:
                for source, data in todo:
                    self._pending[source] = bytearray(data) + self._pending[source]
                    self._pending_lines[source] += lines[source]
                for source, told in counts.items():
                    self._pending_counts[source] = told + self._pending_counts[source]
            self.counts.chunks += written
        return written

    def _append(self, live: LiveRun, data: bytes, counts: StreamCounts | None = None) -> bool:
        for _attempt in range(3):
            seq = self._next_seq.get(live.pk)
            if seq is None:
                seq = live_next_seq(live=live, stream=Stream.LOG)
            try:
                receipt = live_chunk_append(
                    live=live,
                    seq=seq,
                    data=data,
                    stream=Stream.LOG,
                    transport=Transport.UDP,
                    counts=counts,
                )
            except ValidationError as err:
                if err.code in ("seq_gap", "seq_conflict"):
                    self._next_seq.pop(live.pk, None)  # another writer: read it again
                    continue
                log.warning("live run %s refused %d bytes: %s", live.pk, len(data), err.messages)
                return False
            self._next_seq[live.pk] = receipt.next_seq
            if receipt.duplicate:
                continue  # our seq was another writer's chunk: ours goes after it
            return True
        return False

    def watch_verdicts(self, min_interval_s: float = 1.0) -> int:
        """The state of every recording run, whatever feeds it (this listener, or the HTTP
        append API alone), at most once per `min_interval_s`; a certain verdict is recorded
        and announced (``run.verdict_certain``) even when no page is open. The monitors of
        runs that stopped are dropped. Returns the runs watched now."""
        now = time.monotonic()
        watched = 0
        recording = set()
        for live in LiveRun.objects.filter(state=LiveState.RECORDING).select_related(
            "device__device_model__device_type", "program", "profile", "operator"
        ):
            recording.add(live.pk)
            if now - self._state_at.get(live.pk, -math.inf) < min_interval_s:
                continue
            self._state_at[live.pk] = now
            if live.verdict:
                continue  # recorded once; the page's own poll still shows the state
            try:
                watch(live)
            except Exception:  # one run's trouble does not stop the others being watched
                log.exception("live run %s: its state failed", live.pk)
            watched += 1
        for pk in set(self._state_at) - recording:
            self._state_at.pop(pk, None)
            self._next_seq.pop(pk, None)
            forget_monitor(pk)
        return watched

    # ---- running ------------------------------------------------------------------------------

    def start(self) -> None:
        """Serve every socket on a thread of its own (returns at once)."""
        for server in self._servers:
            t = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.1})
            t.daemon = True
            t.start()
            self._threads.append(t)

    def serve_forever(self, *, flush_s: float = FLUSH_S) -> None:
        """Serve and flush every `flush_s` until :meth:`shutdown`."""
        self.start()
        try:
            while not self._stop.wait(flush_s):
                close_old_connections()
                try:
                    self.flush()
                    self.watch_verdicts()
                except Exception:  # a database outage: keep the lines, try again
                    log.exception("live listener: flush failed; retrying")
        finally:
            self.shutdown()
            self.flush(final=True)

    def shutdown(self) -> None:
        self._stop.set()
        for server in self._servers:
            server.shutdown()
            server.server_close()
        self._servers = []
