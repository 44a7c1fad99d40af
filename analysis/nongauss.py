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

__all__ = [
    "MotionRepeats",
    "NonGaussian",
    "dof_fourth_moment",
    "motion_period",
    "motion_repeats",
    "non_gaussian",
    "nonlinear_part",
]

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


# --------------------------------------------------------------------------------------------
# a motion that repeats within the record

#: The reference repeats at lag P when its correlation coefficient there is at least this.
_PERIOD_RHO = 0.95
#: The period is looked for on the reference taken every d-th sample, d = ⌈N/this⌉.
_PERIOD_GRID = 16384
#: The repeat lags' contribution is added when it is this many of its null standard errors.
_REPEAT_Z = 3.0
#: More repeat lags than this are summed by FFT, not one by one.
_REPEAT_DIRECT = 256
#: The squared error's own correlation must close within this many lags (and P/4).
_REPEAT_WINDOW_MAX = 512


def motion_period(xc) -> int | None:
    """The reference's period in samples when the motion repeats at least twice in the record.

    Parameters
    ----------
    xc : array_like
        The centred reference angle, deg.

    Returns
    -------
    int or None
        The smallest lag ``P ≤ N/2`` past the correlation's first zero at which the
        reference's correlation coefficient
        ``Σ_{t<N−P} x_t x_{t+P} / √(Σ_{t<N−P} x_t² · Σ_{t≥P} x_t²)`` is at least 0.95 (at its
        highest point there); None when there is none. A polyharmonic program whose
        frequencies are multiples of ``1/P`` repeats every P seconds
        (:func:`analysis.program.synthesize_program` makes its period the program's duration).

    Notes
    -----
    The lag is found on every d-th sample (``d = ⌈N/16384⌉``: one FFT of at most 32 768
    points) and refined at the full rate around it by halving steps (the correlation is
    unimodal there: its peak is as wide as the motion's own correlation at lag 0).
    """
    x = np.asarray(xc, dtype=float)
    n = x.size
    if n < 64:
        return None
    d = max(1, -(-n // _PERIOD_GRID))
    xs = x[::d]
    ns = xs.size
    nfft = next_fast_len(2 * ns)
    X = np.fft.rfft(xs, nfft)
    r = np.fft.irfft(np.square(X.real) + np.square(X.imag), nfft)[: ns // 2 + 1]
    cum = np.concatenate(([0.0], np.cumsum(xs * xs)))
    j = np.arange(r.size)
    den = np.sqrt(np.maximum(cum[ns - j] * (cum[ns] - cum[j]), 1e-300))
    rho = r / den
    if not cum[ns] > 0:
        return None
    neg = np.flatnonzero(rho <= 0.0)
    if neg.size == 0:
        return None
    above = np.flatnonzero(rho[neg[0] :] >= _PERIOD_RHO)
    if above.size == 0:
        return None
    start = int(neg[0] + above[0])
    stop = start
    while stop + 1 < rho.size and rho[stop + 1] >= _PERIOD_RHO:
        stop += 1
    best = (start + int(np.argmax(rho[start : stop + 1]))) * d
    full = np.concatenate(([0.0], np.cumsum(x * x)))

    def coef(k: int) -> float:
        if not 0 < k <= n // 2:
            return -math.inf
        h, t = full[n - k], full[n] - full[k]
        return float(np.dot(x[: n - k], x[k:])) / math.sqrt(max(h * t, 1e-300))

    seen = {best: coef(best)}
    step = d
    while step >= 1:
        for k in (best - step, best + step):
            if k not in seen:
                seen[k] = coef(k)
        best = max((best - step, best, best + step), key=lambda k: seen[k])
        step //= 2
    return best if seen[best] >= _PERIOD_RHO and 2 * best <= n else None


@dataclass(frozen=True)
class MotionRepeats:
    """What the motion's repeats add to the variance of σ̂² (:func:`motion_repeats`).

    Attributes
    ----------
    period : int
        The reference's period P, samples.
    repeats : float
        Periods in the record, ``N/P``.
    window : int
        W, the half-width of the windows summed around lag 0 and each ``jP``, samples.
    central : float
        ``Σ_{|k| ≤ W} A(k)·Ĉ₂(k)``, deg⁴: ``Var(Σ a_t ε_t²)`` from the lags around 0, the
        fourth-moment way (``Ĉ₂`` the unbiased autocovariance of ``ε²``).
    variance : float
        ``2 Σ_{j≥1} Σ_{|k − jP| ≤ W} A(k)·Ĉ₂(k)``, deg⁴: the repeat lags' share.
    null_se : float
        Its standard error for an error that does not repeat, deg⁴ (Bartlett's
        ``Var Ĉ₂(k) ≈ C₂(0)²·τ/(N − k)``, the lags of a window correlated over τ).
    significant : bool
        ``variance > _REPEAT_Z·null_se``.
    """

    period: int
    repeats: float
    window: int
    central: float
    variance: float
    null_se: float
    significant: bool


def motion_repeats(ec, period: int, weights=None) -> MotionRepeats | None:
    """The squared error's autocovariance at the lags where the motion repeats.

    Parameters
    ----------
    ec : array_like
        The centred error ε, deg (its part that does not follow the motion linearly:
        :func:`nonlinear_part`).
    period : int
        The reference's period P, samples (:func:`motion_period`).
    weights : array_like, optional
        The estimator's weights ``a_t`` on ``ε_t²`` (default ``1/N``, Blackman–Tukey's area).

    Returns
    -------
    MotionRepeats or None
        None when ``ε²``'s own correlation does not decay within ``min(P/4, 512)`` lags (the
        error's correlation and the motion's repeats cannot then be told apart).

    Notes
    -----
    ``Var(Σ a_t ε_t²) = Σ_k A(k)·C₂(k)`` over *all* lags (:mod:`analysis.nongauss`). An error
    that follows the motion — quantisation (a function of θ mod q), a nonlinearity — repeats
    with it: ``C₂(jP) ≈ C₂(0)``, which a window closed at a few correlation times around 0
    never sees. The record then holds one period of that error, not ``N/P``: for a device
    rounded to its resolution on a 50 s program, ν was 9 000 on a 15-minute record whose σ̂²
    varied as ν ≈ 1 900 does. The windows ``|k − jP| ≤ W``, ``j ≥ 0``, sum it, with ``W``
    Sokal's window on ``ε²``'s own correlation (``c = 5``). Only those windows: the record's
    centring makes the autocovariance of a periodic ``ε²`` sum to about 0 over a period, so
    a sum over every lag would cancel the repeats it is to find. What the centring takes
    from the windows, ``Var(s̄)`` a lag (``s = ε²``), is put back:
    ``V = V̂/(1 − Σ_{windows} A(k)/Σ_k A(k))``. The lags are summed one by one (a few dozen
    dot products of N points), by FFT only when there are more than ``_REPEAT_DIRECT``.
    """
    e = np.asarray(ec, dtype=float)
    n = e.size
    p = int(period)
    if not 8 <= p <= n // 2:
        return None
    s = e * e
    s -= s.mean()
    sums = _LagSums(s, weights)
    c0 = float(sums(np.array([0]))[0][0])
    if not c0 > 0:
        return None
    found = _squares_window(sums, c0, n, min(p // 4, _REPEAT_WINDOW_MAX))
    if found is None:
        return None
    w, t = found
    centres = np.arange(p, n, p)
    lags = np.unique((centres[:, None] + np.arange(-w, w + 1)[None, :]).ravel())
    lags = lags[(lags > w) & (lags < n)]
    if lags.size == 0:
        return None
    around = np.arange(0, w + 1)
    c_mid, a_mid = sums(around)
    c_rep, a_rep = sums(lags)
    a_total = 1.0 if weights is None else float(np.sum(weights)) ** 2  # Σ_k A(k), every lag
    taken = float(a_mid[0] + 2.0 * np.sum(a_mid[1:]) + 2.0 * np.sum(a_rep))
    back = 1.0 / max(1.0 - taken / a_total, 0.5)
    mid = a_mid * c_mid / (n - around)  # A(k)·Ĉ₂(k), Ĉ₂ unbiased
    central = float(mid[0] + 2.0 * np.sum(mid[1:])) * back
    variance = 2.0 * float(np.sum(a_rep * c_rep / (n - lags))) * back
    null_se = 2.0 * (c0 / n) * math.sqrt(t * float(np.sum(a_rep**2 * t / (n - lags))))
    return MotionRepeats(
        period=p,
        repeats=n / p,
        window=w,
        central=central,
        variance=variance,
        null_se=null_se,
        significant=variance > _REPEAT_Z * null_se,
    )


class _LagSums:
    """``(Σ_t s_t s_{t+k}, A(k))`` at the lags asked for: dot products, one FFT pair when
    more than ``_REPEAT_DIRECT`` lags are still missing."""

    def __init__(self, s, weights):
        self.s = s
        self.a = None if weights is None else np.asarray(weights, dtype=float)
        self.n = s.size
        self.cache: dict[int, tuple[float, float]] = {}
        self.full: tuple[np.ndarray, np.ndarray] | None = None

    def __call__(self, ks) -> tuple[np.ndarray, np.ndarray]:
        ks = np.asarray(ks, dtype=np.int64)
        n, s, a = self.n, self.s, self.a
        need = [int(k) for k in ks if int(k) not in self.cache]
        if self.full is None and len(need) > _REPEAT_DIRECT:
            nfft = next_fast_len(2 * n)
            S = np.fft.rfft(s, nfft)
            c = np.fft.irfft(np.square(S.real) + np.square(S.imag), nfft)[:n]
            if a is None:
                aa = (n - np.arange(n)) / float(n) ** 2
            else:
                A = np.fft.rfft(a, nfft)
                aa = np.fft.irfft(np.square(A.real) + np.square(A.imag), nfft)[:n]
            self.full = (c, aa)
        if self.full is not None:
            return self.full[0][ks], self.full[1][ks]
        for k in need:
            ck = float(np.dot(s[: n - k], s[k:]))
            ak = (n - k) / float(n) ** 2 if a is None else float(np.dot(a[: n - k], a[k:]))
            self.cache[k] = (ck, ak)
        got = [self.cache[int(k)] for k in ks]
        return np.array([g[0] for g in got]), np.array([g[1] for g in got])


def _squares_window(sums: _LagSums, c0: float, n: int, limit: int):
    """``(W, τ)``: Sokal's window on ``ε²``'s own correlation (``c = 5``), looked for in
    growing batches of lags up to `limit`; None when it does not close there."""
    top = 0
    while top < limit:
        top = min(max(2 * top, 16), limit)
        ks = np.arange(1, top + 1)
        c, _ = sums(ks)
        rho = c / c0 * (n / (n - ks))
        tau_s = 1.0 + 2.0 * np.cumsum(rho**2)
        ok = np.flatnonzero(ks >= _SOKAL_C * tau_s)
        if ok.size:
            return int(ok[0] + 1), max(float(tau_s[ok[0]]), 1.0)
    return None


def nonlinear_part(ec, xc) -> np.ndarray:
    """The error less its least-squares fit on the motion, its rate and its acceleration.

    A linear dynamic error (a lag, a gain, a second-order response well above the motion's
    band) is ``≈ a·x + b·ẋ + c·ẍ``: on a repeating program it repeats too, but its mean
    square over a period does not depend on the program's phases, so its repeats are not a
    random error of σ̂ and are taken out before :func:`motion_repeats` (derivatives by
    central differences, in samples; three passes over the record).
    """
    e = np.asarray(ec, dtype=float)
    x = np.asarray(xc, dtype=float)
    if e.size < 8:
        return e
    d1 = np.empty_like(x)
    d1[1:-1] = 0.5 * (x[2:] - x[:-2])
    d1[0], d1[-1] = x[1] - x[0], x[-1] - x[-2]
    d2 = np.empty_like(x)
    d2[1:-1] = x[2:] - 2.0 * x[1:-1] + x[:-2]
    d2[0], d2[-1] = d2[1], d2[-2]
    basis = (x, d1, d2)
    g = np.array([[float(np.dot(u, v)) for v in basis] for u in basis])
    b = np.array([float(np.dot(u, e)) for u in basis])
    scale = np.sqrt(np.maximum(np.diag(g), 1e-300))
    try:
        coef = np.linalg.lstsq(g / np.outer(scale, scale), b / scale, rcond=1e-10)[0] / scale
    except np.linalg.LinAlgError:
        return e
    out = e - coef[0] * x - coef[1] * d1 - coef[2] * d2
    out -= out.mean()
    return out
