"""Running estimates of a record that grows: Welch's error PSD, σ, its interval, ν.

A live run (``dynerr_web.testing.benchruns.live``) shows σ every second while the bench
moves. Recomputing :func:`analysis.spectral.evaluate` on the whole record each second costs
``O(N log N)`` per second on a record that only grew by ``fs`` samples; :class:`RunningWelch`
keeps the sums of Welch's estimate instead and adds each new segment once (``O(fs)`` per
second). The final result of a run is always :func:`~analysis.spectral.evaluate` on the whole
stored log; this is the live view of it.

The estimate is Welch's [1]: segments of ``nperseg`` samples, 50 % overlap, periodic Hann
window, every segment centred on the mean of all samples so far (not on its own mean: that
would take the variance of the segment means out of σ², a bias of a few per cent for a
correlated error; the sums of the segments' transforms give the centring on any mean later,
``|W(ε − m)|² = |W(ε)|² − 2m·Re(Ŵ*·W(ε)) + m²|Ŵ|²``), the one-sided density of the error
``ε = y − x`` (wrapped into (−180°, 180°] for headings)

    G(f) = 2·mean_s |Σ_t w_t ε_{s,t} e^{−j2πft/fs}|² / (fs·Σ w²),     σ² = ∫₀^{fs/2} G df,

the area by the trapezoid rule, as :func:`analysis.spectral.evaluate` takes Welch's. The
degrees of freedom of σ² follow Bartlett's formula for the variance of a variance [2],
``ν = 2σ⁴/Var(σ̂²) = N·R(0)²/Σ_{|k|<L/2} (1 − |k|/N)·R(k)²``, with ``R`` the error's
autocovariance from the averaged periodogram of the segments each centred on its own mean (its
inverse transform divided by the window's own autocorrelation, [1]; the common centring
would leave the segment means' variance at every lag) over the first half-segment of lags,
and the interval of σ is the χ² interval with ν degrees of freedom
(:func:`analysis._engine._sigma_ci`).

References
----------
.. [1] P. D. Welch, "The use of fast Fourier transform for the estimation of power spectra",
   IEEE Trans. Audio Electroacoust. 15 (1967) 70–73.
.. [2] M. S. Bartlett, "On the theoretical specification and sampling properties of
   autocorrelated time-series", J. R. Statist. Soc. Suppl. 8 (1946) 27–41.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from analysis._engine import _hann, _sigma_ci
from analysis.angles import wrap_deg
from analysis.errors import AnalysisError

__all__ = ["RunningEstimate", "RunningWelch", "StreamPairing"]


@dataclass(frozen=True)
class RunningEstimate:
    """The running estimate after the samples given so far.

    Attributes
    ----------
    n : int
        Samples given.
    n_segments : int
        Complete Welch segments in the estimate.
    fs_hz : float
        Sample rate, Hz.
    mean_deg : float
        Mean error of all samples, deg.
    sigma_time_deg : float
        Standard deviation of all samples of the error (1/N), deg.
    sigma_deg : float
        ``√∫G df`` of the complete segments, deg (NaN before the first segment).
    sigma_ci95_deg : tuple of float
        χ² 95 % interval of σ with ``dof_sigma`` degrees of freedom, deg.
    dof_sigma : float
        Bartlett's ν of σ² (see the module).
    f_hz, psd_deg2_per_hz : ndarray
        The error PSD so far (one-sided), Hz and deg²/Hz.
    psd_x_deg2_per_hz : ndarray
        The reference's (bench motion's) PSD on the same grid, deg²/Hz.
    """

    n: int
    n_segments: int
    fs_hz: float
    mean_deg: float
    sigma_time_deg: float
    sigma_deg: float
    sigma_ci95_deg: tuple[float, float]
    dof_sigma: float
    f_hz: np.ndarray
    psd_deg2_per_hz: np.ndarray
    psd_x_deg2_per_hz: np.ndarray


class RunningWelch:
    """Welch's error PSD, σ and ν of a record fed piece by piece (:meth:`extend`).

    Parameters
    ----------
    fs : float
        Sample rate, Hz.
    nperseg : int
        Segment length, samples (≥ 8); overlap ``nperseg // 2``.
    heading : bool
        Wrap the error into (−180°, 180°].

    Notes
    -----
    Each :meth:`extend` costs the new samples' segments only; the state is the sums of the
    periodograms, the last ``nperseg`` samples and the running moments of ε (Welford).
    """

    def __init__(self, fs: float, nperseg: int, *, heading: bool = False) -> None:
        if not (math.isfinite(fs) and fs > 0):
            raise AnalysisError(f"fs must be a positive number of Hz, got {fs!r}")
        if int(nperseg) < 8:
            raise AnalysisError(f"nperseg must be at least 8 samples, got {nperseg!r}")
        self.fs = float(fs)
        self.nperseg = int(nperseg)
        self.step = self.nperseg - self.nperseg // 2
        self.heading = bool(heading)
        self._win = _hann(self.nperseg)
        self._scale = 2.0 / (self.fs * float(np.sum(self._win**2)))
        size = self.nperseg // 2 + 1
        self._sum_e = np.zeros(size)  # Σ_s |W_s(ε)|², W_s the windowed segment's transform
        self._sum_x = np.zeros(size)
        self._lin_e = np.zeros(size, dtype=complex)  # Σ_s W_s(ε): to centre on the mean later
        self._lin_x = np.zeros(size, dtype=complex)
        self._w_hat = np.fft.rfft(self._win)
        # the window's own autocorrelation over the first half-segment of lags, Σw² = 1
        w_pad = np.fft.rfft(self._win, 2 * self.nperseg)
        c_w = np.fft.irfft(np.abs(w_pad) ** 2, 2 * self.nperseg)[: self.nperseg // 2]
        self._c_w = c_w / c_w[0]
        self._sum_xs = 0.0  # Σ of x over the segments (each sample once per segment)
        self._sum_own = np.zeros(size)  # Σ_s |W_s(ε − mean_s)|²
        self._segments = 0
        # samples not yet in a segment: those from the next segment's start on
        self._tail_e = np.zeros(0)
        self._tail_x = np.zeros(0)
        self.n = 0
        self._mean = 0.0
        self._m2 = 0.0

    def extend(self, x, y) -> None:
        """Add the next samples of the reference `x` and the device `y`, deg."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if x.shape != y.shape or x.ndim != 1:
            raise AnalysisError("x and y must be 1-D arrays of one length")
        if x.size == 0:
            return
        e = y - x
        if self.heading:
            e = wrap_deg(e)
        # Welford/Chan: the running mean and sum of squares of ε, the new block at once
        nb = e.size
        mb = float(np.mean(e))
        m2b = float(np.sum((e - mb) ** 2))
        total = self.n + nb
        delta = mb - self._mean
        self._mean += delta * nb / total
        self._m2 += m2b + delta * delta * self.n * nb / total
        self.n = total
        te = np.concatenate([self._tail_e, e])
        tx = np.concatenate([self._tail_x, x])
        seg, step = self.nperseg, self.step
        k = 0 if te.size < seg else 1 + (te.size - seg) // step
        if k:
            from numpy.lib.stride_tricks import sliding_window_view

            for src, power, spectrum in (
                (te, self._sum_e, self._lin_e),
                (tx, self._sum_x, self._lin_x),
            ):
                segs = sliding_window_view(src, seg)[::step][:k]
                spec = np.fft.rfft(segs * self._win, axis=1)
                power += np.sum(spec.real**2 + spec.imag**2, axis=0)
                spectrum += np.sum(spec, axis=0)
                if src is tx:
                    self._sum_xs += float(np.sum(segs))
                else:  # each segment on its own mean: the correlation ν is read from
                    own = spec - segs.mean(axis=1, keepdims=True) * self._w_hat
                    self._sum_own += np.sum(own.real**2 + own.imag**2, axis=0)
            self._segments += k
        start = k * step
        self._tail_e = te[start:].copy()
        self._tail_x = tx[start:].copy()

    def estimate(self) -> RunningEstimate:
        """The estimate of the samples given so far."""
        f = np.fft.rfftfreq(self.nperseg, 1.0 / self.fs)
        if self._segments == 0:
            nan = float("nan")
            empty = np.full(f.size, nan)
            sd = math.sqrt(self._m2 / self.n) if self.n else nan
            return RunningEstimate(
                self.n, 0, self.fs, self._mean if self.n else nan, sd, nan, (nan, nan), nan,
                f, empty, empty.copy(),
            )  # fmt: skip
        k = self._scale / self._segments
        G = self._centred(self._sum_e, self._lin_e, self._mean) * k
        mean_x = self._sum_xs / (self._segments * self.nperseg)
        Gx = self._centred(self._sum_x, self._lin_x, mean_x) * k
        var = float(np.trapezoid(G, f))
        sigma = math.sqrt(max(var, 0.0))
        dof = self._dof(self._sum_own * k)
        return RunningEstimate(
            n=self.n,
            n_segments=self._segments,
            fs_hz=self.fs,
            mean_deg=float(self._mean),
            sigma_time_deg=math.sqrt(self._m2 / self.n),
            sigma_deg=sigma,
            sigma_ci95_deg=_sigma_ci(sigma, dof),
            dof_sigma=dof,
            f_hz=f,
            psd_deg2_per_hz=G,
            psd_x_deg2_per_hz=Gx,
        )

    def _centred(self, power, spectrum, m: float) -> np.ndarray:
        """``Σ_s |W_s − m·Ŵ|²`` from ``Σ|W_s|²`` and ``ΣW_s``: each segment centred on `m`."""
        w = self._w_hat
        cross = np.real(np.conj(w) * spectrum)
        return np.maximum(power - 2.0 * m * cross + self._segments * m * m * np.abs(w) ** 2, 0.0)

    def _dof(self, G: np.ndarray) -> float:
        """Bartlett's ν of σ² from the averaged periodogram (module docstring)."""
        seg = self.nperseg
        # the mean windowed periodogram's autocovariance, divided by the window's own
        two_sided = G * (self.fs / 2.0)
        two_sided[0] *= 2.0
        if seg % 2 == 0:
            two_sided[-1] *= 2.0
        r_w = np.fft.irfft(two_sided, seg)
        r = r_w[: seg // 2] / self._c_w
        if not r[0] > 0:
            return float("nan")
        k = np.arange(r.size)
        n = float(self.n)
        denom = r[0] ** 2 + 2.0 * float(np.sum((1.0 - k[1:] / n) * r[1:] ** 2))
        return float(n * r[0] ** 2 / denom)


class _Grow:
    """A 1-D array that grows at its end (capacity doubled: each sample copied O(1) times);
    :attr:`view` is the filled part, not a copy."""

    def __init__(self, dtype) -> None:
        self._a = np.zeros(1024, dtype=dtype)
        self.n = 0

    def extend(self, v) -> None:
        v = np.asarray(v, dtype=self._a.dtype)
        if self.n + v.size > self._a.size:
            bigger = np.zeros(max(2 * self._a.size, self.n + v.size), dtype=self._a.dtype)
            bigger[: self.n] = self._a[: self.n]
            self._a = bigger
        self._a[self.n : self.n + v.size] = v
        self.n += v.size

    @property
    def view(self) -> np.ndarray:
        return self._a[: self.n]


class StreamPairing:
    """A device stream and a reference stream paired as they arrive, the same samples
    whatever the pieces they came in.

    Parameters
    ----------
    heading : bool
        Circular quantity: the reference is interpolated on its differences wrapped into
        (−180°, 180°].
    max_gap_s : float, optional
        A time step of either stream longer than this is a hole, s (default: 5 steps or
        0.25 s, the larger, as :func:`analysis.prepare.align`).
    rate_samples : int
        The device samples from the start that fix the rate (their median step).

    Notes
    -----
    The rules of :func:`analysis.prepare.align`, made local so that each output sample is
    final once its neighbours arrived: the device is the clock, from its first instant that
    the reference covers; its rate ``fs`` is fixed by its first `rate_samples` instants
    (their span over the steps the median step counts in it, to 6 significant digits); grid
    point ``k`` at ``k/fs`` takes the nearest device sample (an irregular clock is put on
    the uniform grid, as ``align`` does) and the reference at that sample's instant by a
    cubic Hermite (Catmull–Rom) of the four reference samples around it. A grid point is
    given out once the device has a sample at or after it and the reference two samples
    after its instant. A hole (a step over the limit in either stream) stops the pairing
    (:attr:`hole`: ``{"code": "hole", "text", …}``), as ``align`` refuses the record. Every
    output is elementwise in the samples around it, so a stream fed in any pieces gives the
    same arrays bit for bit. Instants are integer
    microseconds; ``fs`` in Hz; values in degrees.
    """

    def __init__(
        self, *, heading: bool, max_gap_s: float | None = None, rate_samples: int = 512
    ) -> None:
        self.heading = bool(heading)
        self.max_gap_s = max_gap_s
        self.rate_samples = int(rate_samples)
        self._dt, self._dv = _Grow(np.int64), _Grow(float)
        self._rt, self._rv = _Grow(np.int64), _Grow(float)
        self._x, self._y = _Grow(float), _Grow(float)
        self.origin_us: int | None = None
        self._d0 = 0  # index of the device's first sample in the overlap
        self._dbase = 0  # from _d0, the lower neighbour of the last grid point given out
        self.fs: float | None = None
        self._step_us = 0.0
        self._limit_us = 0.0
        self._ref_limit_us: float | None = None
        self.hole: dict | None = None
        self.k = 0  # grid points given out

    @property
    def x(self) -> np.ndarray:
        """The reference at the grid points given out, deg."""
        return self._x.view

    @property
    def y(self) -> np.ndarray:
        """The device at the grid points given out, deg."""
        return self._y.view

    def add_device(self, t_us, values) -> None:
        """The device's next samples: instants (integer µs, increasing) and values, deg."""
        self._add(self._dt, self._dv, t_us, values, "device")

    def add_reference(self, t_us, values) -> None:
        """The reference's next samples: instants (integer µs, increasing) and values, deg."""
        self._add(self._rt, self._rv, t_us, values, "reference")

    def _add(self, tt, vv, t_us, values, what: str) -> None:
        t = np.asarray(t_us, dtype=np.int64).ravel()
        v = np.asarray(values, dtype=float).ravel()
        if t.shape != v.shape:
            raise AnalysisError(f"{what}: instants and values differ in length")
        if t.size and tt.n and t[0] <= tt.view[-1]:
            raise AnalysisError(f"{what}: instants must increase across pieces")
        tt.extend(t)
        vv.extend(v)

    def pair(self) -> tuple[np.ndarray, np.ndarray]:
        """Pair what the samples so far make final; returns the new (x, y), deg."""
        if self.hole is not None or not self._start():
            return np.zeros(0), np.zeros(0)
        # from the lower neighbour of the last grid point on: the cost is the new samples'
        base = self._d0 + self._dbase
        dt = self._dt.view[base:]
        rt, rv = self._rt.view, self._rv.view
        origin = self.origin_us
        assert origin is not None
        d_rel = (dt - origin).astype(float)
        # grid points whose nearest device sample is final: k·step ≤ the last instant
        k_max = math.floor(d_rel[-1] / self._step_us) if d_rel.size else -1
        if k_max < self.k:
            return np.zeros(0), np.zeros(0)
        k = np.arange(self.k, k_max + 1)
        g = k * self._step_us
        i = np.searchsorted(d_rel, g)  # d_rel[i-1] < g ≤ d_rel[i]
        lo = np.maximum(i - 1, 0)
        hi = np.minimum(i, d_rel.size - 1)
        near = np.where(g - d_rel[lo] <= d_rel[hi] - g, lo, hi)
        # a hole of the device clock around a grid point
        span = d_rel[hi] - d_rel[lo]
        j = np.searchsorted(rt, dt[near], side="right") - 1  # rt[j] ≤ t < rt[j+1]
        ready = j + 2 <= rt.size - 1
        keep = int(np.argmin(ready)) if not ready.all() else ready.size
        dev_hole = np.flatnonzero(span[:keep] > self._limit_us)
        r_lo, r_hi = j[:keep], j[:keep] + 1
        ref_span = (rt[np.minimum(r_hi, rt.size - 1)] - rt[r_lo]).astype(float)
        assert self._ref_limit_us is not None
        ref_hole = np.flatnonzero(ref_span > self._ref_limit_us)
        first_hole = min([*dev_hole[:1].tolist(), *ref_hole[:1].tolist()], default=None)
        if first_hole is not None:
            at = int(first_hole)
            dev = at in dev_hole[:1].tolist()
            a, b = (
                (d_rel[lo[at]], d_rel[hi[at]])
                if dev
                else (float(rt[r_lo[at]] - origin), float(rt[r_hi[at]] - origin))
            )
            self.hole = {
                "code": "hole",
                "stream": "device" if dev else "reference",
                "from_s": a / 1e6,
                "to_s": b / 1e6,
                "gap_s": (b - a) / 1e6,
                "max_gap_s": (self._limit_us if dev else self._ref_limit_us) / 1e6,
                "text": f"a hole in time in the {'device' if dev else 'reference'} stream: "
                f"{(b - a) / 1e6:.4g} s from t = {a / 1e6:.6g} s (limit "
                f"{(self._limit_us if dev else self._ref_limit_us) / 1e6:.3g} s)",
            }
            keep = at
        if keep == 0:
            return np.zeros(0), np.zeros(0)
        nn, jj = near[:keep], j[:keep]
        x = self._hermite(rt, rv, jj, dt[nn])
        y = self._dv.view[base:][nn]
        self._x.extend(x)
        self._y.extend(y)
        self.k += keep
        self._dbase += int(lo[keep - 1])
        return x, y

    def _start(self) -> bool:
        """Fix the origin (the device's first instant after the reference's second) and the
        rate; False until there are samples enough."""
        if self.fs is not None:
            return True
        rt, dt = self._rt.view, self._dt.view
        if rt.size < self.rate_samples or dt.size < 2:
            return False
        d0 = int(np.searchsorted(dt, rt[1]))
        if dt.size - d0 < self.rate_samples:
            return False
        first = dt[d0 : d0 + self.rate_samples]
        h = float(np.median(np.diff(first)))
        hr = float(np.median(np.diff(rt[: self.rate_samples])))
        if not (h > 0 and hr > 0):
            raise AnalysisError("the stream's instants do not increase")
        # the mean step of those samples, steps counted on the median (a missing one is two)
        span = float(first[-1] - first[0])
        self.fs = float(f"{1e6 * round(span / h) / span:.6g}")
        self._step_us = 1e6 / self.fs
        lim = self.max_gap_s
        self._limit_us = 1e6 * float(lim) if lim is not None else max(5.0 * h, 0.25e6)
        self._ref_limit_us = 1e6 * float(lim) if lim is not None else max(5.0 * hr, 0.25e6)
        self._d0 = d0
        self.origin_us = int(dt[d0])
        return True

    def _hermite(self, rt, rv, j, t) -> np.ndarray:
        """The reference at instants `t` (µs) in ``[rt[j], rt[j+1])``, Catmull–Rom on the
        knots j−1…j+2 (j−1 clipped at the start)."""
        j0 = np.maximum(j - 1, 0)
        t0, t1, t2, t3 = (rt[q].astype(float) for q in (j0, j, j + 1, j + 2))
        p1 = rv[j]
        p0, p2, p3 = rv[j0] - p1, rv[j + 1] - p1, rv[j + 2] - p1
        if self.heading:
            p0, p2, p3 = wrap_deg(p0), wrap_deg(p2), wrap_deg(p3)
        w = t2 - t1
        s = (t.astype(float) - t1) / w
        m1 = np.where(t2 > t0, p2 - p0, 0.0) / np.where(t2 > t0, t2 - t0, 1.0) * w
        m2 = (p3 - 0.0) / (t3 - t1) * w
        s2 = s * s
        s3 = s2 * s
        h10 = s3 - 2.0 * s2 + s
        h01 = -2.0 * s3 + 3.0 * s2
        h11 = s3 - s2
        return p1 + (h10 * m1 + h01 * p2 + h11 * m2)
