"""The state of a live run: σ, its interval and ν, the motion check, the PSD so far and the
sequential decision, from the samples received so far.

:func:`live_state` is the one function the live page, its JSON and the listener read. Its
samples are the journal read by the same readers and pairing as an upload
(:func:`live_samples`: :func:`~dynerr_web.testing.benchruns.services.uploads.read_pair`), so
the last state of a short run is, number for number, the result the worker computes from the
stored log. A record longer than :data:`FULL_SAMPLES` is followed by a
:class:`analysis.incremental.RunningWelch` (each second costs the new samples, not the
record: :class:`LiveMonitor`); its final result is still the worker's on the whole log.

A two-stream record (a device log, NMEA from the listener say, and its bench log) is
paired as it arrives (:class:`_LivePairing`, :class:`analysis.incremental.StreamPairing`):
each state reads only the lines appended since the last one, and its sequential rule and,
beyond :data:`FULL_SAMPLES`, its σ are the pairing's, the same whatever the chunks were.

The sequential state comes from :class:`analysis.sequential.SequentialMonitor` on the
design stored in ``LiveRun.decision`` when the run was opened (:func:`_sequential`); a run
opened with no tolerance is ``continue`` to its end. A record the upload's reader would
refuse (a hole in time) is ``refused``, with no verdict. :func:`stream_findings` states what
the transport lost, repeated or reordered.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import math
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from django.utils.translation import gettext as _
from django.utils.translation import ngettext

from analysis import readers
from analysis import sequential as asequential
from analysis._engine import _welch_segment
from analysis.display import log_bin
from analysis.errors import AnalysisError
from analysis.incremental import RunningWelch, StreamPairing
from analysis.options import AnalysisOptions
from analysis.prepare import _pick
from analysis.spectral import evaluate_pair
from dynerr_web.rawfiles import parsecache

from ..services.analyse import _motion_check
from ..services.options import _quantity
from ..services.uploads import read_pair
from .models import LiveChunk, LiveRun, Stream
from .services import _log_name, live_run_record_verdict

__all__ = [
    "FULL_SAMPLES",
    "SEQUENTIAL_LABELS",
    "LiveMonitor",
    "LiveState",
    "forget_monitor",
    "live_samples",
    "live_state",
    "monitor_for",
    "stream_findings",
    "transport_counts",
    "watch",
]

#: Up to this many samples every state is the full evaluation of the record so far.
FULL_SAMPLES = 1 << 14

#: How the page names the sequential state.
SEQUENTIAL_LABELS = {"continue": "continue", "pass": "pass — certain", "fail": "fail — certain"}

#: Points of the PSD sent to the page (log-binned, area kept).
PSD_BINS_PER_DECADE = 20


@dataclass(frozen=True)
class LiveState:
    """What the live page shows (``to_dict()`` is its JSON).

    ``sigma_deg``, ``sigma_ci95_deg`` (95 % interval), ``dof_sigma`` (ν), ``mean_deg``;
    ``estimate`` — ``"full"`` (:func:`analysis.spectral.evaluate` on the record so far) or
    ``"incremental"`` (:class:`analysis.incremental.RunningWelch`) or ``"waiting"`` (too few
    samples yet, ``message`` says why); ``motion`` (the program's motion check, as the
    worker's ``motion_check``: ``valid``, ``status``, ``message``…); ``psd`` (``f_hz``,
    ``psd_deg2_per_hz``); ``sequential`` (``verdict`` ``"continue" | "pass" | "fail"``,
    ``certain``, ``reason``, ``label``); ``refusal`` (``code``, ``text``): the record so far
    is refused as an upload of its bytes would be (a hole in time: ``estimate="refused"``,
    no sequential verdict), else None.
    """

    n: int
    fs_hz: float | None
    duration_s: float
    estimate: str
    sigma_deg: float | None = None
    sigma_ci95_deg: tuple[float | None, float | None] = (None, None)
    dof_sigma: float | None = None
    mean_deg: float | None = None
    motion: dict | None = None
    psd: dict = field(default_factory=dict)
    sequential: dict = field(default_factory=dict)
    message: str = ""
    computed_in_s: float = 0.0
    refusal: dict | None = None

    def to_dict(self) -> dict:
        return {
            "n": self.n,
            "fs_hz": self.fs_hz,
            "duration_s": self.duration_s,
            "estimate": self.estimate,
            "sigma_deg": _num(self.sigma_deg),
            "sigma_ci95_deg": [_num(v) for v in self.sigma_ci95_deg],
            "dof_sigma": _num(self.dof_sigma),
            "mean_deg": _num(self.mean_deg),
            "motion": self.motion,
            "psd": self.psd,
            "sequential": self.sequential,
            "message": self.message,
            "computed_in_s": self.computed_in_s,
            "refusal": self.refusal,
        }


def _num(v):
    return None if v is None or not math.isfinite(float(v)) else float(v)


def _psd(f, G) -> dict:
    f = np.asarray(f, dtype=float)
    G = np.asarray(G, dtype=float)
    keep = f > 0
    if keep.sum() < 2:
        return {"f_hz": [], "psd_deg2_per_hz": []}
    fc, Gb = log_bin(f[keep], G[keep], PSD_BINS_PER_DECADE)
    return {"f_hz": [float(v) for v in fc], "psd_deg2_per_hz": [float(v) for v in Gb]}


def transport_counts(live: LiveRun) -> dict:
    """What the transport lost, repeated or reordered (the listener's count of the tag
    block's ``n:``): the state JSON's ``transport``."""
    return {
        "lines_lost": live.lines_lost,
        "duplicates_dropped": live.duplicates_dropped,
        "lines_reordered": live.lines_reordered,
        "gaps": len(live.losses or []),
        "losses": list(live.losses or [])[:20],
    }


def stream_findings(live: LiveRun) -> list[dict]:
    """The run's findings on its stream, in the active language: ``{"code", "level",
    "text", …}``. A loss is a gap in the record: the record is read as an upload of the same
    bytes is (a hole longer than the reader's limit refuses it, and with it any sequential
    verdict; a shorter one puts the device on a uniform grid, stated in the result's
    findings), and the finding says so, never silently."""
    out: list[dict] = []
    gaps = list(live.losses or [])
    if live.lines_lost:
        first = gaps[0] if gaps else {}
        out.append(
            {
                "code": "stream_lines_lost",
                "level": "warning",
                "lines_lost": live.lines_lost,
                "gaps": len(gaps),
                "text": ngettext(
                    "%(n)d line of the stream was lost in transport",
                    "%(n)d lines of the stream were lost in transport",
                    live.lines_lost,
                )
                % {"n": live.lines_lost}
                + " "
                + _(
                    "(%(g)d gap(s) in the tag block's line count n:, the first after "
                    "n:%(after)s, before %(at)s). The record has a gap there: a hole longer "
                    "than the reader's limit refuses it and its sequential verdict, a shorter "
                    "one puts the device on a uniform grid, stated in the result's findings."
                )
                % {
                    "g": len(gaps),
                    "after": first.get("after_n", "?"),
                    "at": first.get("at") or "?",
                },
            }
        )
    if live.duplicates_dropped:
        out.append(
            {
                "code": "stream_duplicates_dropped",
                "level": "info",
                "duplicates_dropped": live.duplicates_dropped,
                "text": ngettext(
                    "%(n)d repeated line was dropped (a line count n: already received): "
                    "the journal holds each line once.",
                    "%(n)d repeated lines were dropped (a line count n: already received): "
                    "the journal holds each line once.",
                    live.duplicates_dropped,
                )
                % {"n": live.duplicates_dropped},
            }
        )
    if live.lines_reordered:
        out.append(
            {
                "code": "stream_lines_reordered",
                "level": "info",
                "lines_reordered": live.lines_reordered,
                "text": ngettext(
                    "%(n)d line arrived out of order and was put back in the order of its "
                    "line count n:.",
                    "%(n)d lines arrived out of order and were put back in the order of their "
                    "line count n:.",
                    live.lines_reordered,
                )
                % {"n": live.lines_reordered},
            }
        )
    return out


def _design(run: LiveRun) -> asequential.SequentialDesign | None:
    """The design fixed at the start, rebuilt from ``run.decision`` and checked against its
    stored fingerprint (a changed design is not used)."""
    d = dict((run.decision or {}).get("design") or {})
    if not d:
        return None
    d["looks_s"] = tuple(float(t) for t in d.get("looks_s", ()))
    design = asequential.SequentialDesign(**d)
    if design.fingerprint != run.decision.get("fingerprint"):
        raise AnalysisError("the stored sequential design does not match its fingerprint")
    return design


def sequential_monitor(run: LiveRun, fs: float) -> asequential.SequentialMonitor | None:
    """A :class:`analysis.sequential.SequentialMonitor` of the run's stored design, fed with
    the run's options (heading, estimator, motion band); None when no tolerance was fixed."""
    design = _design(run)
    if design is None:
        return None
    options = AnalysisOptions.from_params(run.params)
    profile = run.profile or (run.program.profile if run.program else None)
    band = (profile.band_lo_hz, profile.band_hi_hz) if profile else None
    return asequential.SequentialMonitor(
        fs,
        design,
        evaluate_options={"heading": run.heading, "motion_band": band, **options.engine_kwargs()},
    )


