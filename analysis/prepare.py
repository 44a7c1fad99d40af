"""Put a bench (reference) record and a device record on one time base.

:func:`load_pair` reads the logs and calls :func:`align`; :func:`align` puts both records on
the reference's time base, compares them at the instants of the sparser record over their
overlap, wraps heading errors (:func:`wrap_deg`), estimates the constant latency between them
(:func:`estimate_latency`) and optionally compensates it and detrends. The result is a
:class:`Pair` whose ``x`` and ``y`` feed :func:`analysis.spectral.evaluate`, where
:math:`\\varepsilon(t) = y(t) - x(t)` (Gryazin & Belova 2025, the error whose correlation
function is formula 2), and whose ``findings`` say what was corrected.

The rules, so that nothing bends σ silently:

- *One time base.* Absolute times align by instant; two relative clocks are one clock unless
  ``rezero=True`` (a finding); one absolute and one relative clock are refused.
- *Holes.* A step longer than `max_gap_s` (default: 5 median steps or 0.25 s, the larger) in
  either record is refused (:class:`~analysis.errors.GapError`: file, line, size) or, with
  ``on_gap="split"``, the longest part between holes is evaluated (a finding).
- *Instants.* The device is the clock and is never interpolated: the reference is
  interpolated at its instants by a cubic spline. Only a reference too sparse or too rough
  for that (its spline error above 5 % of the error's σ) is the clock instead, the device
  then interpolated linearly, with a finding on what that does to its noise. A sub-sample
  latency is compensated by a band-limited (windowed-sinc) delay of a uniform reference.
- *Clocks.* The latency is estimated in windows; a significant trend (a device clock that
  runs fast or slow, in ppm) is a finding and the device is re-timed by the fitted clock.
  An irregular clock (missing samples, jitter) goes onto a uniform grid at its median step,
  each grid point taking the nearest sample's x and y, with a finding giving σ before and
  after.
- *Headings.* An interpolated heading that turns by more than 90° between samples is refused;
  an error that leaves ±180° without ``heading=True`` is refused; :func:`load_pair` detects a
  heading from the quantity or the channel/column/sentence names (a finding).

References
----------
.. [1] D. G. Gryazin, O. O. Belova, "Method of estimating the error of navigation devices
       using laboratory benches under conditions close to operation on board a ship",
       Gyroscopy and Navigation, 2025, vol. 33, no. 2 (129), pp. 131-141.
.. [2] J. S. Bendat, A. G. Piersol, *Random Data: Analysis and Measurement Procedures*,
       4th ed., Wiley, 2010, sec. 5.1.2 (time delay from the peak of a cross-correlation).
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from analysis._numeric import next_fast_len
from analysis.angles import wrap_deg
from analysis.errors import AnalysisError, GapError, LogFormatError, RecordTooShortError
from analysis.readers import Channel, LogRecord, read_log
from analysis.timing import ClockDrift, estimate_clock_drift, refine_peak, sinc_interpolate

__all__ = ["Pair", "align", "estimate_latency", "load_pair", "wrap_deg"]

_ANGLES = ("heading", "roll", "pitch", "course")
_CIRCULAR = ("heading", "course")


@dataclass(frozen=True, eq=False)
class Pair:
    """A reference record and a device record on the reference's time base.

    Attributes
    ----------
    t : ndarray
        Time, s, on the reference's time base (relative to its ``t0`` when it has one), at
        the instants of the `clock` record.
    x : ndarray
        Reference (bench) samples, `unit`.
    y : ndarray
        Device samples at `t`, `unit` (as recorded when ``clock == "device"``). For headings
        both `x` and `y` are continuous (unwrapped) angles and `y` lies within ±180° of `x`,
        so ``y - x`` is already the error wrapped into (−180°, 180°].
    fs : float
        Sample rate of `t`, Hz: ``(n - 1) / (t[-1] - t[0])``.
    unit : str
        ``"deg"`` for angles.
    heading : bool
        True for circular quantities (heading, course over ground).
    overlap_s : tuple of float
        ``(start, end)`` of the overlap used, s, on the same time base as `t`.
    latency_s : float
        Estimated constant delay of the device behind the reference, s (positive: the device
        is late, :math:`y(t) \\approx x(t - L)`); nan when it could not be estimated.
    latency_compensated : bool
        Whether the device was compared with the reference delayed by ``latency_s``.
    sources : tuple of str
        ``(reference file, device file)``.
    notes : tuple of str
        Plain sentences on what was done (channels used, overlap, resampling, detrend).
    t0 : datetime or None
        UTC instant of ``t == 0`` when the reference has absolute time.
    quantity : str or None
        ``"heading"``, ``"roll"``, ``"pitch"``... when known.
    findings : tuple of dict
        What was corrected or should be known, each ``{"code", "text", ...values}`` (codes:
        rezeroed, latency_start_share, gap_split, resampled_median_rate,
        interpolated_across_missing, device_interpolated, low_device_rate,
        heading_detected, heading_steps_on_clock); :func:`analysis.spectral.evaluate_pair`
        adds them to the evaluation's findings.
    clock : {"reference", "device", "grid"}
        Whose instants `t` are: the sparser record's (the other one is interpolated there),
        or a uniform grid asked for with ``fs``.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    fs: float
    unit: str
    heading: bool
    overlap_s: tuple[float, float]
    latency_s: float
    latency_compensated: bool
    sources: tuple[str, ...]
    notes: tuple[str, ...]
    t0: datetime | None = None
    quantity: str | None = None
    findings: tuple[dict, ...] = ()
    clock: str = "reference"

    @property
    def error(self) -> np.ndarray:
        """:math:`\\varepsilon = y - x`, wrapped into (−180°, 180°] for headings."""
        e = self.y - self.x
        return wrap_deg(e) if self.heading else e

    def to_dict(self, arrays: bool = False) -> dict:
        """JSON-safe plain Python; `arrays` adds ``t``, ``x``, ``y`` as lists."""
        out = {
            "n": int(self.t.size),
            "fs_hz": float(self.fs),
            "duration_s": float(self.t[-1] - self.t[0]) if self.t.size else 0.0,
            "unit": self.unit,
            "heading": bool(self.heading),
            "quantity": self.quantity,
            "overlap_s": [float(v) for v in self.overlap_s],
            "latency_s": float(self.latency_s) if np.isfinite(self.latency_s) else None,
            "latency_compensated": bool(self.latency_compensated),
            "sources": list(self.sources),
            "notes": list(self.notes),
            "t0": self.t0.isoformat() if self.t0 is not None else None,
            "clock": self.clock,
            "findings": [dict(f) for f in self.findings],
        }
        if arrays:
            out.update(t=self.t.tolist(), x=self.x.tolist(), y=self.y.tolist())
        return out


