"""The state of a live run: σ, its interval and ν, the motion check, the PSD so far and the
sequential decision, from the samples received so far.

:func:`live_state` is the one function the live page, its JSON and the listener read. Its
samples are the journal read by the same readers and pairing as an upload
(:func:`live_samples`: :func:`~dynerr_web.testing.benchruns.services.uploads.read_pair`), so
the last state of a short run is, number for number, the result the worker computes from the
stored log. A record longer than :data:`FULL_SAMPLES` is followed by a
:class:`analysis.incremental.RunningWelch` (each second costs the new samples, not the
record: :class:`LiveMonitor`); its final result is still the worker's on the whole log.

The sequential state comes from :class:`analysis.sequential.SequentialMonitor` on the
design stored in ``LiveRun.decision`` when the run was opened (:func:`_sequential`); a run
opened with no tolerance is ``continue`` to its end.
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from analysis import readers
from analysis import sequential as asequential
from analysis._engine import _welch_segment
from analysis.display import log_bin
from analysis.errors import AnalysisError
from analysis.incremental import RunningWelch
from analysis.options import AnalysisOptions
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
    ``certain``, ``reason``, ``label``).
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
    if samples is None:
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


def live_state(run: LiveRun, samples, *, monitor: LiveMonitor | None = None) -> LiveState:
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

    Returns
    -------
    LiveState
        ``estimate="full"``: the numbers of :func:`analysis.spectral.evaluate_pair` with the
        run's options and motion band, as the worker computes them (bit for bit on the same
        samples); ``"incremental"``: :class:`analysis.incremental.RunningWelch`'s.
    """
    started = time.perf_counter()
    if samples is None or len(samples.x) < 2:
        return LiveState(
            n=0 if samples is None else len(samples.x),
            fs_hz=None,
            duration_s=0.0,
            estimate="waiting",
            sequential=_sequential(run, samples, monitor),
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
                sequential=_sequential(run, samples, monitor),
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
    seq = _sequential(run, samples, monitor)
    return _with(state, sequential=seq, computed_in_s=time.perf_counter() - started)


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


def live_samples(run: LiveRun, logs: dict[str, bytes]):
    """The record of `logs` (``{"log": bytes, "bench_log": bytes}``) read and paired as an
    upload of those bytes is (:func:`~..services.uploads.read_pair`, the run's options).

    Returns None while the bytes cannot be read yet (too short, no complete line…)."""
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
        except AnalysisError:
            return None
    return pair


def _complete_lines(data: bytes) -> bytes:
    """The bytes up to the last line end (a line still arriving is not read)."""
    end = data.rfind(b"\n")
    return data[: end + 1] if end >= 0 else b""


class LiveMonitor:
    """What one process keeps of a live run between two states: the journal read so far
    (each chunk fetched once), the running Welch estimate and the last motion check."""

    def __init__(self, run: LiveRun) -> None:
        self.run = run
        self.logs: dict[str, bytearray] = {s: bytearray() for s in Stream.values}
        self.last_seq: dict[str, int] = dict.fromkeys(Stream.values, -1)
        self._welch: RunningWelch | None = None
        self._fed = 0
        self._motion: tuple[int, dict | None] | None = None
        self._tail: _CsvTail | None = None
        self._seq: asequential.SequentialMonitor | None = None
        self._seq_fed = 0
        self.lock = threading.Lock()

    def sequential(self, samples) -> asequential.SequentialMonitor | None:
        """The run's sequential monitor, fed the samples it has not seen (rebuilt when the
        record so far is shorter than what it was fed: a re-paired two-stream record)."""
        n = len(samples.x)
        if self._seq is None or n < self._seq_fed:
            self._seq = sequential_monitor(self.run, float(samples.fs))
            self._seq_fed = 0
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
                self.logs[stream] += bytes(data)
                self.last_seq[stream] = int(seq)
                new = True
        return new

    def state(self) -> LiveState:
        """Fetch what is new and return the state of the record so far (``computed_in_s``:
        the whole call, fetch and read included)."""
        started = time.perf_counter()
        with self.lock:
            self.fetch()
            samples = self._samples()
            state = live_state(self.run, samples, monitor=self)
        return _with(state, computed_in_s=time.perf_counter() - started)

    def _samples(self):
        """The record so far: read whole (:func:`live_samples`) up to :data:`FULL_SAMPLES`;
        beyond, a one-file CSV record grows by its new lines only (:class:`_CsvTail`)."""
        log = bytes(self.logs[Stream.LOG])
        bench = bytes(self.logs[Stream.BENCH_LOG])
        if self._tail is not None and not bench:
            grown = self._tail.extend(log)
            if grown is not None:
                return grown
            self._tail = None
        pair = live_samples(self.run, {Stream.LOG: log, Stream.BENCH_LOG: bench})
        if pair is not None and len(pair.x) > FULL_SAMPLES and not bench:
            self._tail = _CsvTail.start(self.run, pair, log)
        return pair

    def running(self, samples):
        """The running Welch estimate with every sample of `samples` fed once."""
        n = len(samples.x)
        if self._welch is None:
            options = AnalysisOptions.from_params(self.run.params)
            seg = _welch_segment(FULL_SAMPLES, float(samples.fs), options.nperseg, None)
            self._welch = RunningWelch(float(samples.fs), seg, heading=self.run.heading)
            self._fed = 0
        if n > self._fed:
            self._welch.extend(samples.x[self._fed : n], samples.y[self._fed : n])
            self._fed = n
        return self._welch.estimate()

    def motion_for(self, n: int) -> dict | None:
        if self._motion is not None and n < 1.1 * self._motion[0]:
            return self._motion[1]
        return None

    def keep_motion(self, n: int, summary: dict | None) -> None:
        if n > FULL_SAMPLES:
            self._motion = (n, summary)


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