def _sequential(run: LiveRun, samples, monitor: LiveMonitor | None = None) -> dict:
    """The sequential decision on the samples so far: the state of the run's
    :class:`~analysis.sequential.SequentialMonitor` (kept by `monitor` and fed only the new
    samples; without one, fed the whole record). ``verdict`` ``"continue" | "pass" | "fail"``,
    ``certain``, ``reason`` (code), ``text``, ``label``, ``look`` (the LookState) and
    ``design`` (name, looks, fingerprint)."""
    if not run.decision:
        return {
            "verdict": "continue",
            "certain": False,
            "reason": "no_tolerance",
            "text": "no tolerance was fixed at the start: the run goes its full length",
            "label": SEQUENTIAL_LABELS["continue"],
        }
    design_info = {
        "name": run.decision["design"].get("name"),
        "looks_s": run.decision["design"].get("looks_s"),
        "fingerprint": run.decision.get("fingerprint"),
    }
    if samples is None or len(samples.x) == 0:
        return {
            "verdict": "continue",
            "certain": False,
            "reason": "waiting",
            "text": "waiting for samples",
            "label": SEQUENTIAL_LABELS["continue"],
            "design": design_info,
        }
    try:
        seq = monitor.sequential(samples) if monitor is not None else None
        if seq is None:
            seq = sequential_monitor(run, float(samples.fs))
            if seq is not None:
                seq.update(samples.x, samples.y)
        if seq is None:  # pragma: no cover - run.decision is non-empty here
            raise AnalysisError("no sequential design")
        look = seq.state
    except AnalysisError as err:
        return {
            "verdict": "continue",
            "certain": False,
            "reason": "sequential_error",
            "text": str(err),
            "label": SEQUENTIAL_LABELS["continue"],
            "design": design_info,
        }
    verdict = look.state if look.state in ("pass", "fail") else "continue"
    return {
        "verdict": verdict,
        "certain": verdict != "continue",
        "reason": look.reason,
        "text": look.text,
        "label": SEQUENTIAL_LABELS[verdict],
        "look": look.to_dict(),
        "design": design_info,
    }


