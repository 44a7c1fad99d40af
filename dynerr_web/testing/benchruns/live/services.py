"""Writes of live runs: start, append a chunk to the journal, stop, finish, the certain verdict.

Every path that receives a stream — the HTTP append API, the UDP/TCP listener — writes
through :func:`live_chunk_append`, which is idempotent on ``(run, stream, seq)``: the next
``seq`` is stored; a ``seq`` already stored with the same bytes is acknowledged again (a
sender that lost the acknowledgement resends it) and stored once; with other bytes it is
refused (``seq_conflict``); a ``seq`` beyond the next one is refused with the one expected
(``seq_gap``), so the journal never has a hole. :func:`live_run_finish` makes the journal an
ordinary run: the chunks of each stream, in ``seq`` order, are the bytes of its log, given to
:func:`~dynerr_web.testing.benchruns.services.create.bench_run_create` exactly as an upload
(same checks, SHA-256, storage and analysis), so the result recomputed offline from the stored
log is the run's result.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Any

import numpy as np
from django.core.exceptions import PermissionDenied, ValidationError
from django.core.files.base import ContentFile
from django.db import IntegrityError, transaction
from django.utils import timezone
from django.utils.translation import gettext as _

from analysis import sequential as asequential
from analysis.errors import AnalysisError
from dynerr_web.core import roles
from dynerr_web.core.audit import audit_context
from dynerr_web.core.events import notify
from dynerr_web.lab.benches.models import Bench
from dynerr_web.lab.seastates.models import BenchProgram, SeaStateProfile
from dynerr_web.registry.models import Device

from ..services.create import bench_run_create
from ..services.options import run_options
from .models import MAX_LOSSES, LiveChunk, LiveRun, LiveState, Stream, Transport

__all__ = [
    "MAX_CHUNK_BYTES",
    "ChunkReceipt",
    "LiveRefusal",
    "StreamCounts",
    "live_chunk_append",
    "live_decision",
    "live_next_seq",
    "live_run_count_stream",
    "live_run_finish",
    "live_run_record_verdict",
    "live_run_start",
    "live_run_stop",
    "stream_bytes",
]

#: Largest chunk accepted, bytes (a second of 100 Hz NMEA is about 4 KiB).
MAX_CHUNK_BYTES = 1 << 20

#: Who may start, feed and stop a live run: the lab's operators and leads.
LIVE_WRITERS = roles.QA


@dataclass(frozen=True)
class ChunkReceipt:
    """What a sender is told about its chunk: stored (or already stored: ``duplicate``),
    its SHA-256 and size, and the ``next_seq`` the stream expects."""

    stream: str
    seq: int
    size: int
    sha256: str
    duplicate: bool
    next_seq: int

    def to_dict(self) -> dict:
        return {
            "stream": self.stream,
            "seq": self.seq,
            "size": self.size,
            "sha256": self.sha256,
            "duplicate": self.duplicate,
            "next_seq": self.next_seq,
        }


@dataclass(frozen=True)
class StreamCounts:
    """What the transport did to the lines a chunk carries (the listener's count of the tag
    block's ``n:``): ``lost`` lines never received (a gap in n), ``duplicates`` repeats
    dropped, ``reordered`` lines put back in order, ``gaps`` where lines were lost
    (``{"source", "after_n", "missing", "at"}``, ``at`` the ISO instant of the line after)."""

    lost: int = 0
    duplicates: int = 0
    reordered: int = 0
    gaps: tuple[dict, ...] = ()

    def __bool__(self) -> bool:
        return bool(self.lost or self.duplicates or self.reordered or self.gaps)

    def __add__(self, other: StreamCounts) -> StreamCounts:
        return StreamCounts(
            self.lost + other.lost,
            self.duplicates + other.duplicates,
            self.reordered + other.reordered,
            self.gaps + other.gaps,
        )


class LiveRefusal(ValidationError):
    """A refused chunk: its ``code`` and the numbers a sender needs (``live_params``:
    ``expected_seq``…, the API's 409 body)."""

    def __init__(self, text: str, *, code: str, live_params: dict) -> None:
        super().__init__(text, code=code)
        self.live_params = live_params


def _refuse(code: str, text: str, **params) -> LiveRefusal:
    return LiveRefusal(text, code=code, live_params=params)


def _check_writer(user) -> None:
    if not roles.has_role(user, LIVE_WRITERS):
        raise PermissionDenied(_("Only the lab's operators and leads may feed or stop a live run."))


def live_run_start(
    *,
    device: Device,
    bench: Bench,
    operator,
    program: BenchProgram | None = None,
    profile: SeaStateProfile | None = None,
    heading: bool | None = None,
    params: dict | None = None,
    source: str = "",
    decision: dict | None = None,
) -> LiveRun:
    """Open a live run: the journal accepts chunks from now on.

    Parameters
    ----------
    device, bench, program, profile, heading, params
        As for :func:`~dynerr_web.testing.benchruns.services.create.bench_run_create` (one of
        program or profile; the options checked by :class:`analysis.options.AnalysisOptions`).
    operator : User
        A QA operator, lead or admin; the run's operator.
    source : str, optional
        The IEC 61162-450 source identifier (tag block ``s:``, e.g. ``"GY0001"``) whose UDP or
        TCP sentences are this run's ``log`` stream; unique among recording runs.
    decision : dict, optional
        The tolerance the run may stop on (:func:`live_decision`'s keywords:
        ``sigma_limit_deg``, ``mean_limit_deg``, ``k``, ``rule``, ``duration_s``), fixed here,
        before any sample, with its sequential design and fingerprint. None: no early stop.

    Raises
    ------
    PermissionDenied
        Not an operator or lead.
    ValidationError
        ``program_or_profile_required``, ``program_bench_mismatch``, ``source_in_use``,
        ``decision_invalid`` or an option's code.
    """
    _check_writer(operator)
    if program is not None:
        if program.bench_id != bench.pk:
            raise ValidationError(
                _("Program %(p)s was made for bench %(b)s.")
                % {"p": program.code, "b": program.bench.code},
                code="program_bench_mismatch",
            )
        profile = program.profile
    if profile is None:
        raise ValidationError(
            _("Name the program or the sea-state profile the bench runs."),
            code="program_or_profile_required",
        )
    options = run_options(params)
    if heading is None:
        heading = device.device_model.device_type.is_heading
    source = (source or "").strip()
    fixed = live_decision(program=program, params=params, **decision) if decision else {}
    with transaction.atomic(), audit_context(actor=operator):
        if source and LiveRun.objects.filter(state=LiveState.RECORDING, source=source).exists():
            raise ValidationError(
                _("Source %(s)s already feeds a recording run.") % {"s": source},
                code="source_in_use",
            )
        live = LiveRun(
            device=device,
            bench=bench,
            program=program,
            profile=profile,
            heading=heading,
            params=options.to_params(),
            operator=operator,
            source=source,
            decision=fixed,
        )
        live.full_clean()
        live.save()
    return live


def live_decision(
    *,
    sigma_limit_deg: float,
    mean_limit_deg: float | None = None,
    k: float = 2.0,
    rule: str = "guarded",
    duration_s: float | None = None,
    program: BenchProgram | None = None,
    params: dict | None = None,
) -> dict:
    """The stored form of a live run's stopping rule: the tolerance and the
    :func:`analysis.sequential.design_sequential` design of a run of `duration_s` (default the
    program's duration), with the design's fingerprint (docs/architecture/sequential.md).

    Raises
    ------
    ValidationError
        ``decision_invalid``: the design refuses the values (its message says which).
    """
    if duration_s is None and program is not None:
        duration_s = float(program.duration_s)
    try:
        if duration_s is None:
            raise AnalysisError("name the planned duration_s of the run (no program given)")
        terms: dict[str, Any] = {
            "k": float(k),
            "sigma_limit": float(sigma_limit_deg),
            "mean_limit": None if mean_limit_deg is None else float(mean_limit_deg),
            "rule": rule,
            "program": program.to_analysis() if program is not None else None,
        }
        design = asequential.design_sequential(float(duration_s), **terms)
        # nor before the record resolves the band the certificate assesses (its
        # record_length condition): a run stopped earlier could not be certified
        need = _resolution_need_s(program, params or {})
        if need > design.min_duration_s:
            design = asequential.design_sequential(float(duration_s), min_duration_s=need, **terms)
    except (AnalysisError, TypeError, ValueError) as err:
        raise ValidationError(
            _("The stopping rule cannot be fixed: %(e)s") % {"e": err}, code="decision_invalid"
        ) from err
    return {
        "sigma_limit_deg": design.sigma_limit,
        "mean_limit_deg": design.mean_limit,
        "k": design.k,
        "rule": design.rule,
        "duration_s": design.duration_s,
        "design": design.to_dict(),
        "fingerprint": design.fingerprint,
    }


def _resolution_need_s(program: BenchProgram | None, params: dict | None) -> float:
    """The shortest record whose spectral resolution, with the run's options, resolves the
    lower edge of the program's motion band, s (0: the band starts at 0 Hz, or the options
    fix the resolution, which then does not grow with the record). The default estimators'
    resolution scales as 1/T (a fixed lag or segment fraction), so it is measured once on a
    200 s record and scaled."""
    if program is None or not program.profile.band_lo_hz:
        return 0.0
    options = run_options(params)
    if options.resolution_hz or options.max_lag_s or options.nperseg:
        return 0.0
    from analysis.spectral import evaluate

    fs, t_ref = 10.0, 200.0
    rng = np.random.default_rng(0)
    x = rng.standard_normal(int(fs * t_ref))
    ev = evaluate(x, x + 0.1 * rng.standard_normal(x.size), fs, **options.engine_kwargs())
    return t_ref * float(ev.resolution_hz) / float(program.profile.band_lo_hz)


def live_next_seq(*, live: LiveRun, stream: str = Stream.LOG) -> int:
    """The ``seq`` the stream expects next (0 for an empty stream)."""
    last = (
        LiveChunk.objects.filter(live_id=live.pk, stream=stream)
        .order_by("-seq")
        .values_list("seq", flat=True)
        .first()
    )
    return 0 if last is None else int(last) + 1


def live_chunk_append(
    *,
    live: LiveRun,
    seq: int,
    data: bytes,
    stream: str = Stream.LOG,
    transport: str = Transport.HTTP,
    user=None,
    counts: StreamCounts | None = None,
) -> ChunkReceipt:
    """Append one chunk to the live run's journal (idempotent on ``(run, stream, seq)``).

    Parameters
    ----------
    live : LiveRun
        A recording run.
    seq : int
        The chunk's number in its stream, from 0, without holes.
    data : bytes
        The bytes as received (1 byte to :data:`MAX_CHUNK_BYTES`).
    stream : {"log", "bench_log"}
    transport : {"http", "udp", "tcp"}
    user : User, optional
        Who sends (an operator or lead); the run's operator for the listener.
    counts : StreamCounts, optional
        The listener's count of what the transport lost, repeated or reordered up to these
        lines, added to the run's counts in the same transaction as the chunk (once: not
        for a resend already stored).

    Returns
    -------
    ChunkReceipt
        ``duplicate=True`` for a chunk already stored with the same bytes.

    Raises
    ------
    PermissionDenied
        `user` is not an operator or lead.
    ValidationError
        With ``live_params`` for the API: ``not_recording`` (state), ``unknown_stream``,
        ``empty_chunk``, ``chunk_too_large`` (limit), ``seq_gap`` (``expected_seq``),
        ``seq_conflict`` (``expected_seq``, ``sha256`` of the stored chunk).
    """
    actor = user if user is not None else live.operator
    _check_writer(actor)
    if stream not in Stream.values:
        raise _refuse(
            "unknown_stream",
            _("Unknown stream %(s)s: expected log or bench_log.") % {"s": stream},
            streams=list(Stream.values),
        )
    data = bytes(data)
    if not data:
        raise _refuse("empty_chunk", _("The chunk is empty."))
    if len(data) > MAX_CHUNK_BYTES:
        raise _refuse(
            "chunk_too_large",
            _("The chunk has %(n)d bytes; at most %(max)d are taken at once.")
            % {"n": len(data), "max": MAX_CHUNK_BYTES},
            max_bytes=MAX_CHUNK_BYTES,
        )
    seq = int(seq)
    digest = hashlib.sha256(data).hexdigest()
    try:
        with transaction.atomic(), audit_context(actor=actor):
            locked = LiveRun.objects.select_for_update().get(pk=live.pk)
            if locked.state != LiveState.RECORDING:
                raise _refuse(
                    "not_recording",
                    _("Live run %(id)s is %(state)s: it takes no more samples.")
                    % {"id": locked.pk, "state": locked.get_state_display()},
                    state=locked.state,
                )
            expected = live_next_seq(live=locked, stream=stream)
            if seq < expected:
                return _repeat(locked, stream, seq, digest, expected)
            if seq > expected:
                raise _refuse(
                    "seq_gap",
                    _("Chunk %(seq)d would leave a gap: the stream expects %(exp)d.")
                    % {"seq": seq, "exp": expected},
                    expected_seq=expected,
                )
            LiveChunk(
                live=locked,
                stream=stream,
                seq=seq,
                data=data,
                size=len(data),
                sha256=digest,
                transport=transport,
            ).save()
            if counts:
                _add_counts(locked, counts)
    except IntegrityError:
        # Another request stored this seq between our read and our insert: answer as a repeat.
        return _repeat(live, stream, seq, digest, live_next_seq(live=live, stream=stream))
    return ChunkReceipt(stream, seq, len(data), digest, False, seq + 1)


def _add_counts(locked: LiveRun, counts: StreamCounts) -> None:
    """Add `counts` to the locked run (inside its transaction)."""
    room = max(MAX_LOSSES - len(locked.losses or []), 0)
    locked.losses = [*(locked.losses or []), *[dict(g) for g in counts.gaps[:room]]]
    locked.lines_lost += int(counts.lost)
    locked.duplicates_dropped += int(counts.duplicates)
    locked.lines_reordered += int(counts.reordered)
    locked.save(update_fields=["lines_lost", "duplicates_dropped", "lines_reordered", "losses"])


def live_run_count_stream(*, live: LiveRun, counts: StreamCounts) -> bool:
    """Add the listener's `counts` to a recording run when no new line comes with them
    (only repeats arrived). Returns False (nothing changed) once the run stopped."""
    if not counts:
        return False
    with transaction.atomic(), audit_context(actor=live.operator):
        locked = LiveRun.objects.select_for_update().get(pk=live.pk)
        if locked.state != LiveState.RECORDING:
            return False
        _add_counts(locked, counts)
    return True


def _repeat(live: LiveRun, stream: str, seq: int, digest: str, expected: int) -> ChunkReceipt:
    stored = LiveChunk.objects.get(live_id=live.pk, stream=stream, seq=seq)
    if stored.sha256 != digest:
        raise _refuse(
            "seq_conflict",
            _("Chunk %(seq)d was received before with other bytes; the stream expects %(exp)d.")
            % {"seq": seq, "exp": expected},
            expected_seq=expected,
            sha256=stored.sha256,
        )
    return ChunkReceipt(stream, seq, stored.size, digest, True, expected)


def stream_bytes(*, live: LiveRun, stream: str = Stream.LOG, after_seq: int = -1) -> bytes:
    """The stream's bytes so far (the chunks after `after_seq`, in ``seq`` order)."""
    rows = (
        LiveChunk.objects.filter(live_id=live.pk, stream=stream, seq__gt=after_seq)
        .order_by("seq")
        .values_list("data", flat=True)
    )
    return b"".join(bytes(r) for r in rows)


def _log_name(live: LiveRun, stream: str, data: bytes) -> str:
    head = data.lstrip()[:1]
    nmea = head in (b"$", b"!") or (head[:1].isdigit() and b" $" in data[:80])
    return f"live-{live.pk}-{stream.replace('_', '-')}.{'nmea' if nmea else 'csv'}"


def live_run_stop(*, live: LiveRun, user, reason: str = "") -> LiveRun:
    """The operator (or the bench controller) stops the run: no more chunks, then
    :func:`live_run_finish`. Audited with who and why. A stopped run is returned unchanged.

    Raises
    ------
    PermissionDenied
        `user` is not an operator or lead.
    """
    _check_writer(user)
    reason = (reason or "").strip()[:200] or _("stopped by the operator")
    with transaction.atomic(), audit_context(actor=user, reason=reason):
        locked = LiveRun.objects.select_for_update().get(pk=live.pk)
        if locked.state != LiveState.RECORDING:
            return locked
        locked.stopped_by = user
        locked.stopped_at = timezone.now()
        locked.stop_reason = reason
        locked.save(update_fields=["stopped_by", "stopped_at", "stop_reason"])
        return live_run_finish(live=locked, user=user)


def live_run_finish(*, live: LiveRun, user) -> LiveRun:
    """Turn the journal into a bench run (state ``finished``, ``run`` set, its analysis
    queued), or record why it cannot be one (state ``refused``, ``error``: the reader's or
    the create service's message). The chunks stay either way.

    Each stream up to its last line end is the run's log, byte for byte; the bytes of a line
    cut by the stop are counted in ``cut_bytes`` (they stay in the journal)."""
    received = {s: stream_bytes(live=live, stream=s) for s in Stream.values}
    # A line still arriving when the run stopped is not part of its log (it stays in the
    # journal): the log is the stream up to its last line end.
    logs = {s: data[: data.rfind(b"\n") + 1] for s, data in received.items()}
    cut = sum(len(received[s]) - len(logs[s]) for s in Stream.values)
    with transaction.atomic(), audit_context(actor=user):
        locked = LiveRun.objects.select_for_update().get(pk=live.pk)
        if locked.state != LiveState.RECORDING:
            return locked
        if not logs[Stream.LOG]:
            locked.state = LiveState.REFUSED
            locked.error = _("Nothing was received: there is no log to analyse.")
            locked.save(update_fields=["state", "error"])
            return locked
        bench_log = logs[Stream.BENCH_LOG]
        try:
            with transaction.atomic():
                run = bench_run_create(
                    device=locked.device,
                    bench=locked.bench,
                    operator=locked.operator,
                    log=ContentFile(
                        logs[Stream.LOG], name=_log_name(locked, Stream.LOG, logs[Stream.LOG])
                    ),
                    bench_log=(
                        ContentFile(bench_log, name=_log_name(locked, Stream.BENCH_LOG, bench_log))
                        if bench_log
                        else None
                    ),
                    program=locked.program,
                    profile=locked.profile if locked.program is None else None,
                    heading=locked.heading,
                    params=locked.params,
                    tested_at=locked.created_at,
                )
        except ValidationError as err:
            locked.state = LiveState.REFUSED
            locked.error = " ".join(err.messages)[:4000]
            locked.save(update_fields=["state", "error"])
            return locked
        locked.state = LiveState.FINISHED
        locked.run = run
        locked.cut_bytes = cut
        locked.save(update_fields=["state", "run", "cut_bytes"])
    return locked


def live_run_record_verdict(*, live: LiveRun, verdict: str, look: dict | None = None) -> bool:
    """Record the first certain verdict of the sequential rule (``"pass"`` or ``"fail"``) and
    announce ``run.verdict_certain`` (webhook and e-mail, after the commit) so the bench
    controller can stop the program. `look`: the rule's look that decided
    (``LookState.to_dict()``), kept for the certificate. Returns True when it was recorded now
    (once per run)."""
    if verdict not in ("pass", "fail"):
        return False
    with transaction.atomic(), audit_context(actor=live.operator):
        locked = LiveRun.objects.select_for_update().get(pk=live.pk)
        if locked.verdict:
            return False
        locked.verdict = verdict
        locked.verdict_at = timezone.now()
        locked.sequential = dict(look or {})
        locked.save(update_fields=["verdict", "verdict_at", "sequential"])
        notify("run.verdict_certain", locked)
    return True
