"""Sub-sample timing of a reference/device pair: band-limited interpolation, the latency
peak, and a device clock that drifts against the reference.

The error :math:`\\varepsilon(t) = y(t) - x(t)` (Gryazin & Belova 2025, formula 2) is only as
good as the instants at which x and y are compared: a timing error :math:`\\delta t` adds
:math:`\\dot x\\,\\delta t` to ε, and on a bench moving at 5 °/s one millisecond is 0.005°.
This module holds the three timing tools :func:`analysis.prepare.align` uses:

- :func:`sinc_interpolate` — values of a uniformly sampled, band-limited signal at fractional
  sample positions (a Kaiser-windowed sinc, the band-limited delay of [2]_), used to compare
  the device with the reference delayed by a sub-sample latency;
- :func:`refine_peak` — the fractional position of a cross-correlation maximum by the same
  interpolation (a parabola through three lags is biased by up to a tenth of a sample on a
  broad-band motion);
- :func:`estimate_clock_drift` — the latency in consecutive windows and its least-squares
  trend: a device clock fast by ρ makes the latency grow as :math:`L(t) = L_0 + \\rho t`.

References
----------
.. [1] D. G. Gryazin, O. O. Belova, "Method of estimating the error of navigation devices
       using laboratory benches under conditions close to operation on board a ship",
       Gyroscopy and Navigation, 2025, vol. 33, no. 2 (129), pp. 131-141.
.. [2] T. I. Laakso, V. Välimäki, M. Karjalainen, U. K. Laine, "Splitting the unit delay:
       tools for fractional delay filter design", IEEE Signal Processing Magazine, 1996,
       13(1), pp. 30-60 (windowed-sinc fractional delay, sec. III.A).
.. [3] J. S. Bendat, A. G. Piersol, *Random Data*, 4th ed., Wiley, 2010, sec. 5.1.2.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["ClockDrift", "estimate_clock_drift", "refine_peak", "sinc_interpolate"]

_HALF_WIDTH = 16  # taps each side of the windowed sinc
_BETA = 8.0  # Kaiser window shape: side lobes near −80 dB
_CHUNK = 1 << 15

# A drift is corrected when its trend is this many standard errors from zero and moves the
# latency by at least this much over the record (below it the timing error is < 1 ms).
_DRIFT_T = 6.0
_DRIFT_MIN_S = 1e-3
_WINDOW_S = 60.0
_MIN_WINDOWS = 4
_WINDOW_SAMPLES = 4096  # samples of a window's middle used for its delay


def _kernel_exact(d: np.ndarray, half_width: int) -> np.ndarray:
    """Kaiser-windowed sinc at offsets `d` (samples); 0 outside ``|d| < half_width``."""
    z = np.clip(1.0 - (d / half_width) ** 2, 0.0, None)
    return np.sinc(d) * np.i0(_BETA * np.sqrt(z)) / np.i0(_BETA)


_TABLE_STEPS = 2048  # table points per sample: linear interpolation error < 1e-7
_TABLES: dict[int, np.ndarray] = {}


def _kernel(d: np.ndarray, half_width: int) -> np.ndarray:
    """:func:`_kernel_exact` from a table (``np.i0`` is a slow series in Python)."""
    table = _TABLES.get(half_width)
    if table is None:
        grid = np.linspace(-half_width, half_width, 2 * half_width * _TABLE_STEPS + 1)
        table = _TABLES[half_width] = _kernel_exact(grid, half_width)
    pos = (np.clip(d, -half_width, half_width) + half_width) * _TABLE_STEPS
    i = np.minimum(pos.astype(np.int64), table.size - 2)
    frac = pos - i
    return table[i] * (1.0 - frac) + table[i + 1] * frac


def sinc_interpolate(v, u, *, half_width: int = _HALF_WIDTH) -> np.ndarray:
    """Band-limited interpolation of uniformly sampled `v` at fractional sample positions `u`.

    Parameters
    ----------
    v : array_like
        Samples :math:`v_n` at :math:`t_n = t_0 + n h` (1-D).
    u : array_like
        Positions in samples, :math:`u = (t - t_0)/h`; need not be integers or sorted.
    half_width : int
        Taps on each side, :math:`W`.

    Returns
    -------
    ndarray
        :math:`\\hat v(u) = \\sum_n v_n\\,k(u - n) / \\sum_n k(u - n)`, with the Kaiser-windowed
        sinc :math:`k(d) = \\mathrm{sinc}(d)\\,I_0(\\beta\\sqrt{1-(d/W)^2})/I_0(\\beta)` for
        :math:`|d| < W` [2]_. Normalising by the weight sum makes a constant exact. Within
        :math:`W` samples of either end the kernel is truncated (less accurate): callers keep
        their queries away from the ends.

    Notes
    -----
    For a signal band-limited below 0.8 of the Nyquist frequency the relative error is
    below :math:`10^{-4}` (β = 8, W = 16), where a cubic spline's grows as
    :math:`(\\omega h)^4/384` (5·10⁻⁴ at 0.4 of Nyquist).
    """
    v = np.asarray(v, dtype=float)
    u = np.asarray(u, dtype=float)
    offs = np.arange(-half_width + 1, half_width + 1)
    if u.ndim == 1 and u.size > 1 and np.allclose(np.diff(u), 1.0, rtol=0.0, atol=1e-6):
        # unit steps (a constant delay of a uniform record): one fractional offset, so one
        # set of weights, applied as a correlation
        n0 = math.floor(u[0])
        if n0 + offs[0] >= 0 and n0 + u.size - 1 + offs[-1] < v.size:
            w = _kernel(u[0] - n0 - offs.astype(float), half_width)
            seg = v[n0 + offs[0] : n0 + u.size + offs[-1]]
            return np.correlate(seg, w / np.sum(w), mode="valid")
    out = np.empty(u.shape, dtype=float)
    flat_u, flat_out = u.reshape(-1), out.reshape(-1)
    for a in range(0, flat_u.size, _CHUNK):
        uu = flat_u[a : a + _CHUNK]
        n0 = np.floor(uu).astype(np.int64)
        idx = n0[:, None] + offs[None, :]
        w = _kernel((uu - n0)[:, None] - offs[None, :], half_width)
        w[(idx < 0) | (idx >= v.size)] = 0.0
        vals = v[idx.clip(0, v.size - 1)]
        flat_out[a : a + _CHUNK] = np.sum(vals * w, axis=1) / np.sum(w, axis=1)
    return out


def refine_peak(r, i: int, *, half_width: int = _HALF_WIDTH) -> float:
    """Fractional position of the maximum of a band-limited sequence near its sample `i`.

    Parameters
    ----------
    r : array_like
        A sampled band-limited function (a cross-correlation over lags).
    i : int
        Index of its largest sample.

    Returns
    -------
    float
        :math:`\\delta \\in [-1, 1]` such that :func:`sinc_interpolate` of `r` is largest at
        ``i + δ``: a grid of 0.01 sample, then a parabola through the best three grid points.
        0 at either end of `r`.
    """
    r = np.asarray(r, dtype=float)
    if i <= 0 or i >= r.size - 1:
        return 0.0
    grid = np.linspace(-1.0, 1.0, 201)
    vals = sinc_interpolate(r, i + grid, half_width=half_width)
    j = int(np.argmax(vals))
    if 0 < j < grid.size - 1:
        denom = vals[j - 1] - 2.0 * vals[j] + vals[j + 1]
        if denom < 0:
            return float(grid[j] + 0.01 * 0.5 * (vals[j - 1] - vals[j + 1]) / denom)
    return float(grid[j])


@dataclass(frozen=True)
class ClockDrift:
    """The trend of the latency over the record (:func:`estimate_clock_drift`).

    Attributes
    ----------
    drift_ppm : float
        :math:`\\hat\\rho`, parts per million: the device clock runs fast (its latency grows)
        when positive.
    se_ppm : float
        Standard error of :math:`\\hat\\rho` from the windows' scatter about the line.
    latency_mid_s : float
        Latency at `t_mid_s`, s.
    t_mid_s : float
        Middle of the record on the pair's time base, s.
    duration_s : float
        Length of the record, s.
    window_s : float
        Window length, s.
    n_windows : int
        Windows whose latency entered the fit.
    significant : bool
        ``|ρ̂| ≥ 6 SE`` and the latency moves by ≥ 1 ms over the record: the clock is
        re-timed (:func:`analysis.prepare.align`).
    """

    drift_ppm: float
    se_ppm: float
    latency_mid_s: float
    t_mid_s: float
    duration_s: float
    window_s: float
    n_windows: int
    significant: bool

    @property
    def latency_change_s(self) -> float:
        """Latency at the end minus at the start, s: :math:`\\hat\\rho\\,T`."""
        return self.drift_ppm * 1e-6 * self.duration_s

    def to_dict(self) -> dict:
        return asdict(self)


def _window_latency(t, x, y, a: int, b: int, latency_s: float, fs: float) -> float | None:
    """Least-squares delay of `y` behind `x` on the window ``[a, b)`` (Gauss-Newton from the
    record's latency, three steps, over at most ``_WINDOW_SAMPLES`` samples of its middle),
    or None when the reference does not move (NaN when the window is too close to an end of
    the record for the shift). x is interpolated band-limited
    (:func:`sinc_interpolate`) on uniform instants, by a cubic spline otherwise."""
    if b - a > _WINDOW_SAMPLES:
        a = (a + b - _WINDOW_SAMPLES) // 2
        b = a + _WINDOW_SAMPLES
    margin = math.ceil((abs(latency_s) + 1.0) * fs) + _HALF_WIDTH + 4
    a, b = max(a, margin), min(b, t.size - margin)  # shifted queries stay inside the record
    if b - a < 16:
        return math.nan
    lo, hi = a - margin, b + margin
    tl, xl = t[lo:hi], x[lo:hi]
    k = np.arange(tl.size, dtype=float)
    h, t0 = np.polyfit(k, tl, 1)
    if h > 0 and float(np.max(np.abs(tl - (t0 + h * k)))) <= 1e-3 * h:
        dt = 0.25 * h

        def value(ts):
            return sinc_interpolate(xl, (ts - t0) / h)

        def slope(ts):
            return (value(ts + dt) - value(ts - dt)) / (2.0 * dt)
    else:
        from scipy.interpolate import CubicSpline

        spline = CubicSpline(tl, xl)
        value, slope = spline, spline.derivative()
    tw, yw = t[a:b], y[a:b]
    lw = float(latency_s)
    for _ in range(3):
        ts = tw - lw
        r = yw - value(ts)
        d = slope(ts)
        r, d = r - r.mean(), d - d.mean()
        dd = float(np.sum(d * d))
        if not dd > 0:
            return None
        lw -= float(np.sum(r * d)) / dd
    return lw


def estimate_clock_drift(
    t, x, y, fs: float, *, latency_s: float = 0.0, window_s: float = _WINDOW_S
) -> ClockDrift | None:
    """The latency in consecutive windows and its least-squares trend.

    Parameters
    ----------
    t : array_like
        Instants of the pair, s (one time base).
    x, y : array_like
        Reference and device at those instants (headings unwrapped).
    fs : float
        Sample rate of the pair, Hz.
    latency_s : float
        Latency of the whole record (:func:`analysis.prepare.estimate_latency`): each window
        searches ±1 s about it, so a periodic motion cannot make a window pick a neighbouring
        peak.
    window_s : float
        Window length, s (60 s: long enough for a sharp peak at roll and yaw periods).

    Returns
    -------
    ClockDrift or None
        None when fewer than four windows fit in the record or a window's motion does not
        vary (the latency is then undefined).

    Notes
    -----
    In each window the delay minimises :math:`\\sum_k [y_k - \\bar y - x(t_k - L) + \\bar x]^2`
    (Gauss–Newton on a band-limited interpolation of x, started at `latency_s`): on the
    undifferenced signals, a white device noise σ gives :math:`\\mathrm{SE}(L_w) = \\sigma /
    \\sqrt{\\sum \\dot x_k^2}` (0.6 ms for 0.05° on a 60 s window of a 3.5 °/s motion). A
    device clock that runs fast by ρ stamps the instant :math:`t` as
    :math:`t(1 + \\rho) + c`, so at equal stamps :math:`y(s) \\approx x(s - L(s))` with
    :math:`L(s) = c + \\rho s`. The latencies :math:`L_w` of the windows (centres
    :math:`t_w`) give :math:`\\hat\\rho` by least squares, with the standard error
    :math:`s_e/\\sqrt{\\sum (t_w - \\bar t)^2}` of the residual scatter :math:`s_e`. One pass
    drops windows more than 5 MAD from the line (a window whose peak was mis-picked).
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    duration = float(t[-1] - t[0]) if t.size > 1 else 0.0
    n_win = int(duration // window_s)
    if n_win < _MIN_WINDOWS or not fs > 0 or t.size < 4:
        return None
    edges = t[0] + window_s * np.arange(n_win + 1)
    cut = np.searchsorted(t, edges)
    centres, lat = [], []
    for a, b in itertools.pairwise(cut):
        if b - a < 16:
            continue
        lw = _window_latency(t, x, y, int(a), int(b), latency_s, fs)
        if lw is None:
            return None
        if math.isnan(lw):
            continue  # too close to an end of the record for the shifted window
        centres.append(0.5 * (t[a] + t[b - 1]))
        lat.append(lw)
    tc, lv = np.asarray(centres), np.asarray(lat)
    for _ in range(2):
        if tc.size < _MIN_WINDOWS:
            return None
        slope, icpt = np.polyfit(tc - tc.mean(), lv, 1)
        resid = lv - (slope * (tc - tc.mean()) + icpt)
        mad = float(np.median(np.abs(resid - np.median(resid))))
        keep = np.abs(resid) <= 5.0 * 1.4826 * mad + 1e-12
        if keep.all():
            break
        tc, lv = tc[keep], lv[keep]
    sxx = float(np.sum((tc - tc.mean()) ** 2))
    dof = tc.size - 2
    se_resid = math.sqrt(float(np.sum(resid**2)) / dof) if dof > 0 else math.inf
    # a floor of 1 µs per window: a noiseless simulation would otherwise be "infinitely" sure
    se = max(se_resid, 1e-6) / math.sqrt(sxx)
    t_mid = 0.5 * (t[0] + t[-1])
    lat_mid = float(icpt + slope * (t_mid - tc.mean()))
    significant = bool(abs(slope) >= _DRIFT_T * se and abs(slope) * duration >= _DRIFT_MIN_S)
    return ClockDrift(
        drift_ppm=float(slope * 1e6),
        se_ppm=float(se * 1e6),
        latency_mid_s=lat_mid,
        t_mid_s=float(t_mid),
        duration_s=duration,
        window_s=float(window_s),
        n_windows=int(tc.size),
        significant=significant,
    )