def live_state(
    run: LiveRun,
    samples,
    *,
    monitor: LiveMonitor | None = None,
    sequential_samples=None,
    refusal: dict | None = None,
) -> LiveState:
    """σ, its interval, ν, the motion check, the PSD and the sequential state of `run` on the
    samples received so far.

    Parameters
    ----------
    run : LiveRun
        Its program or profile (motion band, motion target), heading and options.
    samples : analysis.prepare.Pair or None
        The record so far (:func:`live_samples`); None: nothing readable yet.
    monitor : LiveMonitor, optional
        Beyond :data:`FULL_SAMPLES` samples, its running Welch estimate is used (the new
        samples only); without one every state is the full evaluation.
    sequential_samples : record, optional
        What the sequential rule is fed instead of `samples` (a two-stream record: the
        monitor's :class:`analysis.incremental.StreamPairing`, the same whatever the chunks).
    refusal : dict, optional
        ``{"code", "text"}``: the record so far is refused as an upload of its bytes would be
        (a hole in time): no σ and no sequential verdict, the state says why.

    Returns
    -------
    LiveState
        ``estimate="full"``: the numbers of :func:`analysis.spectral.evaluate_pair` with the
        run's options and motion band, as the worker computes them (bit for bit on the same
        samples); ``"incremental"``: :class:`analysis.incremental.RunningWelch`'s.
    """
    started = time.perf_counter()
    if refusal is not None:
        n = 0 if samples is None else len(samples.x)
        return LiveState(
            n=n,
            fs_hz=None if samples is None else float(samples.fs),
            duration_s=0.0 if samples is None else n / float(samples.fs),
            estimate="refused",
            sequential=_refused_sequential(run, refusal),
            message=str(refusal.get("text", "")),
            refusal=dict(refusal),
        )
    seq_samples = samples if sequential_samples is None else sequential_samples
    if samples is None or len(samples.x) < 2:
        return LiveState(
            n=0 if samples is None else len(samples.x),
            fs_hz=None,
            duration_s=0.0,
            estimate="waiting",
            sequential=_sequential(run, seq_samples, monitor),
            message="waiting for samples",
        )
    n = len(samples.x)
    fs = float(samples.fs)
    duration = n / fs
    motion = _motion(run, samples, monitor)
    if monitor is not None and n > FULL_SAMPLES:
        est = monitor.running(samples)
        state = LiveState(
            n=n,
            fs_hz=fs,
            duration_s=duration,
            estimate="incremental",
            sigma_deg=est.sigma_deg,
            sigma_ci95_deg=est.sigma_ci95_deg,
            dof_sigma=est.dof_sigma,
            mean_deg=est.mean_deg,
            motion=motion,
            psd=_psd(est.f_hz, est.psd_deg2_per_hz),
        )
    else:
        options = AnalysisOptions.from_params(run.params)
        profile = run.profile or (run.program.profile if run.program else None)
        band = (profile.band_lo_hz, profile.band_hi_hz) if profile else None
        try:
            ev = evaluate_pair(
                samples, heading=run.heading, motion_band=band, **options.engine_kwargs()
            )
        except AnalysisError as err:
            return LiveState(
                n=n,
                fs_hz=fs,
                duration_s=duration,
                estimate="waiting",
                motion=motion,
                sequential=_sequential(run, seq_samples, monitor),
                message=str(err),
            )
        state = LiveState(
            n=n,
            fs_hz=fs,
            duration_s=duration,
            estimate="full",
            sigma_deg=ev.sigma,
            sigma_ci95_deg=ev.sigma_ci95,
            dof_sigma=ev.dof_sigma,
            mean_deg=ev.mean,
            motion=motion,
            psd=_psd(ev.f, ev.psd),
        )
    seq = _sequential(run, seq_samples, monitor)
    return _with(state, sequential=seq, computed_in_s=time.perf_counter() - started)


