"""Errors that are not Gaussian: clipping, spikes, heavy tails, and ν from the fourth moment.

The interval of σ (:func:`analysis.spectral.evaluate`) takes ν from Bartlett's formula,
:math:`\\mathrm{Var}(\\sum_t a_t\\varepsilon_t^2) = 2\\sum_k A(k) R(k)^2`, which holds for a
Gaussian ε only. In general (Isserlis' theorem fails by the fourth cumulant)

.. math::

    \\mathrm{Var}\\Big(\\sum_t a_t \\varepsilon_t^2\\Big) = \\sum_k A(k)\\, C_2(k),
    \\qquad C_2(k) = \\mathrm{Cov}(\\varepsilon_t^2, \\varepsilon_{t+k}^2)
    = 2R(k)^2 + \\kappa_4(0, 0, k, k),

so :math:`\\nu = 2R(0)^2 / \\sum_k A(k) C_2(k)` — the autocovariance of the *squared* error
in place of twice the squared autocovariance [1]_. For a white error with excess kurtosis κ
this is :math:`\\nu = N/(1 + \\kappa/2)`: 0.1 % of spikes at 10 σ (κ ≈ 10) leave a sixth of
the Gaussian ν. Its estimate is noisier than Bartlett's, so it is used only when the error
is shown to be non-Gaussian (:func:`non_gaussian`), and then as ``min(ν_Bartlett, ν_4)``.

References
----------
.. [1] M. B. Priestley, *Spectral Analysis and Time Series*, Academic Press, 1981,
       sec. 5.3.3 (variance of sample autocovariances, the fourth-cumulant term).
.. [2] D. G. Gryazin, O. O. Belova, Gyroscopy and Navigation, 2025, vol. 33, no. 2 (129),
       pp. 131-141 (formulas 1 and 2: σ² = D from the error's correlation function).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from analysis._numeric import next_fast_len

__all__ = ["NonGaussian", "dof_fourth_moment", "non_gaussian"]

_SPIKE_Z = 6.0  # |ε − median| beyond this many robust σ is a spike
_CLIP_Z = 3.0  # a sample held at the device's extreme while the error is beyond 3 robust σ
_KURTOSIS_SE = 5.0  # excess kurtosis this many standard errors from 0
_MIN_FLAGGED = 3
_TIMES_SHOWN = 5
_SOKAL_C = 5.0


@dataclass(frozen=True)
class NonGaussian:
    """What makes an error non-Gaussian (:func:`non_gaussian`).

    Attributes
    ----------
    excess_kurtosis : float
        :math:`\\hat\\kappa = m_4/m_2^2 - 3` of the centred error (0 for a Gaussian).
    kurtosis_se : float
        Its standard error for a Gaussian error of the same ν, :math:`\\sqrt{24/\\nu}`.
    n_clipped : int
        Samples at the device's largest or smallest value while the error there is beyond
        3 robust σ (the device held at its range while the reference moved on).
    n_spikes : int
        Samples whose error is beyond 6 robust σ (1.4826·MAD) of the median.
    spike_times_s : tuple of float
        The first spikes' times from the record's start, s.
    max_z : float
        Largest :math:`|\\varepsilon - \\mathrm{median}|` in robust σ.
    """

    excess_kurtosis: float
    kurtosis_se: float
    n_clipped: int
    n_spikes: int
    spike_times_s: tuple[float, ...]
    max_z: float

    @property
    def reasons(self) -> tuple[str, ...]:
        """``"clipping"``, ``"spikes"``, ``"kurtosis"``: what was found."""
        out = []
        if self.n_clipped >= _MIN_FLAGGED:
            out.append("clipping")
        if self.n_spikes >= _MIN_FLAGGED:
            out.append("spikes")
        if self.excess_kurtosis > _KURTOSIS_SE * self.kurtosis_se:  # heavy tails only
            out.append("kurtosis")
        return tuple(out)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["spike_times_s"] = list(self.spike_times_s)
        d["reasons"] = list(self.reasons)
        return d


def non_gaussian(ec, yc, fs: float, *, dof: float, squares=None) -> NonGaussian | None:
    """Whether the error is shown to be non-Gaussian, and how.

    Parameters
    ----------
    ec : array_like
        The centred error ε, deg.
    yc : array_like
        The device samples (centred or not), deg: clipping is a device held at its extreme.
    fs : float
        Sample rate, Hz.
    dof : float
        Bartlett's ν of the variance: the standard error of the kurtosis of a Gaussian error
        is about :math:`\\sqrt{24/\\nu}` (24/N for a white one).
    squares : ndarray, optional
        ``ε²`` when the caller has it already (not computed again), deg²; then also the
        working space of ``|ε − median|`` (overwritten).

    Returns
    -------
    NonGaussian or None
        None when nothing was found: no clipping, no spikes and an excess kurtosis below 5
        standard errors. A negative excess kurtosis (a sine-like or uniform error: lighter
        tails) makes Bartlett's ν conservative and is not reported.
    """
    e = np.asarray(ec, dtype=float)
    y = np.asarray(yc, dtype=float)
    n = e.size
    if n < 16:
        return None
    # Each pass over the record once, no temporary beyond ε² and |ε − median| (one buffer
    # when the caller gives ε²; this runs on every evaluation; the spikes and the clipped
    # samples are few, so they are found by index).
    e2 = e * e if squares is None else np.asarray(squares, dtype=float)
    m2 = float(np.sum(e2)) / n
    if not m2 > 0:
        return None
    # einsum rather than BLAS's dot, whose thread pool spins some 30 ms of CPU after it
    kurt = float(np.einsum("i,i->", e2, e2) / n / (m2 * m2) - 3.0)
    work = None if squares is None else e2
    del e2
    se = math.sqrt(24.0 / dof) if dof > 0 and math.isfinite(dof) else math.inf
    med = _median(e)
    d = np.subtract(e, med, out=work)
    np.abs(d, out=d)
    mad = 1.4826 * _median(d)
    scale = mad if mad > 0 else math.sqrt(m2)
    # z = |ε − med|/scale > 6, decided on the candidates d > 6·scale·(1 − 1e-12) only
    cand = np.flatnonzero(d > _SPIKE_Z * scale * (1.0 - 1e-12))
    spikes = cand[d[cand] / scale > _SPIKE_Z]
    max_z = float(d.max()) / scale
    del d
    y_max, y_min = float(y.max()), float(y.min())
    tol = 1e-9 * max(y_max - y_min, 1.0)
    low = np.flatnonzero(e < med - _CLIP_Z * scale)
    high = np.flatnonzero(e > med + _CLIP_Z * scale)
    clipped = int(
        np.count_nonzero(np.abs(y[low] - y_max) <= tol)
        + np.count_nonzero(np.abs(y[high] - y_min) <= tol)
    )
    found = NonGaussian(
        excess_kurtosis=kurt,
        kurtosis_se=se,
        n_clipped=clipped,
        n_spikes=int(spikes.size),
        spike_times_s=tuple(float(k / fs) for k in spikes[:_TIMES_SHOWN]),
        max_z=max_z,
    )
    return found if found.reasons else None


def _median(v) -> float:
    """``np.median(v)`` of a finite 1-D array, exactly, without partitioning all of it.

    The two middle order statistics lie, but for an adversarial order, between the ranks
    ``m/2 ± 3√m`` of an evenly strided sample of m ≈ 8192 (± 6 standard errors of a sample
    median's rank); they are counted and selected among the few percent of samples inside
    that bracket. When the bracket misses, ``np.median`` decides.
    """
    n = v.size
    if n < 65_536:
        return float(np.median(v))
    s = np.sort(v[:: n // 8192])
    m = s.size
    h = int(3.0 * math.sqrt(m)) + 2
    lo, hi = s[max(m // 2 - h, 0)], s[min(m // 2 + h, m - 1)]
    below = int(np.count_nonzero(v < lo))
    inside = v[(v >= lo) & (v <= hi)]
    k_lo, k_hi = (n - 1) // 2 - below, n // 2 - below  # ranks of the middle two inside
    if not (k_lo >= 0 and k_hi < inside.size):
        return float(np.median(v))
    part = np.partition(inside, [k_lo, k_hi])
    return float((part[k_lo] + part[k_hi]) / 2.0)


def dof_fourth_moment(ec, weights_acf=None, a0: float | None = None) -> float:
    """ν of the variance from the autocovariance of the squared error.

    Parameters
    ----------
    ec : array_like
        The centred error ε.
    weights_acf : array_like, optional
        :math:`A(k)/A(0)`, k = 0…, of the estimator's weights (default uniform
        :math:`1 - k/N`, the time-domain variance and Blackman–Tukey's area).
    a0 : float, optional
        :math:`A(0) = \\sum_t a_t^2` (default 1/N).

    Returns
    -------
    float
        :math:`\\nu_4 = 2R(0)^2 / (A(0)\\,C_2(0)\\,\\tau_4)`, with
        :math:`\\tau_4 = \\sum_{|k| \\le M} (A(k)/A(0))\\,C_2(k)/C_2(0)` summed to Sokal's
        automatic window (the first M ≥ 5 τ₄(M), at most N/2), :math:`\\tau_4 \\ge 1`.
    """
    e = np.asarray(ec, dtype=float)
    n = e.size
    s = e * e
    r0 = float(s.mean())
    s = s - r0
    m_max = max(2, n // 2)
    nfft = next_fast_len(n + m_max)
    spec = np.fft.rfft(s, nfft)
    c2 = np.fft.irfft(spec.real**2 + spec.imag**2, nfft)[: m_max + 1] / n
    if not c2[0] > 0 or not r0 > 0:
        return math.nan
    k = np.arange(m_max + 1)
    w = np.asarray(weights_acf, dtype=float)[: m_max + 1] if weights_acf is not None else None
    if w is None or w.size < m_max + 1:
        w = 1.0 - k / n
    unbias = n / (n - k)
    tau = 1.0 + 2.0 * np.cumsum(w[1:] * unbias[1:] * c2[1:] / c2[0])
    ok = np.flatnonzero(k[1:] >= _SOKAL_C * tau)
    t = max(float(tau[ok[0]] if ok.size else tau[-1]), 1.0)
    a0 = 1.0 / n if a0 is None else a0
    return float(2.0 * r0 * r0 / (a0 * float(c2[0]) * t))