def estimate_latency(
    x,
    y,
    fs: float,
    *,
    heading: bool = False,
    max_lag_s: float | None = None,
    method: str = "derivative",
) -> float:
    """Constant delay of `y` behind `x` from the peak of their cross-correlation.

    Parameters
    ----------
    x, y : array_like
        Reference and device samples on one uniform clock, same length.
    fs : float
        Sample rate, Hz.
    heading : bool
        Unwrap both (period 360°) first.
    max_lag_s : float, optional
        Search lags in [−max_lag_s, max_lag_s], s. Default: the smaller of 30 s and a
        quarter of the record.
    method : {"derivative", "detrended"}
        Correlate the first differences (default: a constant offset and slow drift drop out
        and the peak is sharp) or the linearly detrended signals.

    Returns
    -------
    float
        Latency :math:`L`, s; positive when the device is late, :math:`y(t) \\approx x(t - L)`.

    Raises
    ------
    AnalysisError
        When a signal does not vary (the delay is then undefined) or fewer than 8 samples.

    Notes
    -----
    With :math:`u = \\Delta x`, :math:`v = \\Delta y` the cross-correlation
    :math:`R_{uv}(k) = \\sum_n u_n v_{n+k}` is computed by FFT (zero-padded, no circular
    wrap), its largest value in the lag window is found at :math:`k^*`, and the peak is
    refined to :math:`k^* + \\delta` on the band-limited (windowed-sinc) interpolation of
    :math:`R` (:func:`analysis.timing.refine_peak`: a parabola through three lags is biased
    by up to a tenth of a sample on a broad-band motion), :math:`L = (k^* + \\delta)/f_s`
    [2]_. The sign follows the method's
    :math:`R_{xy}(\\tau) = E[x(t)\\,y(t+\\tau)]` [1]_.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.shape != y.shape or x.ndim != 1:
        raise AnalysisError(f"x and y must be 1-D of one length, got {x.shape} and {y.shape}")
    if x.size < 8:
        raise AnalysisError(f"latency needs at least 8 samples, got {x.size}")
    if not fs > 0:
        raise AnalysisError(f"fs must be > 0 Hz, got {fs!r}")
    if heading:
        x, y = np.unwrap(x, period=360.0), np.unwrap(y, period=360.0)
    if method == "derivative":
        u, v = np.diff(x), np.diff(y)
        u, v = u - u.mean(), v - v.mean()
    elif method == "detrended":
        u, v = _detrend_linear(x), _detrend_linear(y)
    else:
        raise AnalysisError(f"method must be 'derivative' or 'detrended', got {method!r}")
    if not (np.ptp(u) > 0 and np.ptp(v) > 0):
        raise AnalysisError("a signal does not vary: the latency is undefined")
    n = u.size
    kmax = int(np.floor((max_lag_s if max_lag_s is not None else min(30.0, n / fs / 4)) * fs))
    kmax = max(1, min(kmax, n - 2))
    r, lags = _cross_correlation(u, v, kmax)
    r = r / (n - np.abs(lags))  # the unbiased estimate: the triangle would pull the peak to 0
    i = int(np.argmax(r))
    return float((lags[i] + refine_peak(r, i)) / fs)


def align(
    reference: Channel,
    device: Channel,
    *,
    heading: bool = False,
    fs: float | None = None,
    min_overlap_s: float = 10.0,
    compensate_latency: bool = False,
    max_lag_s: float | None = None,
    detrend: str | None = None,
    quantity: str | None = None,
    rezero: bool = False,
    max_gap_s: float | None = None,
    on_gap: str = "refuse",
) -> Pair:
    """Put a reference and a device record on one time base and at one set of instants.

    Parameters
    ----------
    reference : Channel
        Bench or reference record x(t); its time base (and `t0`) is the pair's time base.
    device : Channel
        Device record y(t).
    heading : bool
        Circular quantity: unwrap before interpolating, give ``y - x`` in (−180°, 180°].
        Without it, an error that jumps by more than 180° (a heading across north) is refused.
    fs : float, optional
        Resample both onto a uniform grid at this rate, Hz, by linear interpolation, starting
        at the overlap's start. By default the instants of the sparser record are kept.
    min_overlap_s : float
        Refuse an overlap (or, with ``on_gap="split"``, a longest part) shorter than this, s.
    compensate_latency : bool
        Compare the device with the reference delayed by the estimated latency.
    max_lag_s : float, optional
        Lag window of :func:`estimate_latency`.
    detrend : {None, "constant", "linear"}
        Remove the mean or a least-squares line from x and from y. The operation is linear,
        so ε = y − x gets the same detrend; "constant" removes the systematic error.
    quantity : str, optional
        Recorded in the result.
    rezero : bool
        Take both relative clocks to start at their first samples (each log's clock was
        started with its own recording). By default two relative clocks are one clock and a
        log with absolute time is placed by instant.
    max_gap_s : float, optional
        A time step longer than this, s, in either record is a hole. Default: the larger of
        5 median steps and 0.25 s (so scattered single missing samples are not holes).
    on_gap : {"refuse", "split"}
        A hole is refused (:class:`~analysis.errors.GapError`, naming the file, line and size)
        or the overlap is split at the holes and its longest part is evaluated, with a finding.

    Returns
    -------
    Pair

    Raises
    ------
    GapError
        A hole in either record (``on_gap="refuse"``).
    LogFormatError
        One log with absolute time and one without (unless `rezero`); an interpolated heading
        that turns by more than 90° between samples; an error across ±180° without `heading`.
    RecordTooShortError
        When the overlap is shorter than `min_overlap_s` or holds fewer than 8 samples.
    AnalysisError
        For channels in different units or bad options.

    Notes
    -----
    *Time base.* With an absolute ``t0`` on both, the device time is moved onto the reference
    time base by :math:`t_0^{dev} - t_0^{ref}`; with relative time on both, the times as
    written are one clock (a device log starting 2 s after the bench log started 2 s later).

    *Instants.* The device is the clock: its own samples are used as they are and the
    reference is interpolated at its instants by a cubic spline (a smooth bench motion:
    error :math:`O(h^4)`). A denser device keeps its instants only when the reference is
    smooth enough for that (``_spline_is_exact``: its spline error, estimated from every
    2nd and 4th sample, is ≤ 5 % of the error's σ); otherwise the reference is the clock and
    the device is interpolated linearly (a finding states how much that may lower its
    uncorrelated noise). The error :math:`\\varepsilon_k = y(t_k) - x(t_k)` is then the
    error at instants where the clock record was really sampled [1]_. With
    `compensate_latency` a uniformly sampled reference is delayed by band-limited
    (Kaiser-windowed sinc) interpolation, the first and last 16 samples left out.
    A clock with steps outside 0.5–1.5 median steps (missing samples, jitter) is put on a
    uniform grid at its *median* step, each grid point taking the x, y of the nearest sample
    (so ε is never interpolated), with a finding giving σ at the own instants and on the
    grid.

    *Clock drift.* The latency is estimated in windows of ≥ 60 s
    (:func:`analysis.timing.estimate_clock_drift`); a trend of at least 6 standard errors
    that moves the latency by ≥ 1 ms over the record, and whose correction lowers the error
    variance by at least 1 %, is a finding ``clock_drift`` (ppm): the device instants are
    re-timed :math:`t' = t - \\hat\\rho (t - t_{start})` before the error is formed.

    *Headings.* The interpolated record is unwrapped (``numpy.unwrap``, period 360°, refused
    when successive samples differ by more than 90°: the unwrap could alias); the clock
    record is not interpolated and is placed within ±180° of the other:
    :math:`c \\leftarrow d + \\mathrm{wrap}(c - d)` [1]_.
    """
    _check_align_options(reference, device, detrend, fs, on_gap, max_gap_s)
    notes = [
        f"reference: {reference.name} from {reference.source} ({len(reference)} samples, "
        f"{reference.fs:.4g} Hz); device: {device.name} from {device.source} "
        f"({len(device)} samples, {device.fs:.4g} Hz)",
    ]
    findings: list[dict] = []
    tr, td, t0, start_diff = _time_base(reference, device, rezero, notes, findings)
    absolute = reference.t0 is not None and device.t0 is not None
    xr = np.asarray(reference.values, dtype=float)
    yd = np.asarray(device.values, dtype=float)

    lo, hi = max(tr[0], td[0]), min(tr[-1], td[-1])
    _check_overlap(lo, hi, tr, min_overlap_s, absolute or rezero)
    steps = _Steps()
    lo, hi = _gaps(
        ((reference, tr), (device, td)),
        lo,
        hi,
        max_gap_s,
        on_gap,
        min_overlap_s,
        findings,
        steps,
    )
    clock = _choose_clock(steps, tr, xr, td, yd, lo, hi, fs, heading)
    if heading:
        for ch, tt, vv, interpolated in (
            (reference, tr, xr, clock != "reference"),
            (device, td, yd, clock != "device"),
        ):
            _heading_steps(ch, tt, vv, lo, hi, interpolated, findings)
        xr, yd = np.unwrap(xr, period=360.0), np.unwrap(yd, period=360.0)

    if clock == "device":
        _missing_in_interpolated(reference, tr, lo, hi, findings, steps)
    elif clock == "reference":
        _missing_in_interpolated(device, td, lo, hi, findings, steps)

    def sample(shift, dev_t=None):
        """x, y at the clock's instants; the device (at `dev_t`, default its instants)
        compared with x(t - shift)."""
        td_ = td if dev_t is None else dev_t
        return _sample(clock, tr, xr, td_, yd, lo, hi, fs, shift, reference, device, heading, steps)

    t, x, y, c_idx, s_notes, s_findings = sample(0.0)
    _check_samples(t, lo, hi, min_overlap_s)
    if not heading:
        _refuse_wrapped(reference if clock == "reference" else device, t, x, y, c_idx)
    pair_fs = (t.size - 1) / (t[-1] - t[0])
    latency = _latency(x, y, pair_fs, max_lag_s, notes)
    retimed = _retimed(sample, td, t, x, y, pair_fs, latency, findings, notes)
    if retimed is not None:
        td, (t, x, y, c_idx, s_notes, s_findings) = retimed
        _check_samples(t, lo, hi, min_overlap_s)
        pair_fs = (t.size - 1) / (t[-1] - t[0])
        latency = _latency(x, y, pair_fs, max_lag_s, notes)
    if not absolute and np.isfinite(latency):
        _latency_start_finding(latency, start_diff, pair_fs, rezero, findings)
    compensated = bool(compensate_latency and np.isfinite(latency))
    if compensated:
        t, x, y, c_idx, s_notes, s_findings = sample(latency)
        _check_samples(t, t[0], t[-1], min_overlap_s)
        pair_fs = (t.size - 1) / (t[-1] - t[0])
        notes.append(f"device compared with the reference delayed by {latency:+.4g} s")
    notes += s_notes
    findings += s_findings
    _rate_finding(reference, tr, xr, device, td, lo, hi, findings, steps)
    if detrend is not None:
        from scipy import signal  # rare option: the CLI does not pay for scipy.signal

        x, y = signal.detrend(x, type=detrend), signal.detrend(y, type=detrend)
        notes.append(f"x and y detrended ({detrend})")
    return Pair(
        t=t,
        x=x,
        y=y,
        fs=float(pair_fs),
        unit=reference.unit,
        heading=bool(heading),
        overlap_s=(float(t[0]), float(t[-1])),
        latency_s=latency,
        latency_compensated=compensated,
        sources=(reference.source, device.source),
        notes=tuple(notes),
        t0=t0,
        quantity=quantity,
        findings=tuple(findings),
        clock=clock,
    )


def load_pair(
    log,
    bench=None,
    *,
    quantity: str | None = None,
    heading: bool | None = None,
    unit: str | None = None,
    fs: float | None = None,
    max_gap_s: float | None = None,
    on_gap: str = "refuse",
    rezero: bool = False,
    compensate_latency: bool = False,
    detrend: str | None = None,
    min_overlap_s: float = 10.0,
    max_lag_s: float | None = None,
    **read_options,
) -> Pair:
    """Read a device log and its bench/reference log (or one file holding both) and align them.

    Parameters
    ----------
    log : path or LogRecord
        The device log; alone, a CSV with time, reference and device columns.
    bench : path or LogRecord, optional
        The bench/reference log on its own clock (CSV or NMEA).
    quantity : {"heading", "roll", "pitch", "course"}, optional
        Channel to compare. By default: the CSV role columns (``reference``/``device``), or
        the single angle channel of the device log.
    heading : bool, optional
        Circular quantity. None: inferred from the quantity (heading, course) or from the
        names of the columns / sentences read (heading, hdg, yaw, course, cog; HDT, HDG, HDM,
        THS), with a ``heading_detected`` finding.
    unit : str, optional
        CSV unit for columns without one (see :func:`analysis.readers.read_log`).
    fs : float, optional
        Uniform output rate, Hz (see :func:`align`); for a CSV without time, its sample rate.
    max_gap_s, on_gap, rezero
        Holes and time base, see :func:`align` (`max_gap_s` is applied there, so that
        ``on_gap="split"`` can split a record the reader would refuse).
    compensate_latency, detrend, min_overlap_s, max_lag_s
        See :func:`align`.
    **read_options
        Further options of :func:`analysis.readers.read_log`, applied to both files.

    Returns
    -------
    Pair

    Raises
    ------
    LogFormatError
        A log cannot be read, or lacks the channel asked for; or :func:`align` refuses it
        (then `path` is the full path of the log, `line` its line).
    RecordTooShortError
        The overlap is too short.
    """
    asked_quantity = quantity
    read_kw = dict(read_options, unit=unit, quantity=quantity)
    device_rec = _as_record(log, read_kw, fs)
    bench_rec = None
    if bench is None:
        missing = [r for r in ("reference", "device") if r not in device_rec.channels]
        if missing:
            raise LogFormatError(
                device_rec.path or device_rec.source,
                device_rec.header_line,
                "missing column: no " + " and no ".join(missing) + " column",
                expected="columns named x/ref/reference/bench and y/device/dut/output, "
                "or reference_col=/device_col=, or a separate bench log",
                code="missing_channels",
                params={"missing": list(missing), "columns": list(device_rec.columns)},
            )
        ref_ch, dev_ch = device_rec.channels["reference"], device_rec.channels["device"]
    else:
        bench_rec = _as_record(bench, read_kw, fs)
        dev_ch = _pick(device_rec, "device", quantity)
        if quantity is None and dev_ch.name in (*_ANGLES, "heave", "rot"):
            quantity = dev_ch.name
        ref_ch = _pick(bench_rec, "reference", quantity)
    detected = None
    if heading is None:
        heading = quantity in _CIRCULAR
        names = _heading_names(
            (device_rec, dev_ch), (bench_rec if bench_rec is not None else device_rec, ref_ch)
        )
        if heading and asked_quantity is None:
            detected = (quantity, [n for n in names if n != quantity])
        elif not heading and names:
            heading, detected = True, (None, names)
    try:
        pair = align(
            ref_ch,
            dev_ch,
            heading=heading,
            fs=fs,
            min_overlap_s=min_overlap_s,
            compensate_latency=compensate_latency,
            max_lag_s=max_lag_s,
            detrend=detrend,
            quantity=quantity,
            rezero=rezero,
            max_gap_s=max_gap_s,
            on_gap=on_gap,
        )
        _refuse_constant((ref_ch, pair.x), (dev_ch, pair.y))
    except LogFormatError as err:
        for rec in (device_rec, bench_rec):
            if rec is not None and rec.path and err.path == rec.source:
                err.path = rec.path
                err.args = (str(err),)
                break
        raise
    if detected:
        what, names = detected
        why = ", ".join(
            ([f"the device channel is {what}"] if what else [])
            + (
                [f"read from {', '.join(names)}" if what else f"channels named {', '.join(names)}"]
                if names
                else []
            )
        )
        found = _finding(
            "heading_detected",
            f"Evaluated as a heading ({why}): the error was wrapped into (−180°, 180°].",
            quantity=what,
            names=list(names),
        )
        pair = dataclasses.replace(pair, findings=(found, *pair.findings))
    return pair


# --- helpers -------------------------------------------------------------------------------

_HEADING_NAME_RE = re.compile(
    r"(?:^|[^a-z])(heading|hdg|hdt|hdm|ths|yaw|course|cog)(?:$|[^a-z])", re.I
)
_MAX_HEADING_STEP_DEG = 90.0
_MIN_SAMPLES_PER_PERIOD = 6.0


def _finding(code: str, text: str, **values) -> dict:
    out = {"code": code, "text": text}
    for k, v in values.items():
        if isinstance(v, (float, np.floating)):
            v = float(v) if np.isfinite(v) else None
        elif isinstance(v, np.integer):
            v = int(v)
        out[k] = v
    return out


def _pct(v: float) -> str:
    return f"{100.0 * v:.0f} %"


def _where(channel: Channel, k: int) -> tuple[int | None, str]:
    """The file line of sample `k` (None and a sample/time phrase when the reader kept none)."""
    lines = getattr(channel, "lines", None)
    if lines is not None and len(lines) == len(channel):
        return int(lines[k]), ""
    return None, f"sample {k + 1} (1-based) at t = {float(channel.t[k]):.6g} s: "


def _heading_names(*recs_channels) -> list[str]:
    names = []
    for rec, ch in recs_channels:
        for name in (ch.name, getattr(rec, "sources", {}).get(ch.name)):
            if name and _HEADING_NAME_RE.search(str(name)) and str(name) not in names:
                names.append(str(name))
    return names


def _check_overlap(lo, hi, tr, min_overlap_s, told_clock):
    inside = int(np.count_nonzero((tr >= lo) & (tr <= hi)))
    if not hi - lo >= min_overlap_s or inside < 8:
        hint = (
            ""
            if told_clock
            else (
                "; the two logs' relative times were taken as one clock (rezero=True / --rezero "
                "takes both as starting at their first samples)"
            )
        )
        raise RecordTooShortError(
            f"the records overlap for {max(hi - lo, 0.0):.3g} s ({inside} reference samples), "
            f"need {min_overlap_s:g} s and 8 samples{hint}",
            duration_s=float(max(hi - lo, 0.0)),
            required_s=float(min_overlap_s),
            code="no_overlap" if not hi > lo else "overlap_too_short",
            params={
                "duration_s": float(max(hi - lo, 0.0)),
                "required_s": float(min_overlap_s),
                "samples": inside,
                "one_clock": not told_clock,
            },
        )


def _check_samples(t, lo, hi, min_overlap_s):
    if t.size < 8 or not t[-1] - t[0] >= min(min_overlap_s, hi - lo) - 1e-9:
        raise RecordTooShortError(
            f"the records overlap for {max(hi - lo, 0.0):.3g} s with {t.size} common instants, "
            f"need {min_overlap_s:g} s and 8 samples",
            duration_s=float(max(hi - lo, 0.0)),
            required_s=float(min_overlap_s),
            code="overlap_too_short",
            params={
                "duration_s": float(max(hi - lo, 0.0)),
                "required_s": float(min_overlap_s),
                "samples": int(t.size),
                "one_clock": False,
            },
        )


def _gaps(records, lo, hi, max_gap_s, on_gap, min_overlap_s, findings, steps):
    """Refuse the holes of both records inside [lo, hi], or keep the longest part between them.

    A hole is a time step longer than `max_gap_s` (default ``max(5 h, 0.25 s)`` with h the
    record's median step). Returns the (possibly narrowed) ``(lo, hi)``.
    """
    holes = []
    for ch, t in records:
        step, h = steps.diff(t), steps.median(t)
        limit = float(max_gap_s) if max_gap_s is not None else max(5.0 * h, 0.25)
        for k in np.flatnonzero((step > limit) & (t[1:] > lo) & (t[:-1] < hi)).tolist():
            holes.append((float(t[k]), float(t[k + 1]), ch, int(k), h, limit))
    if not holes:
        return lo, hi
    holes.sort(key=lambda v: v[0])
    if on_gap == "refuse":
        a, b, ch, k, h, limit = holes[0]
        line, prefix = _where(ch, k + 1)
        step = b - a
        raise GapError(
            ch.source,
            line,
            f"{prefix}a hole in time: {step:.4g} s from t = {float(ch.t[k]):.6g} s to "
            f"{float(ch.t[k + 1]):.6g} s (≈{max(round(step / h) - 1, 1)} samples missing at the "
            f"median step {h:.3g} s)",
            expected=f"time steps of at most {limit:.3g} s (max_gap_s), or on_gap='split' "
            "(--on-gap split) to evaluate the longest part between holes",
            gap_s=step,
            t_s=a,
            max_gap_s=limit,
            code="hole",
            params={
                "gap_s": step,
                "from_s": float(ch.t[k]),
                "to_s": float(ch.t[k + 1]),
                "missing": max(round(step / h) - 1, 1),
                "step_s": h,
                "max_gap_s": limit,
            },
        )
    segments, cur = [], lo
    for a, b, *_ in holes:
        if a > cur:
            segments.append((cur, min(a, hi)))
        cur = max(cur, b)
    if cur < hi:
        segments.append((cur, hi))
    seg_lo, seg_hi = max(segments, key=lambda s: s[1] - s[0]) if segments else (lo, lo)
    if not seg_hi - seg_lo >= min_overlap_s:
        raise RecordTooShortError(
            f"split at {len(holes)} holes, the longest part lasts {seg_hi - seg_lo:.3g} s, need "
            f"{min_overlap_s:g} s",
            duration_s=float(seg_hi - seg_lo),
            required_s=float(min_overlap_s),
            code="split_too_short",
            params={
                "holes": len(holes),
                "duration_s": float(seg_hi - seg_lo),
                "required_s": float(min_overlap_s),
            },
        )
    longest = max(holes, key=lambda v: v[1] - v[0])
    findings.append(
        _finding(
            "gap_split",
            f"{len(holes)} hole(s) in time (the longest {longest[1] - longest[0]:.4g} s, in "
            f"{longest[2].source}) split the overlap into {len(segments)} part(s); the longest "
            f"part, {seg_lo:.6g}–{seg_hi:.6g} s ({seg_hi - seg_lo:.4g} s of "
            f"{hi - lo:.4g} s), was evaluated.",
            n_holes=len(holes),
            longest_hole_s=longest[1] - longest[0],
            source=longest[2].source,
            n_parts=len(segments),
            kept_start_s=seg_lo,
            kept_end_s=seg_hi,
            kept_s=seg_hi - seg_lo,
            overlap_s=hi - lo,
        )
    )
    return seg_lo, seg_hi


def _heading_steps(ch, t, v, lo, hi, interpolated, findings):
    inside = (t[1:] > lo) & (t[:-1] < hi)
    if not np.any(inside):
        return
    d = np.abs(wrap_deg(np.diff(v)))
    d = np.where(inside, d, 0.0)
    k = int(np.argmax(d))
    if d[k] <= _MAX_HEADING_STEP_DEG:
        return
    if interpolated:
        line, prefix = _where(ch, k + 1)
        raise LogFormatError(
            ch.source,
            line,
            f"{prefix}the heading changes by {d[k]:.4g}° between successive samples "
            f"({v[k]:.6g}° → {v[k + 1]:.6g}°): interpolating it could alias a turn by 360°",
            code="heading_step",
            params={
                "step_deg": float(d[k]),
                "from_deg": float(v[k]),
                "to_deg": float(v[k + 1]),
                "limit_deg": _MAX_HEADING_STEP_DEG,
                "sample": prefix.rstrip(": "),
            },
            expected=f"successive headings within {_MAX_HEADING_STEP_DEG:g}°, or this log as "
            "the low-rate clock (the other log sampled faster)",
        )
    findings.append(
        _finding(
            "heading_steps_on_clock",
            f"The heading of {ch.source} changes by up to {d[k]:.4g}° between successive "
            "samples; it was compared at its own instants (the other log interpolated there), "
            "never interpolated itself.",
            source=ch.source,
            max_step_deg=float(d[k]),
        )
    )


def _check_align_options(reference, device, detrend, fs, on_gap, max_gap_s) -> None:
    """Refuse channels in different units and bad options of :func:`align`."""
    if reference.unit != device.unit:
        raise AnalysisError(
            f"reference {reference.name!r} is in {reference.unit}, device {device.name!r} in "
            f"{device.unit}"
        )
    if detrend not in (None, "constant", "linear"):
        raise AnalysisError(f"detrend must be None, 'constant' or 'linear', got {detrend!r}")
    if fs is not None and not fs > 0:
        raise AnalysisError(f"fs must be > 0 Hz, got {fs!r}")
    if on_gap not in ("refuse", "split"):
        raise AnalysisError(f"on_gap must be 'refuse' or 'split', got {on_gap!r}")
    if max_gap_s is not None and not max_gap_s > 0:
        raise AnalysisError(f"max_gap_s must be > 0 s, got {max_gap_s!r}")


def _time_base(reference, device, rezero, notes, findings):
    """Both records' times on the reference's time base: ``(tr, td, t0, start_diff)``.

    `start_diff` is the device's first time minus the reference's, as written.
    """
    tr = np.asarray(reference.t, dtype=float)
    td = np.asarray(device.t, dtype=float)
    start_diff = float(td[0] - tr[0])  # on the times as written (relative clocks)
    if reference.t0 is not None and device.t0 is not None:
        td = td + (device.t0 - reference.t0).total_seconds()
        notes.append("aligned by the absolute time of both logs")
        return tr, td, reference.t0, start_diff
    if rezero:
        findings.append(
            _finding(
                "rezeroed",
                f"Both logs were re-zeroed at their first samples as asked (each clock taken to "
                f"start with its own log); as written, the device log started {start_diff:.4g} s "
                "after the reference log.",
                start_diff_s=start_diff,
            )
        )
        return tr - tr[0], td - td[0], None, start_diff
    if reference.t0 is not None or device.t0 is not None:
        rel, other = (device, reference) if reference.t0 is not None else (reference, device)
        raise LogFormatError(
            rel.source,
            None,
            f"relative time only, while {other.source} has absolute time: the two logs cannot "
            "be put on one clock",
            expected="absolute time in both logs, relative time in both (one clock), or "
            "rezero=True (--rezero) to take both as starting together",
        )
    notes.append("both logs have relative time: taken as one clock, as written")
    return tr, td, None, start_diff


def _latency_start_finding(latency, start_diff, pair_fs, rezero, findings) -> None:
    """A finding when the latency of two relative clocks is much of their start difference."""
    step = 1.0 / pair_fs
    if abs(start_diff) >= 2 * step and abs(latency) >= 0.5 * abs(start_diff):
        findings.append(
            _finding(
                "latency_start_share",
                f"The estimated latency {latency:.3g} s is {_pct(abs(latency / start_diff))}"
                f" of the {start_diff:.4g} s between the first samples of the two logs: "
                "their relative clocks may not be one clock (or not start together); "
                "check how the logs were started.",
                latency_s=latency,
                start_diff_s=start_diff,
                share_pct=100.0 * abs(latency / start_diff),
                rezeroed=bool(rezero),
            )
        )


def _sample(clock, tr, xr, td, yd, lo, hi, fs, shift, reference, device, heading, steps):
    """x, y at the clock's instants, the device compared with x(t − shift).

    Returns ``(t, x, y, idx, notes, findings)``; `idx` maps each output sample to the clock
    record's sample (for naming its line).
    """
    notes: list[str] = []
    findings: list[dict] = []
    if clock == "grid":
        a, b = max(lo, tr[0] + shift), min(hi, tr[-1] + shift)
        t = a + np.arange(int(np.floor((b - a) * fs + 1e-9)) + 1) / fs
        x, y = np.interp(t - shift, tr, xr), np.interp(t, td, yd)
        idx = np.searchsorted(td, t).clip(0, td.size - 1)
        notes.append(f"both resampled onto a uniform {fs:g} Hz grid (linear interpolation)")
        if heading:
            y = x + wrap_deg(y - x)
        return t, x, y, idx, notes, findings
    if clock == "device":
        t, x, y, idx = _sample_at_device(tr, xr, td, yd, lo, hi, shift, heading, notes)
        own = device
    else:
        t, x, y, idx = _sample_at_reference(
            tr, xr, td, yd, lo, hi, shift, reference, device, heading, notes, findings
        )
        own = reference
    if t.size < 2:
        return t, x, y, idx, notes, findings
    h = _nominal_step(np.asarray(own.t, dtype=float), steps)
    step = np.diff(t)
    if step.min() < 0.5 * h or step.max() > 1.5 * h:
        t, x, y, idx = _on_median_grid(clock, t, x, y, idx, h, step, heading, notes, findings)
    return t, x, y, idx, notes, findings


def _sample_at_device(tr, xr, td, yd, lo, hi, shift, heading, notes):
    """The device clock: its samples as recorded, the reference interpolated there."""
    keep = (td >= lo) & (td <= hi) & (td - shift >= tr[0]) & (td - shift <= tr[-1])
    idx = np.flatnonzero(keep)
    t, y = td[idx], yd[idx]
    grid = _uniform(tr) if shift != 0.0 else None
    if shift == 0.0 and tr.size == td.size and np.array_equal(tr, td):
        x = xr[idx]  # one clock (a single CSV): the spline through xr is xr at its knots
    elif grid is not None:
        # a sub-sample delay of a uniformly sampled reference: band-limited (windowed sinc),
        # queries at least the kernel's half-width from either end
        u = (t - shift - grid[0]) / grid[1]
        inside = (u >= _SINC_EDGE) & (u <= tr.size - 1 - _SINC_EDGE)
        idx, t, y, u = idx[inside], t[inside], y[inside], u[inside]
        x = sinc_interpolate(xr, u)
        notes.append(
            f"reference delayed by {shift:+.4g} s by band-limited (windowed-sinc) interpolation"
        )
    elif tr.size >= 4:
        from scipy.interpolate import CubicSpline

        x = CubicSpline(tr, xr)(t - shift)
    else:
        x = np.interp(t - shift, tr, xr)
    notes.append(
        f"reference interpolated (cubic spline) at the device's {t.size} instants over "
        f"{t[-1] - t[0]:.4g} s (overlap {lo:.4g}–{hi:.4g} s): the device's samples are "
        "used as recorded"
    )
    if heading:
        y = x + wrap_deg(y - x)
    return t, x, y, idx


_SINC_EDGE = 16  # samples: the windowed sinc's half-width (analysis.timing)


def _uniform(t: np.ndarray) -> tuple[float, float] | None:
    """``(t0, h)`` when the instants lie on a uniform grid (within 0.1 % of a step), else
    None."""
    if t.size < 2 * _SINC_EDGE + 2:
        return None
    k = np.arange(t.size, dtype=float)
    h, a = _line_fit(k, t)
    if not h > 0 or float(np.max(np.abs(t - (a + h * k)))) > 1e-3 * h:
        return None
    return a, h


def _choose_clock(steps, tr, xr, td, yd, lo, hi, fs, heading) -> str:
    """ "grid" with `fs`; else the device, unless it is denser than a reference too sparse
    or rough to be interpolated at its instants (:func:`_spline_is_exact`)."""
    if fs is not None:
        return "grid"
    if steps.median(td) >= 0.99 * steps.median(tr):
        return "device"
    if heading:
        xr, yd = np.unwrap(xr, period=360.0), np.unwrap(yd, period=360.0)
    return "device" if _spline_is_exact(tr, xr, td, yd, lo, hi) else "reference"


def _latency(x, y, fs, max_lag_s, notes) -> float:
    """:func:`estimate_latency`, or NaN with a note when it is undefined."""
    try:
        return estimate_latency(x, y, fs, max_lag_s=max_lag_s)
    except AnalysisError as exc:
        notes.append(f"latency not estimated: {exc}")
        return float("nan")


def _retimed(sample, td, t, x, y, fs, latency, findings, notes):
    """The device re-timed by a significant clock drift, keeping the latency at the record's
    start: ``(td', sample(0, td'))`` with a finding and a note, or None when there is no
    drift.

    A trend counts only when re-timing lowers the error variance by at least 1 %: the
    drift then explains part of σ. A latency trend that is an artefact of the windows (the
    reference's interpolation error beating with the motion on a few short windows) does
    not, and is left alone.
    """
    drift = _clock_drift(t, x, y, fs, latency)
    if drift is None or not drift.significant:
        return None
    td_new = td - drift.drift_ppm * 1e-6 * (td - t[0])
    trial = sample(0.0, td_new)
    if trial[0].size < 8 or not np.var(trial[2] - trial[1]) <= 0.99 * np.var(y - x):
        return None
    findings.append(_drift_finding(drift))
    notes.append(
        f"device re-timed by its fitted clock ({drift.drift_ppm:+.4g} ppm from t = {t[0]:.4g} s)"
    )
    return td_new, trial


def _clock_drift(t, x, y, fs, latency) -> ClockDrift | None:
    """The latency's trend over the record (at most 32 windows of ≥ 60 s), or None."""
    if not np.isfinite(latency) or t.size < 2:
        return None
    window = max(60.0, float(t[-1] - t[0]) / 32.0)
    return estimate_clock_drift(t, x, y, fs, latency_s=latency, window_s=window)


def _drift_finding(drift: ClockDrift) -> dict:
    half = 0.5 * drift.latency_change_s
    return _finding(
        "clock_drift",
        f"The device clock drifts against the reference by {drift.drift_ppm:.3g} ppm "
        f"(± {drift.se_ppm:.2g} ppm, from the latency in {drift.n_windows} windows of "
        f"{drift.window_s:.3g} s: {1e3 * (drift.latency_mid_s - half):.4g} ms at the start, "
        f"{1e3 * (drift.latency_mid_s + half):.4g} ms at the end). The device was re-timed by "
        "the fitted clock (t' = t − ρ·(t − t_start): the clocks taken as set when the "
        "recording started) before the error was formed; uncorrected, the changing delay "
        "would add ẋ·δt to the error.",
        drift_ppm=drift.drift_ppm,
        se_ppm=drift.se_ppm,
        latency_start_ms=1e3 * (drift.latency_mid_s - half),
        latency_end_ms=1e3 * (drift.latency_mid_s + half),
        n_windows=drift.n_windows,
        window_s=drift.window_s,
        corrected=True,
    )


def _spline_is_exact(tr, xr, td, yd, lo, hi) -> bool:
    """Whether the reference may be interpolated at a denser device's instants.

    The cubic spline's error at step h is estimated from the splines through every 2nd and
    every 4th sample, evaluated at the samples left out: for a smooth record the error
    grows as h⁴, so the 4h error is ~16 times the 2h one and the error at h is the 2h one
    over 16. The device's instants are kept when the record is that smooth (ratio ≥ 8: a
    noisy or quantised reference, whose residuals do not shrink with h, keeps its own
    instants) and the error at h is at most 5 % of the error's rough σ (the device
    interpolated linearly at the reference instants): an uncorrelated spline error then
    moves σ by ≤ 0.13 % (0.05²/2), where interpolating a denser device lowers a white device
    noise by up to 29 %.
    """
    keep = np.flatnonzero((tr >= lo) & (tr <= hi))
    if keep.size < 64:
        return False
    t_in, x_in = tr[keep], xr[keep]
    from scipy.interpolate import CubicSpline

    def left_out(step: int) -> float:
        knots = slice(0, None, step)
        miss = np.setdiff1d(np.arange(step, t_in.size - step), np.arange(0, t_in.size, step))
        fit = CubicSpline(t_in[knots], x_in[knots])(t_in[miss])
        return float(np.sqrt(np.mean((fit - x_in[miss]) ** 2)))

    e2, e4 = left_out(2), left_out(4)
    sigma0 = float(np.std(np.interp(t_in, td, yd) - x_in))
    return e4 >= 8.0 * e2 and e2 / 16.0 <= 0.05 * sigma0


def _sample_at_reference(
    tr, xr, td, yd, lo, hi, shift, reference, device, heading, notes, findings
):
    """The reference clock: its samples as recorded, the device interpolated linearly there."""
    keep = (tr >= lo) & (tr <= hi) & (tr + shift >= td[0]) & (tr + shift <= td[-1])
    idx = np.flatnonzero(keep)
    t, x = tr[idx], xr[idx]
    tq = t + shift
    y = np.interp(tq, td, yd)
    notes.append(
        f"device interpolated (linearly) at the reference's {t.size} instants over "
        f"{t[-1] - t[0]:.4g} s (overlap {lo:.4g}–{hi:.4g} s): the reference is the "
        "sparser clock"
    )
    if heading:
        x = y + wrap_deg(x - y)
    pos = np.searchsorted(td, tq).clip(1, td.size - 1)
    frac = ((tq - td[pos - 1]) / (td[pos] - td[pos - 1])).clip(0.0, 1.0)
    change = math.sqrt(float(np.mean((1 - frac) ** 2 + frac**2))) - 1.0
    if change < -0.005:
        findings.append(
            _finding(
                "device_interpolated",
                f"The device ({device.fs:.4g} Hz) was interpolated linearly at the "
                f"{reference.fs:.4g} Hz reference instants (the sparser clock): an "
                f"uncorrelated device noise would show {_pct(-change)} lower in σ (the "
                "motion and slow errors are kept).",
                device_fs_hz=float(device.fs),
                clock_fs_hz=float(reference.fs),
                white_noise_change_pct=100.0 * change,
            )
        )
    return t, x, y, idx


def _on_median_grid(clock, t, x, y, idx, h, step, heading, notes, findings):
    """An irregular clock on a uniform grid at its median step `h`, nearest samples taken."""
    n = round(float(t[-1] - t[0]) / h) + 1
    grid = t[0] + np.arange(n) * h
    j = np.searchsorted(t, grid).clip(1, t.size - 1)
    j = np.where(np.abs(t[j - 1] - grid) <= np.abs(t[j] - grid), j - 1, j)
    filled = int(np.count_nonzero(np.abs(t[j] - grid) > 0.5 * h))
    dropped = int(t.size - np.unique(j).size)
    e_own = wrap_deg(y - x) if heading else y - x
    s_own, s_grid = float(np.std(e_own)), float(np.std(e_own[j]))
    moved = s_grid / s_own - 1.0 if s_own > 0 else 0.0
    role = clock
    notes.append(f"{role} clock irregular: put on a uniform grid at its median step")
    findings.append(
        _finding(
            "resampled_median_rate",
            f"The {role} clock is irregular (steps {step.min():.3g}–{step.max():.3g} s, "
            f"median {h:.3g} s): the error was taken at its own instants and put on a "
            f"uniform {1 / h:.4g} Hz grid, each grid point taking the nearest sample "
            f"({filled} points filled, {dropped} samples left out); σ at the own instants "
            f"{s_own:.4g}°, on the grid {s_grid:.4g}° ({100 * moved:.2g} %).",
            clock=role,
            min_step_s=float(step.min()),
            max_step_s=float(step.max()),
            median_step_s=h,
            n_filled=filled,
            n_dropped=dropped,
            sigma_own_deg=s_own,
            sigma_grid_deg=s_grid,
            sigma_change_pct=100.0 * moved,
        )
    )
    return grid, x[j], y[j], idx[j]


def _nominal_step(t: np.ndarray, steps: _Steps | None = None) -> float:
    """The record's nominal step, s: the median step of the steps below 1.5 median steps
    (missing samples left out), refined by a least-squares line of the instants on their
    sample numbers k = round((t - a) / step), a the fitted start, over spans doubling
    from 128 steps so that k stays exact while the step is refined)."""
    steps = steps or _Steps()
    step, med = steps.diff(t), steps.median(t)
    h = float(np.median(step[step < 1.5 * med]))
    a, span, d = float(t[0]), 128, t - t[0]
    while True:
        m = int(np.searchsorted(d, span * h, side="right"))  # t increasing: a prefix
        tt, k_fit = t[:m], None
        for _ in range(2):  # k from the fitted line, not from the (jittered) first instant
            k = np.round((tt - a) / h)
            if m < 3 or k[-1] <= k[0] or (k_fit is not None and np.array_equal(k, k_fit)):
                break  # (the same k would give the same line again)
            h, a = _line_fit(k, tt)
            k_fit = k
        if m == t.size:
            return h
        span *= 2


class _Steps:
    """``np.diff(t)`` and its median for the time arrays of one :func:`align` call, each
    computed once (the same instants are asked for up to eight times; a median of 900 000
    steps costs tens of ms). Keyed by identity; it holds the arrays, so an id is not reused."""

    def __init__(self) -> None:
        self._memo: dict[int, list] = {}

    def _entry(self, t: np.ndarray) -> list:
        e = self._memo.get(id(t))
        if e is None or e[0] is not t:
            e = self._memo[id(t)] = [t, np.diff(t), None]
        return e

    def diff(self, t: np.ndarray) -> np.ndarray:
        return self._entry(t)[1]

    def median(self, t: np.ndarray) -> float:
        e = self._entry(t)
        if e[2] is None:
            e[2] = float(np.median(e[1]))
        return e[2]


def _line_fit(k: np.ndarray, t: np.ndarray) -> tuple[float, float]:
    """Least-squares line ``t ≈ h k + a``: slope and intercept from centred sums (what
    ``np.polyfit(k, t, 1)`` returns, without building its Vandermonde matrix)."""
    k_mean, t_mean = float(k.mean()), float(t.mean())
    dk = k - k_mean
    h = float(np.sum(dk * (t - t_mean)) / np.sum(dk * dk))  # not np.dot: no BLAS threads
    return h, t_mean - h * k_mean


def _detrend_linear(v: np.ndarray) -> np.ndarray:
    """`v` minus its least-squares line on the sample number (``scipy.signal.detrend``)."""
    k = np.arange(v.size, dtype=float)
    h, a = _line_fit(k, v)
    return v - (h * k + a)


def _cross_correlation(u: np.ndarray, v: np.ndarray, kmax: int):
    """``r(k) = Σ_m u_m v_{m+k}`` for ``|k| ≤ kmax`` by one zero-padded FFT (no circular
    wrap: ``nfft ≥ n + kmax``); returns ``(r, lags)`` with lags ``-kmax … kmax``."""
    n = u.size
    nfft = next_fast_len(n + kmax)
    c = np.fft.irfft(np.conj(np.fft.rfft(u, nfft)) * np.fft.rfft(v, nfft), nfft)
    return np.concatenate([c[nfft - kmax :], c[: kmax + 1]]), np.arange(-kmax, kmax + 1)


def _refuse_wrapped(ch, t, x, y, idx):
    if ch.unit != "deg" or t.size < 2:
        return
    e = y - x
    jump = np.abs(np.diff(e)) > 180.0
    bad = np.flatnonzero((np.abs(e) > 180.0) | np.r_[False, jump])
    if bad.size == 0:
        return
    k = int(bad[0])
    line, prefix = _where(ch, int(idx[k]))
    what = (
        f"jumps from {e[k - 1]:.5g}° to {e[k]:.5g}°"
        if k > 0 and jump[k - 1]
        else f"reaches {e[k]:.5g}°"
    )
    raise LogFormatError(
        ch.source,
        line,
        f"{prefix}the error y − x {what} (a heading across north?)",
        code="heading_error_jump",
        params={
            "from_deg": float(e[k - 1]) if k > 0 and jump[k - 1] else None,
            "to_deg": float(e[k]),
            "sample": prefix.rstrip(": "),
        },
        expected="heading=True (--heading) for a heading or course, which wraps the error "
        "into (−180°, 180°]",
    )


def _refuse_constant(*channels) -> None:
    """Refuse a reference or device that does not vary over the overlap.

    A constant reference is no motion (no dynamic-mode test: formula 1 has no motion band);
    a constant device is a frozen or disconnected output. Both were accepted before and then
    failed or gave NaN shares in the analysis; here the upload is refused with the reason
    (code ``constant_signal``, params ``role``, ``column``, ``value``).
    """
    for ch, v in channels:
        if v.size and np.ptp(v) == 0:
            raise LogFormatError(
                ch.source,
                None,
                f"the {ch.name} channel does not vary over the record (every sample is "
                f"{float(v[0]):.6g} {ch.unit}): no motion to test, or a frozen output",
                code="constant_signal",
                params={"channel": ch.name, "value": float(v[0]), "unit": ch.unit},
                expected="a record of the bench moving, with both signals varying",
            )


def _rate_finding(reference, tr, xr, device, td, lo, hi, findings, steps):
    """A finding when the device samples too few points per period of the motion."""
    keep = (tr >= lo) & (tr <= hi)
    v = xr[keep]
    if v.size < 16 or device.t.size < 2:
        return
    fs_ref = (v.size - 1) / (tr[keep][-1] - tr[keep][0])
    f, p = _periodogram(v, fs_ref)
    total = float(p[1:].sum())
    if not total > 0:
        return
    f99 = float(f[1:][np.searchsorted(np.cumsum(p[1:]) / total, 0.99)])
    fs_dev = 1.0 / steps.median(td)
    if fs_dev < _MIN_SAMPLES_PER_PERIOD * f99:
        findings.append(
            _finding(
                "low_device_rate",
                f"The device samples at {fs_dev:.4g} Hz, {fs_dev / f99:.3g} samples per period "
                f"of the highest motion frequency {f99:.3g} Hz (99 % of the reference's "
                f"variance lies below it): dynamic errors above {fs_dev / 2:.3g} Hz alias into "
                f"the error and the latency resolves coarsely; at least "
                f"{_MIN_SAMPLES_PER_PERIOD * f99:.3g} Hz is expected.",
                device_fs_hz=fs_dev,
                motion_hi_hz=f99,
                samples_per_period=fs_dev / f99,
            )
        )


def _periodogram(v: np.ndarray, fs: float):
    """One-sided periodogram of the linearly detrended `v` (what
    ``scipy.signal.periodogram(v, fs, detrend="linear")`` returns): frequencies, Hz, and the
    density ``G_k = 2 |V_k|² / (fs n)`` (DC and, for even n, Nyquist not doubled)."""
    n = v.size
    spec = np.fft.rfft(_detrend_linear(v))
    p = (spec.real**2 + spec.imag**2) / (fs * n)
    p[1 : None if n % 2 else -1] *= 2.0
    return np.arange(p.size) * (fs / n), p


def _missing_in_interpolated(ch, t, lo, hi, findings, steps):
    step, h = steps.diff(t), steps.median(t)
    inside = (t[1:] > lo) & (t[:-1] < hi) & (step > 1.5 * h)
    n = int(np.count_nonzero(inside))
    if n:
        findings.append(
            _finding(
                "interpolated_across_missing",
                f"{ch.source} has {n} step(s) longer than 1.5 median steps (up to "
                f"{float(step[inside].max()):.3g} s, median {h:.3g} s) inside the overlap: it "
                "was interpolated across them.",
                source=ch.source,
                n_steps=n,
                max_step_s=float(step[inside].max()),
                median_step_s=h,
            )
        )


def _as_record(log, read_kw: dict[str, Any], fs: float | None) -> LogRecord:
    if isinstance(log, LogRecord):
        return log
    path = Path(log)
    # one load: the format is sniffed from the bytes read_log loads; the unit option is for
    # the CSV side of a CSV/NMEA pair
    kw: dict[str, Any] = {**read_kw, "fs": fs}
    return read_log(path, **kw, unit_csv_only=True)


def _pick(record: LogRecord, role: str, quantity: str | None) -> Channel:
    chans = record.channels
    if quantity is not None and quantity in chans:
        return chans[quantity]
    if role in chans:
        return chans[role]
    if quantity is None:
        angles = [c for name, c in chans.items() if name in _ANGLES]
        if len(angles) == 1:
            return angles[0]
    if record.fmt == "csv" and len(chans) == 1:
        return next(iter(chans.values()))  # a bench CSV with one value column
    raise LogFormatError(
        record.path or record.source,
        record.header_line,
        f"missing column: no {quantity or role} channel; found " + ", ".join(chans),
        expected=f"a {role} column or a {quantity or 'heading/roll/pitch'} channel "
        "(pass quantity=)",
    )