def _refused_sequential(run: LiveRun, refusal: dict) -> dict:
    """No verdict on a refused record: the rule waits (``record_refused``), as the worker
    refuses the stored log."""
    out = {
        "verdict": "continue",
        "certain": False,
        "reason": "record_refused",
        "text": f"the record so far is refused ({refusal.get('code')}): no verdict on it",
        "label": SEQUENTIAL_LABELS["continue"],
    }
    if run.decision:
        out["design"] = {
            "name": run.decision["design"].get("name"),
            "looks_s": run.decision["design"].get("looks_s"),
            "fingerprint": run.decision.get("fingerprint"),
        }
    return out


def _with(state: LiveState, **changes) -> LiveState:
    return dataclasses.replace(state, **changes)


def _motion(run: LiveRun, samples, monitor: LiveMonitor | None) -> dict | None:
    """The program's motion check on the record so far (the worker's ``_motion_check``);
    a monitor keeps the last one until the record grew by a tenth."""
    if monitor is not None:
        cached = monitor.motion_for(len(samples.x))
        if cached is not None:
            return cached
    try:
        summary, _curve = _motion_check(run, samples)
    except AnalysisError as err:
        summary = {"valid": None, "status": "unknown", "message": str(err)}
    if monitor is not None:
        monitor.keep_motion(len(samples.x), summary)
    return summary


