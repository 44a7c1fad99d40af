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

__all__ = ["RunningEstimate", "RunningWelch"]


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