# ---- the samples so far ----------------------------------------------------------------------


#: Codes of a read that refuse the record so far for good (a hole in time, as an upload of
#: the same bytes is refused): the live state says so instead of waiting for more samples.
REFUSING_CODES = frozenset({"hole", "time_gap"})


def live_samples(run: LiveRun, logs: dict[str, bytes], *, errors: list | None = None):
    """The record of `logs` (``{"log": bytes, "bench_log": bytes}``) read and paired as an
    upload of those bytes is (:func:`~..services.uploads.read_pair`, the run's options).

    Returns None while the bytes cannot be read yet (too short, no complete line…), or when
    they are refused; the reader's error is appended to `errors` when given."""
    if not logs.get(Stream.LOG):
        return None
    options = AnalysisOptions.from_params(run.params)
    with tempfile.TemporaryDirectory(prefix="dynerr-live-") as tmp:
        paths = {}
        for stream, data in logs.items():
            if data:
                p = Path(tmp) / _log_name(run, stream, data)
                p.write_bytes(_complete_lines(data))
                paths[stream] = p
        try:
            pair, _summaries = read_pair(
                paths[Stream.LOG],
                paths.get(Stream.BENCH_LOG),
                quantity=_quantity(run.device),
                heading=run.heading,
                options=options,
            )
        except AnalysisError as err:
            if errors is not None:
                errors.append(err)
            return None
    return pair


def _complete_lines(data: bytes) -> bytes:
    """The bytes up to the last line end (a line still arriving is not read)."""
    end = data.rfind(b"\n")
    return data[: end + 1] if end >= 0 else b""


class LiveMonitor:
    """What one process keeps of a live run between two states: the journal read so far
    (each chunk fetched once), where each stream was parsed to, the running Welch estimate,
    the sequential monitor and the last motion check.

    A two-stream record (a device log, NMEA over UDP/TCP say, and its bench log) is paired
    as it arrives by :class:`_LivePairing` (only the lines appended since the last state are
    read): up to :data:`FULL_SAMPLES` its σ is still the full read and evaluation of the
    journal (the worker's numbers on those bytes), beyond it every state costs the new
    lines; its sequential rule is fed the pairing's samples from the start, so a stream fed
    in any chunks gives the same states bit for bit as the whole journal read at once."""

    def __init__(self, run: LiveRun) -> None:
        self.run = run
        self.logs: dict[str, bytearray] = {s: bytearray() for s in Stream.values}
        self.last_seq: dict[str, int] = dict.fromkeys(Stream.values, -1)
        self._welch: RunningWelch | None = None
        self._fed = 0
        self._motion: tuple[int, dict | None] | None = None
        self._tail: _CsvTail | None = None
        self._pairing: _LivePairing | None = None
        self._seq: asequential.SequentialMonitor | None = None
        self._seq_fed = 0
        self._seq_of: str = ""
        self.lock = threading.Lock()

    def sequential(self, samples) -> asequential.SequentialMonitor | None:
        """The run's sequential monitor, fed the samples it has not seen (rebuilt when the
        record so far is shorter than what it was fed — a re-paired two-stream record — or
        is another record than the one it was fed)."""
        n = len(samples.x)
        of = "paired" if isinstance(samples, _PairedRecord) else "read"
        if self._seq is None or n < self._seq_fed or of != self._seq_of:
            self._seq = sequential_monitor(self.run, float(samples.fs))
            self._seq_fed = 0
            self._seq_of = of
        if self._seq is not None and n > self._seq_fed:
            self._seq.update(samples.x[self._seq_fed :], samples.y[self._seq_fed :])
            self._seq_fed = n
        return self._seq

    def fetch(self) -> bool:
        """Read the chunks stored since the last call; True when there were any."""
        new = False
        for stream in Stream.values:
            rows = (
                LiveChunk.objects.filter(
                    live_id=self.run.pk, stream=stream, seq__gt=self.last_seq[stream]
                )
                .order_by("seq")
                .values_list("seq", "data")
            )
            for seq, data in rows:
                self.logs[stream] += data
                self.last_seq[stream] = int(seq)
                new = True
        return new

    def state(self) -> LiveState:
        """Fetch what is new and return the state of the record so far (``computed_in_s``:
        the whole call, fetch and read included)."""
        started = time.perf_counter()
        with self.lock:
            self.fetch()
            refusal = None
            paired = self._paired() if self.logs[Stream.BENCH_LOG] else None
            if paired is not None and len(paired.x) > FULL_SAMPLES:
                samples = paired  # beyond the full limit: the new lines only
            else:
                errors: list = []
                samples = self._samples(errors)
                refusal = next((_refusal(e) for e in errors if _refuses(e)), None)
            if refusal is None and self._pairing is not None and self._pairing.hole:
                refusal = self._pairing.hole
            seq_samples: _PairedRecord | _Waiting | None = paired
            if self._pairing is not None and not self._pairing.failed and paired is None:
                seq_samples = _Waiting()  # the pairing has not started: the rule waits
            state = live_state(
                self.run,
                samples,
                monitor=self,
                sequential_samples=seq_samples,
                refusal=refusal,
            )
        return _with(state, computed_in_s=time.perf_counter() - started)

    def _paired(self) -> _PairedRecord | None:
        """The two-stream record paired so far (None until the pairing has started, or when
        a block could not be read so: then the record is read whole every state)."""
        if self._pairing is None:
            self._pairing = _LivePairing(self.run)
        if self._pairing.failed:
            return None
        return self._pairing.feed(self.logs)

    def _samples(self, errors: list | None = None):
        """The record so far: read whole (:func:`live_samples`) up to :data:`FULL_SAMPLES`;
        beyond, a one-file CSV record grows by its new lines only (:class:`_CsvTail`)."""
        log = self.logs[Stream.LOG]
        bench = self.logs[Stream.BENCH_LOG]
        if self._tail is not None and not bench:
            grown = self._tail.extend(log)
            if grown is not None:
                return grown
            self._tail = None
        pair = live_samples(
            self.run, {Stream.LOG: bytes(log), Stream.BENCH_LOG: bytes(bench)}, errors=errors
        )
        if pair is not None and len(pair.x) > FULL_SAMPLES and not bench:
            self._tail = _CsvTail.start(self.run, pair, bytes(log))
        return pair

    def running(self, samples):
        """The running Welch estimate of `samples`, fed in blocks of its segment step from
        the first sample on (the same sums whatever the chunks were; the samples of a block
        not complete yet wait for it)."""
        n = len(samples.x)
        if self._welch is None or n < self._fed:
            options = AnalysisOptions.from_params(self.run.params)
            seg = _welch_segment(FULL_SAMPLES, float(samples.fs), options.nperseg, None)
            self._welch = RunningWelch(float(samples.fs), seg, heading=self.run.heading)
            self._fed = 0
        step = self._welch.step
        for a in range(self._fed, n - step + 1, step):
            self._welch.extend(samples.x[a : a + step], samples.y[a : a + step])
            self._fed = a + step
        return self._welch.estimate()

    def motion_for(self, n: int) -> dict | None:
        if self._motion is not None and n < 1.1 * self._motion[0]:
            return self._motion[1]
        return None

    def keep_motion(self, n: int, summary: dict | None) -> None:
        if n > FULL_SAMPLES:
            self._motion = (n, summary)


def _refuses(err: AnalysisError) -> bool:
    return getattr(err, "code", None) in REFUSING_CODES


def _refusal(err: AnalysisError) -> dict:
    return {"code": getattr(err, "code", "refused"), "text": str(err)}


class _Waiting:
    """No samples yet for the sequential rule."""

    x = np.zeros(0)
    y = np.zeros(0)
    fs = 1.0


@dataclass(frozen=True)
class _PairedRecord:
    """A two-stream record as :class:`_LivePairing` pairs it (``x``, ``y``: views)."""

    x: np.ndarray
    y: np.ndarray
    fs: float
    heading: bool


_EPOCH = dt.datetime(1970, 1, 1, tzinfo=dt.UTC)


def _micros(channel) -> np.ndarray:
    """A channel's instants as integer µs (since the epoch when it has an absolute start)."""
    base = 0
    if channel.t0 is not None:
        t0 = channel.t0 if channel.t0.tzinfo else channel.t0.replace(tzinfo=dt.UTC)
        base = (t0 - _EPOCH) // dt.timedelta(microseconds=1)
    return base + np.round(np.asarray(channel.t, dtype=float) * 1e6).astype(np.int64)


class _StreamLines:
    """Where a stream was parsed to: the complete lines after :attr:`pos` are new; a CSV's
    header line is kept to read each new block under it."""

    def __init__(self) -> None:
        self.pos = 0
        self.header = b""

    def block(self, data: bytearray) -> bytes:
        if self.pos == 0 and data:
            head = bytes(data[:1])
            first = data.find(b"\n")
            if first < 0:
                return b""
            if not (head.isdigit() or head in (b"$", b"!", b"\\")):  # a header line
                self.header = bytes(data[: first + 1])
                self.pos = first + 1
        end = data.rfind(b"\n", self.pos) + 1
        if end <= self.pos:
            return b""
        out = bytes(data[self.pos : end])
        self.pos = end
        return out


class _LivePairing:
    """A two-stream live record paired as it arrives: each state reads only the complete
    lines appended to each stream since the last one, by :func:`analysis.readers.read_log`
    (a CSV block under its header line) with the run's reader options, and hands the
    device's and the reference's samples (instants in integer µs) to an
    :class:`analysis.incremental.StreamPairing`. A block the reader refuses stops it
    (:attr:`failed`): the record is then read whole each state, as before."""

    def __init__(self, run: LiveRun) -> None:
        self.run = run
        options = AnalysisOptions.from_params(run.params)
        self.read_kw = {
            Stream.LOG: {
                k: v for k, v in parsecache.read_options(options).items() if v is not None
            },
            Stream.BENCH_LOG: {
                k: v
                for k, v in parsecache.read_options(options, columns=False).items()
                if v is not None
            },
        }
        self.quantity = _quantity(run.device)
        self.pairing = StreamPairing(heading=run.heading, max_gap_s=options.max_gap_s)
        self.lines = {s: _StreamLines() for s in Stream.values}
        self.failed: AnalysisError | None = None

    @property
    def hole(self) -> dict | None:
        return self.pairing.hole

    def feed(self, logs: dict[str, bytearray]) -> _PairedRecord | None:
        try:
            for stream, role in ((Stream.LOG, "device"), (Stream.BENCH_LOG, "reference")):
                block = self.lines[stream].block(logs[stream])
                if not block:
                    continue
                data = self.lines[stream].header + block
                with tempfile.TemporaryDirectory(prefix="dynerr-live-") as tmp:
                    path = Path(tmp) / _log_name(self.run, stream, data)
                    path.write_bytes(data)
                    rec = readers.read_log(path, **self.read_kw[stream])
                ch = _pick(rec, role, self.quantity)
                add = self.pairing.add_device if role == "device" else self.pairing.add_reference
                add(_micros(ch), ch.values)
            self.pairing.pair()
        except AnalysisError as err:
            self.failed = err
            return None
        if self.pairing.fs is None or self.pairing.x.size < 2:
            return None
        return _PairedRecord(self.pairing.x, self.pairing.y, self.pairing.fs, self.run.heading)


@dataclass(frozen=True)
class _Record:
    """A long record as the live state reads it: the pair's rate, heading and samples."""

    x: np.ndarray
    y: np.ndarray
    fs: float
    heading: bool


class _CsvTail:
    """A one-file CSV record read once whole, then line block by line block: each new block
    of complete lines is read by :func:`analysis.readers.read_log` under the file's header
    line and its reference and device values appended (the pairing of a uniform CSV keeps
    its samples as they are). None from :meth:`extend` when a block cannot be read so: the
    caller reads the record whole again."""

    def __init__(self, run: LiveRun, header: bytes, offset: int, pair) -> None:
        self.run = run
        self.header = header
        self.offset = offset
        self.x = [np.asarray(pair.x, dtype=float)]
        self.y = [np.asarray(pair.y, dtype=float)]
        self.fs = float(pair.fs)
        self.heading = bool(pair.heading)
        self.read_kw = {
            k: v
            for k, v in parsecache.read_options(AnalysisOptions.from_params(run.params)).items()
            if v is not None
        }

    @classmethod
    def start(cls, run: LiveRun, pair, log: bytes) -> _CsvTail | None:
        first = log.find(b"\n")
        head = log[:1]
        if first < 0 or head.isdigit() or head in (b"$", b"!"):
            return None  # no header line (a NMEA log, or a CSV without names)
        if len(pair.x) != log[: log.rfind(b"\n") + 1].count(b"\n") - 1:
            return None  # the pairing changed the samples (a gap, a new grid): read whole
        return cls(run, log[: first + 1], log.rfind(b"\n") + 1, pair)

    def extend(self, log: bytes) -> _Record | None:
        end = log.rfind(b"\n") + 1
        if end > self.offset:
            block = log[self.offset : end]
            with tempfile.TemporaryDirectory(prefix="dynerr-live-") as tmp:
                p = Path(tmp) / "block.csv"
                p.write_bytes(self.header + block)
                try:
                    rec = readers.read_log(p, **self.read_kw)
                except AnalysisError:
                    return None
            ref, dev = rec.channels.get("reference"), rec.channels.get("device")
            if ref is None or dev is None or ref.values.size != block.count(b"\n"):
                return None
            self.x.append(np.asarray(ref.values, dtype=float))
            self.y.append(np.asarray(dev.values, dtype=float))
            self.offset = end
        if len(self.x) > 1:  # one array again, so each state concatenates only the new part
            self.x = [np.concatenate(self.x)]
            self.y = [np.concatenate(self.y)]
        return _Record(self.x[0], self.y[0], self.fs, self.heading)


_MONITORS: dict[int, LiveMonitor] = {}
_MONITORS_LOCK = threading.Lock()


def monitor_for(run: LiveRun) -> LiveMonitor:
    """This process's monitor of `run` (made on first use; dropped once it stops recording)."""
    with _MONITORS_LOCK:
        mon = _MONITORS.get(run.pk)
        # a monitor of another run of that id (a database rebuilt since) is not this one's
        if mon is None or mon.run.created_at != run.created_at:
            mon = _MONITORS[run.pk] = LiveMonitor(run)
        else:
            mon.run = run
        return mon


def watch(live: LiveRun) -> LiveState:
    """The state of a recording run now (its process's :class:`LiveMonitor`); the first
    certain sequential verdict is recorded and announced (``run.verdict_certain``). The one
    place the page's poll, the listener and the demo ask for it."""
    state = monitor_for(live).state()
    seq = state.sequential
    if seq.get("certain") and not live.verdict:
        live_run_record_verdict(live=live, verdict=seq.get("verdict", ""), look=seq.get("look"))
    return state


def forget_monitor(run_id: int) -> None:
    """Drop this process's monitor of run `run_id` (it stopped recording)."""
    with _MONITORS_LOCK:
        _MONITORS.pop(run_id, None)
