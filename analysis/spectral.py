"""The spectral method: correlation functions (formula 2), error PSD (formula 1), ``evaluate``.

The dynamic-mode error of a device is ``ε(t) = y(t) − x(t)`` (``x`` the bench or reference
angle, ``y`` the device), wrapped into (−180°, 180°] for headings. Gryazin & Belova (2025)
estimate its variance from the correlation functions of the synchronously recorded input and
output,

    R_ε(τ) = R_x(τ) + R_y(τ) − R_xy(τ) − R_yx(τ)                                   (2)

and its one-sided spectral density by Wiener–Khinchin,

    S_ε(ω) = 2 ∫₀^∞ R_ε(τ) e^{−jωτ} dτ,    D = σ² = (1/π) ∫₀^∞ S_ε(ω) dω          (1)

In hertz this module reports ``G(f) = 2·S_ε(2πf)`` in deg²/Hz, so that
``D = ∫₀^{fs/2} G(f) df`` (METHOD.md).

Two estimators are offered, and every result says which, with its resolution and equivalent
degrees of freedom:

* ``"blackman-tukey"`` (default): the four correlation functions by zero-padded FFT of the
  centred signals with the biased (1/N) estimator, formula 2, a lag window (Parzen by
  default) up to a maximum lag ``M``, and the cosine transform of formula 1.
* ``"welch"``: segment-averaged auto- and cross-spectra (``scipy.signal.welch`` / ``csd``)
  combined by the Fourier transform of formula 2, ``G_ε = G_xx + G_yy − 2·Re G_xy``.

References
----------
.. [1] D. G. Gryazin, O. O. Belova, "Method of estimating the error of navigation devices using
   laboratory benches under conditions close to operation on board a ship", Gyroscopy and
   Navigation, 2025, vol. 33, no. 2 (129), pp. 131–141, formulas (1) and (2).
.. [2] G. M. Jenkins, D. G. Watts, "Spectral Analysis and its Applications", Holden-Day, 1968,
   Ch. 6 (lag windows, Table 6.5: bandwidth and degrees of freedom).
.. [3] D. B. Percival, A. T. Walden, "Spectral Analysis for Physical Applications", Cambridge
   University Press, 1993, Sect. 6.17, eq. (292b) (degrees of freedom of Welch's estimate).
.. [4] J. S. Bendat, A. G. Piersol, "Random Data: Analysis and Measurement Procedures", 4th ed.,
   Wiley, 2010, Sect. 8.2 (random error of a mean-square estimate; statistical bandwidth).
.. [5] M. S. Bartlett, "On the theoretical specification and sampling properties of
   autocorrelated time-series", J. R. Statist. Soc. Suppl. 8 (1946) 27–41 (variance of a
   sample variance: ``Var s² ≈ (2/N) Σ_k R(k)²``).
.. [6] A. D. Sokal, "Monte Carlo methods in statistical mechanics: foundations and new
   algorithms", in Functional Integration, Plenum, 1997, Sect. 3 (automatic windowing of an
   integrated autocorrelation time).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from analysis._numeric import chi2_ppf, next_fast_len
from analysis.errors import AnalysisError, RecordTooShortError

__all__ = [
    "LAG_WINDOWS",
    "MOTION_BAND_LEVEL_DB",
    "BandShare",
    "Correlations",
    "Evaluation",
    "band_variance",
    "correlation_functions",
    "decimate_minmax",
    "evaluate",
    "evaluate_pair",
    "lag_window",
    "log_bin",
    "motion_band_from_psd",
    "psd_from_correlation",
]

#: Lag windows and ``∫₋₁¹ w(u)² du`` (Jenkins & Watts 1968, Table 6.5). The standardised
#: bandwidth is ``b = fs / (M·∫w²)`` and the degrees of freedom ``ν = 2N / (M·∫w²)``:
#: Parzen b = 1.85·fs/M, ν = 3.71·N/M; Tukey–Hanning 1.33, 2.67; Bartlett 1.5, 3.
LAG_WINDOWS = {"parzen": 151.0 / 280.0, "tukey-hanning": 0.75, "bartlett": 2.0 / 3.0}

#: A Blackman–Tukey estimate needs the maximum lag to be at most this fraction of the record
#: (ν ≥ 18 for Parzen); Welch needs at least this many segment lengths in the record.
_BT_MAX_LAG_FRACTION = 0.2
_WELCH_MIN_SEGMENTS = 3.0
#: Default maximum lag, as a fraction of the record (Parzen: ν ≈ 37).
_BT_DEFAULT_LAG_FRACTION = 0.1
#: Default Welch segment, as a fraction of the record (Hann, 50 % overlap: ν ≈ 28).
_WELCH_DEFAULT_SEGMENT_FRACTION = 0.125
_MIN_SAMPLES = 32
#: The estimated motion band is where the reference's PSD is within this many dB of its peak.
MOTION_BAND_LEVEL_DB = -30.0
#: A band holding at least this share of the error variance is named in the findings.
_FINDING_SHARE = 0.2
#: Relative spectral-vs-time σ disagreement that is reported (Welch loses what varies slower
#: than a segment; Blackman–Tukey's area equals the time-domain variance).
_SIGMA_MISMATCH = 0.02
#: Share of the error variance below the resolution bandwidth that is reported as unresolved
#: drift (a random walk puts most of its variance there).
_UNRESOLVED_SHARE = 0.5
#: Sokal's automatic window for ν: the correlation sum stops at the first lag M ≥ c·τ̂(M)
#: (the tail beyond holds about e^{−c} of Σρ² for an exponentially decaying ρ²).
_DOF_WINDOW_C = 5.0
#: The interval may not hold the true σ when this share of the error variance lies below
#: ``_SLOW_CYCLES``/T (periods longer than half the record): the centring removes part of it.
_SLOW_SHARE = 0.05
_SLOW_CYCLES = 2.0
#: Largest share of the variance the centring correction of the interval allows for.
_MAX_CENTRING_LOSS = 0.5
#: An estimated motion band starts at least this many resolution bandwidths above 0 Hz: the
#: DC cell and the first ones hold the reference's own mean and drift, not its motion.
_BAND_FLOOR_CELLS = 2.0
#: A given motion band is widened by this many resolution bandwidths on each side.
_BAND_WIDEN_CELLS = 2.5


# --------------------------------------------------------------------------------------------
# result types


@dataclass(frozen=True)
class BandShare:
    """Error variance in one frequency band.

    Attributes
    ----------
    name : str
        ``"drift"``, ``"motion"``, ``"noise"`` or ``"band"`` (the user's band).
    f1, f2 : float
        Band edges, Hz.
    variance : float
        ``∫_{f1}^{f2} G(f) df``, deg².
    sigma : float
        ``√variance``, deg.
    fraction : float
        Share of the whole error variance (0–1).
    dof : float
        Equivalent degrees of freedom of the band variance: Bartlett's formula on the
        band-limited error's correlation function ([5], [6]; see ``Evaluation.dof_sigma``).
    ci95 : tuple of float
        95 % chi-square confidence interval of the band σ, deg.
    """

    name: str
    f1: float
    f2: float
    variance: float
    sigma: float
    fraction: float
    dof: float
    ci95: tuple[float, float]

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "f1_hz": float(self.f1),
            "f2_hz": float(self.f2),
            "variance_deg2": float(self.variance),
            "sigma_deg": float(self.sigma),
            "fraction": float(self.fraction),
            "dof": _num(self.dof),
            "ci95_deg": [_num(self.ci95[0]), _num(self.ci95[1])],
        }


@dataclass(frozen=True)
class Correlations:
    """The four correlation functions of formula 2 and their combination.

    Attributes
    ----------
    lags : ndarray
        Lags ``τ_k = k/fs``, k = 0…M, s.
    r_x, r_y : ndarray
        Autocorrelation functions of the centred reference and device signals, deg².
    r_xy, r_yx : ndarray
        ``R_xy(τ) = E[x(t)·y(t+τ)]`` and ``R_yx(τ) = R_xy(−τ)`` at the same lags, deg².
    r_e : ndarray
        ``R_ε = R_x + R_y − R_xy − R_yx`` (formula 2), deg²; even in τ.
    n : int
        Number of samples the biased (1/N) estimates divide by.
    fs : float
        Sample rate, Hz.
    """

    lags: np.ndarray
    r_x: np.ndarray
    r_y: np.ndarray
    r_xy: np.ndarray
    r_yx: np.ndarray
    r_e: np.ndarray
    n: int
    fs: float


@dataclass(frozen=True)
class Evaluation:
    """Result of :func:`evaluate`: the device's dynamic-mode error by the spectral method.

    Angles in deg, variances in deg², PSDs one-sided in deg²/Hz against Hz.

    Attributes
    ----------
    n, fs_hz, duration_s : int, float, float
        Samples, sample rate (Hz) and ``n/fs`` (s).
    heading : bool
        Whether the error was wrapped into (−180°, 180°].
    mean : float
        Mean error (systematic part, not in σ), deg.
    sigma : float
        Spectral σ: the square root of the area under ``G`` over [0, fs/2] (formula 1), deg.
    sigma_time : float
        ``np.std`` of the (centred, detrended) error time series, deg: the cross-check.
    rms : float
        ``√(mean² + σ²)``, deg.
    sigma_ci95 : tuple of float
        95 % chi-square confidence interval of σ with `dof_sigma` degrees of freedom, deg.
    dof : float
        Equivalent degrees of freedom of one PSD ordinate (window constant, [2], [3]).
    dof_sigma : float
        Equivalent degrees of freedom of the variance (area) estimate, from the error's own
        correlation function by Bartlett's formula, ``ν = R(0)²/Σ_k A(k)·R(k)²`` with the
        estimator's weights ``A`` (``A(k) = (1 − |k|/N)/N`` for Blackman–Tukey) summed to
        Sokal's automatic window ([5], [6]); see ``dof_sigma_method``.
    dof_sigma_method : str
        ``"correlation"``; ``"correlation-unclosed"`` when the error stays correlated over
        half the record (the ``interval_unreliable`` finding); ``"+time-domain"`` appended
        when Welch's σ and the time-domain σ differ by more than 2 % and the interval spans
        the time-domain σ's interval too.
    method, window : str
        ``"blackman-tukey"`` with lag window ``"parzen"`` / ``"tukey-hanning"`` / ``"bartlett"``,
        or ``"welch"`` with segment window ``"hann"``.
    max_lag_s : float or None
        Maximum lag M/fs of the Blackman–Tukey estimate, s.
    nperseg : int or None
        Welch segment length, samples.
    resolution_hz : float
        Bandwidth of the estimate, Hz (standardised bandwidth of the lag window, or the
        equivalent noise bandwidth of the Welch segment window).
    f, psd, cumulative : ndarray
        Frequency grid (Hz), ``G(f)`` (deg²/Hz) and its running trapezoid area (deg²).
    lags, r_e : ndarray
        Lags (s) and the error correlation function ``R_ε`` (deg²).
    bands : dict of str to BandShare
        ``drift`` (below the motion band), ``motion``, ``noise`` (above it).
    motion_band : tuple of float
        Motion band edges, Hz.
    motion_band_source : str
        ``"given"`` or how it was estimated.
    band : BandShare or None
        σ in the user's band [f1, f2], if asked.
    findings : tuple of str
        Plain sentences for the operator.
    finding_details : tuple of dict
        The same findings as ``{"code", "text", ...values}`` so an interface can word them
        in another language (codes: band_split, band_dominant, sigma_mismatch,
        unresolved_drift, mean_dominates, user_band).
    response : FrequencyResponse or None
        ``H = G_xy/G_xx`` with coherence, from the same spectra.
    params : dict
        The options as used (JSON-safe).
    notes : tuple of str
        How the numbers were obtained where it is not obvious (headings, detrending).
    latency_s, latency_compensated : float or None, bool or None
        From the :class:`~analysis.prepare.Pair`, when evaluated with :func:`evaluate_pair`.
    sources : tuple of str
        Log file names, when known.
    """

    n: int
    fs_hz: float
    duration_s: float
    heading: bool
    mean: float
    sigma: float
    sigma_time: float
    rms: float
    sigma_ci95: tuple[float, float]
    dof: float
    dof_sigma: float
    method: str
    window: str
    max_lag_s: float | None
    nperseg: int | None
    resolution_hz: float
    f: np.ndarray
    psd: np.ndarray
    cumulative: np.ndarray
    lags: np.ndarray
    r_e: np.ndarray
    bands: dict[str, BandShare]
    motion_band: tuple[float, float]
    motion_band_source: str
    band: BandShare | None
    findings: tuple[str, ...]
    response: Any = None
    finding_details: tuple[dict, ...] = ()
    params: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    latency_s: float | None = None
    latency_compensated: bool | None = None
    sources: tuple[str, ...] = ()
    dof_sigma_method: str = "correlation"

    def to_dict(self, arrays: bool = False) -> dict:
        """JSON-safe plain Python: what the CLI prints and the web app stores.

        Parameters
        ----------
        arrays : bool
            Also include the full curves (``curves``: PSD, cumulative area, ``R_ε``; and the
            response's gain, phase and coherence). Use :func:`log_bin` and
            :func:`decimate_minmax` to thin them for display.
        """
        from analysis import __version__

        out = {
            "analysis_version": __version__,
            "method": self.method,
            "window": self.window,
            "unit": "deg",
            "heading": bool(self.heading),
            "n": int(self.n),
            "fs_hz": float(self.fs_hz),
            "duration_s": float(self.duration_s),
            "mean_deg": float(self.mean),
            "sigma_deg": float(self.sigma),
            "sigma_time_deg": float(self.sigma_time),
            "rms_deg": float(self.rms),
            "sigma_ci95_deg": [_num(self.sigma_ci95[0]), _num(self.sigma_ci95[1])],
            "dof": _num(self.dof),
            "dof_sigma": _num(self.dof_sigma),
            "dof_sigma_method": self.dof_sigma_method,
            "max_lag_s": None if self.max_lag_s is None else float(self.max_lag_s),
            "nperseg": None if self.nperseg is None else int(self.nperseg),
            "resolution_hz": float(self.resolution_hz),
            "motion_band_hz": [float(self.motion_band[0]), float(self.motion_band[1])],
            "motion_band_source": self.motion_band_source,
            "bands": {k: v.to_dict() for k, v in self.bands.items()},
            "band": None if self.band is None else self.band.to_dict(),
            "findings": list(self.findings),
            "finding_details": [dict(x) for x in self.finding_details],
            "latency": None
            if self.latency_s is None
            else {
                "latency_s": _num(self.latency_s),
                "compensated": bool(self.latency_compensated),
            },
            "response": None if self.response is None else self.response.to_dict(arrays=False),
            "params": dict(self.params),
            "notes": list(self.notes),
            "sources": list(self.sources),
        }
        if arrays:
            out["curves"] = {
                "f_hz": _jsonable(self.f),
                "psd_deg2_per_hz": _jsonable(self.psd),
                "cumulative_deg2": _jsonable(self.cumulative),
                "lags_s": _jsonable(self.lags),
                "r_e_deg2": _jsonable(self.r_e),
            }
            if self.response is not None:
                out["response"] = self.response.to_dict(arrays=True)
        return out


# --------------------------------------------------------------------------------------------
# lag windows and correlation functions


def lag_window(name: str, m: int) -> np.ndarray:
    """Lag window ``w_k``, k = 0…M (one side; the window is even in k).

    Parameters
    ----------
    name : {"parzen", "tukey-hanning", "bartlett"}
        Parzen: ``1 − 6u² + 6|u|³`` for ``|u| ≤ 1/2``, ``2(1 − |u|)³`` for ``1/2 < |u| ≤ 1``;
        Tukey–Hanning: ``(1 + cos πu)/2``; Bartlett: ``1 − |u|``; ``u = k/M`` ([2], Ch. 6).
    m : int
        Maximum lag M, samples (≥ 2).

    Returns
    -------
    w : ndarray, shape (M + 1,)
        ``w_0 = 1`` and ``w_M = 0`` for all three windows.

    Notes
    -----
    Parzen and Bartlett have non-negative spectral windows, so their PSD estimates are
    non-negative and their coherence never exceeds 1; Tukey–Hanning has negative sidelobes
    and can give slightly negative ordinates next to strong peaks.
    """
    if m < 2:
        raise AnalysisError(f"maximum lag must be at least 2 samples, got {m}")
    u = np.arange(m + 1) / m
    if name == "parzen":
        return np.where(u <= 0.5, 1.0 - 6.0 * u**2 + 6.0 * u**3, 2.0 * (1.0 - u) ** 3)
    if name == "tukey-hanning":
        return 0.5 * (1.0 + np.cos(np.pi * u))
    if name == "bartlett":
        return 1.0 - u
    raise AnalysisError(
        f"unknown lag window {name!r} (expected one of {', '.join(sorted(LAG_WINDOWS))})"
    )


def correlation_functions(
    x, y, fs: float, *, max_lag_s: float | None = None, heading: bool = False, detrend=None
) -> Correlations:
    """The four correlation functions of formula 2 and ``R_ε``, by zero-padded FFT.

    Parameters
    ----------
    x, y : array_like
        Reference (bench) and device angles, deg, sampled together at `fs`.
    fs : float
        Sample rate, Hz.
    max_lag_s : float, optional
        Largest lag returned, s. Default: a tenth of the record.
    heading : bool
        Angles are headings: see Notes.
    detrend : {None, "constant", "linear"}
        Signals are always centred (the correlation functions of the method are covariance
        functions); ``"linear"`` also removes a least-squares line from each.

    Returns
    -------
    Correlations

    Notes
    -----
    With centred ``x_c``, ``y_c`` of length N and the biased estimator
    ``R_xy(k) = (1/N) Σ_t x_c[t]·y_c[t+k]``, the signals are zero-padded to
    ``L ≥ N + M`` so that the circular correlation of the FFT does not wrap for
    ``|k| ≤ M``: ``R_xy = IFFT(conj(X)·Y)/N``. Formula 2 then equals, exactly, the biased
    autocovariance of ``ε_c = y_c − x_c``.

    For headings, ``x`` is unwrapped and the device is put on the same turn,
    ``y_u = x_u + wrap(y − x)``, so that ``y_u − x_u`` is the wrapped error ε and the four
    functions are those of continuous angles.
    """
    xc, yc, _, _ = _prepare(x, y, fs, heading=heading, detrend=detrend)
    n = xc.size
    m = _default_lag(n) if max_lag_s is None else round(max_lag_s * fs)
    if not 1 <= m < n:
        raise AnalysisError(
            f"max_lag_s = {max_lag_s} s gives {m} lags for a record of {n} samples "
            f"(expected 1 to {n - 1})"
        )
    r_x, r_y, r_xy, r_yx = _correlate(xc, yc, m)
    return Correlations(
        lags=np.arange(m + 1) / fs,
        r_x=r_x,
        r_y=r_y,
        r_xy=r_xy,
        r_yx=r_yx,
        r_e=r_x + r_y - r_xy - r_yx,
        n=n,
        fs=float(fs),
    )


def psd_from_correlation(r, fs: float, *, window: str = "parzen") -> tuple[np.ndarray, np.ndarray]:
    """One-sided PSD from an even correlation function (formula 1, Blackman–Tukey).

    Parameters
    ----------
    r : array_like, shape (M + 1,)
        ``R(τ_k)`` for k = 0…M (deg²); the function is taken as even.
    fs : float
        Sample rate, Hz.
    window : str
        Lag window, see :func:`lag_window`.

    Returns
    -------
    f : ndarray, shape (M + 1,)
        ``f_j = j·fs/(2M)``, 0…fs/2, Hz.
    G : ndarray
        ``G(f) = 2·Δt·[w_0 R_0 + 2 Σ_{k=1}^{M} w_k R_k cos(2π f k Δt)]``, deg²/Hz: the
        discrete form of ``G(f) = 2·S_ε(2πf)``, ``S_ε(ω) = 2∫₀^∞ w(τ) R(τ) cos ωτ dτ``.

    Notes
    -----
    On this grid the trapezoid rule over [0, fs/2] returns ``w_0 R_0 = R_0`` exactly (discrete
    Parseval), so the area equals the variance ``R(0)`` to rounding.
    """
    r = np.asarray(r, dtype=float)
    m = r.size - 1
    w = lag_window(window, m)
    return _grid(m, fs), _bt_sym(w * r, m) * (2.0 / fs)


def band_variance(f, G, f1: float, f2: float) -> float:
    """Area of a one-sided PSD over ``[f1, f2]``.

    Parameters
    ----------
    f : array_like
        Increasing frequencies, Hz.
    G : array_like
        PSD at `f`, unit²/Hz.
    f1, f2 : float
        Band edges, Hz, clipped to ``[f[0], f[-1]]``.

    Returns
    -------
    float
        ``∫_{f1}^{f2} G df`` by the trapezoid rule with G linear between grid points (exact
        for that interpolant, so adjacent bands add up to the whole area), unit².
    """
    f = np.asarray(f, dtype=float)
    G = np.asarray(G, dtype=float)
    lo, hi = max(float(f1), f[0]), min(float(f2), f[-1])
    if hi <= lo:
        return 0.0
    inside = (f > lo) & (f < hi)
    ff = np.concatenate(([lo], f[inside], [hi]))
    gg = np.concatenate(([np.interp(lo, f, G)], G[inside], [np.interp(hi, f, G)]))
    return float(np.trapezoid(gg, ff))


def motion_band_from_psd(
    f,
    G,
    *,
    level_db: float | None = MOTION_BAND_LEVEL_DB,
    fraction: float | None = None,
    f_min: float = 0.0,
) -> tuple[float, float]:
    """Frequency band of a motion from its PSD.

    Parameters
    ----------
    f, G : array_like
        Frequencies (Hz) and one-sided PSD of the reference motion (deg²/Hz).
    level_db : float, optional
        Level rule (default, −30 dB): the band runs from the lowest to the highest frequency
        where ``G ≥ 10^(level_db/10)·max G``.
    fraction : float, optional
        Variance rule, instead of the level rule: the band holds the central `fraction` of
        the variance, ``(1 − fraction)/2`` being left on each side (linear interpolation of
        the running trapezoid area).
    f_min : float
        Ordinates below this frequency (Hz) are left out of both rules, so the band never
        starts below it: :func:`evaluate` passes two resolution bandwidths, which drops the
        DC ordinate (the reference's mean and, for Welch, scipy's undoubled edge) and the
        cells a drift of the reference fills.

    Returns
    -------
    f1, f2 : float
        Band edges, Hz.

    Notes
    -----
    The level rule finds where a bench program actually has power, tails included; the
    variance rule cuts a peaked sea spectrum's tails (for a JONSWAP roll program of
    0.05–0.6 Hz the central 98 % ends near 0.36 Hz), which is where a device's dynamic error
    ``|H − 1|²·G`` is largest, and would file that error under "noise". The estimate's
    resolution ``b`` smears each line: with the Parzen window (sidelobes −26.5, −35.5 dB…,
    and those of neighbouring lines add up) the level rule's band comes out some 2–5·b wider
    than the program on each side, so the error at the outermost components stays inside.
    """
    f = np.asarray(f, dtype=float)
    G = np.clip(np.asarray(G, dtype=float), 0.0, None)
    if f_min > 0:
        keep = f >= f_min
        if keep.sum() < 2:
            raise AnalysisError(
                f"f_min = {f_min:g} Hz leaves fewer than two PSD ordinates "
                f"(expected f_min below {f[-2]:g} Hz)"
            )
        f, G = f[keep], G[keep]
    c = _cumtrapz(G, f)
    total = c[-1]
    if not total > 0:
        raise AnalysisError("the reference has no variance: the motion band cannot be estimated")
    if fraction is not None:
        if not 0 < fraction < 1:
            raise AnalysisError(f"fraction must be in (0, 1), got {fraction}")
        q = (1.0 - fraction) / 2.0
        return float(np.interp(q * total, c, f)), float(np.interp((1.0 - q) * total, c, f))
    if level_db is None or not level_db < 0:
        raise AnalysisError(f"level_db must be negative (dB below the peak), got {level_db}")
    floor = G.max() * 10.0 ** (level_db / 10.0)
    above = np.flatnonzero(np.greater_equal(G, floor))
    return float(f[above[0]]), float(f[above[-1]])


# --------------------------------------------------------------------------------------------
# evaluate


def evaluate(
    x,
    y,
    fs: float,
    *,
    heading: bool = False,
    method: str = "blackman-tukey",
    max_lag_s: float | None = None,
    resolution_hz: float | None = None,
    nperseg: int | None = None,
    motion_band: tuple[float, float] | None = None,
    band: tuple[float, float] | None = None,
    detrend: str | None = None,
    window: str | None = None,
) -> Evaluation:
    """Dynamic-mode error of a device by the spectral method (formulas 1 and 2).

    Parameters
    ----------
    x, y : array_like
        Reference (bench) and device angles, deg, synchronous, sampled at `fs`.
    fs : float
        Sample rate, Hz.
    heading : bool
        Headings: the error is wrapped into (−180°, 180°]; see
        :func:`correlation_functions` for how formula 2 is applied.
    method : {"blackman-tukey", "bt", "welch"}
        Estimator of the error PSD.
    max_lag_s : float, optional
        Blackman–Tukey maximum lag M/fs, s. Default a tenth of the record.
    resolution_hz : float, optional
        Requested bandwidth, Hz, instead of `max_lag_s` / `nperseg`:
        ``M = fs/(b·∫w²)`` or ``nperseg = 1.5·fs/b`` (Hann).
    nperseg : int, optional
        Welch segment length, samples. Default an eighth of the record; 50 % overlap.
    motion_band : (float, float), optional
        Motion band, Hz, e.g. the program's frequency range (best, when known). Default:
        where the reference's PSD, estimated the same way, is within 30 dB of its peak
        (:func:`motion_band_from_psd`).
    band : (float, float), optional
        A band [f1, f2], Hz, in which σ is reported as well (the operating range).
    detrend : {None, "constant", "linear"}
        The signals are always centred; ``"linear"`` also removes a line from each.
    window : str, optional
        Lag window for Blackman–Tukey (``"parzen"`` default, ``"tukey-hanning"``,
        ``"bartlett"``); for Welch only ``"hann"``.

    Returns
    -------
    Evaluation

    Raises
    ------
    RecordTooShortError
        The record is shorter than the requested resolution needs: Blackman–Tukey needs
        ``M ≤ N/5``, i.e. a duration of at least ``5/(b·∫w²)`` (≈ 9.3/b for Parzen);
        Welch needs ``nperseg ≤ N/3``, i.e. at least ``4.5/b``.
    AnalysisError
        Inconsistent arrays or options.

    Notes
    -----
    The area under ``G`` over [0, fs/2] is the variance ``D`` and ``σ = √D`` (formula 1). For
    Blackman–Tukey it equals ``R_ε(0)`` and therefore ``np.std`` of the centred error; Welch's
    per-segment centring and window make it smaller when the record drifts. The mean error is
    reported separately and ``RMS = √(mean² + σ²)``.

    The CI of σ is ``[σ·√(ν/χ²_{0.975,ν}), σ·√(ν/χ²_{0.025,ν})]`` with ν from the error's
    own correlation function (Bartlett's formula for the variance of a sample variance,
    ``ν = R(0)²/Σ_k A(k)·R(k)²``, ``A`` the autocorrelation of the weights the estimator puts
    on ``ε_t²``; [5]), summed to Sokal's automatic window ([6]). It does not use the smoothed
    PSD: ``2·T·B_s`` with ``B_s = (∫G)²/∫G²`` ([4]) from a lag-windowed ``G`` counts a resonance
    as wide as the window and overstates ν (57 for records that behave like 20). Each band's
    ν is the same formula on the band-limited error. Over ≥ 400 Gaussian records of known
    process σ (narrow-band ζ = 0.05, broad-band, with drift; 5 and 15 min; both estimators)
    the interval covers 95 ± 2 % (``benchmarks/bench_coverage.py``). Two things it cannot
    hold: a drift slower than the record (the centring removes part of it: the
    ``interval_unreliable`` finding) and, for Welch, the variance its per-segment centring
    loses (when Welch's σ and the time-domain σ differ by more than 2 % the interval is
    extended to the time-domain σ's, with the ``sigma_mismatch`` finding). An error made of a
    few sines of fixed amplitude varies less than a Gaussian process and the interval is
    then conservative.

    The error variance is split into drift (``f < f1`` of the motion band), motion band and
    noise (``f > f2``). An estimated motion band starts at least two resolution bandwidths
    above 0 Hz, so the drift band always holds the cells below the resolution; a given
    motion band is widened by 2.5 resolution bandwidths each side (``motion_band_widened``).

    Examples
    --------
    >>> import numpy as np
    >>> from analysis.spectral import evaluate
    >>> fs = 10.0
    >>> t = np.arange(9000) / fs
    >>> x = 5 * np.sin(2 * np.pi * 0.1 * t)
    >>> y = x + 0.1 * np.random.default_rng(0).standard_normal(t.size)
    >>> round(evaluate(x, y, fs).sigma, 2)
    0.1
    """
    method = _method_name(method)
    xc, yc, e_mean, notes = _prepare(x, y, fs, heading=heading, detrend=detrend)
    n = xc.size
    fs = float(fs)
    sp = _spectra(
        xc,
        yc,
        fs,
        method=method,
        max_lag_s=max_lag_s,
        resolution_hz=resolution_hz,
        nperseg=nperseg,
        window=window,
    )
    duration = n / fs
    ec = yc - xc
    sigma_time = float(np.std(ec))
    cumulative = _cumtrapz(sp.G_e, sp.f)
    variance = float(cumulative[-1])
    sigma = math.sqrt(max(variance, 0.0))
    f_floor = _BAND_FLOOR_CELLS * sp.resolution_hz
    if motion_band is None:
        if (sp.f >= f_floor).sum() >= 2 and np.any(sp.G_xx[sp.f >= f_floor] > 0):
            mb = motion_band_from_psd(
                sp.f, sp.G_xx, level_db=MOTION_BAND_LEVEL_DB, f_min=f_floor
            )
            mb_source = (
                f"estimated: where the reference's {sp.method} PSD is within "
                f"{-MOTION_BAND_LEVEL_DB:g} dB of its peak, above "
                f"{_BAND_FLOOR_CELLS:g} resolution bandwidths ({f_floor:.3g} Hz)"
            )
            if sp.method == "welch":
                # Hann's main lobe falls to −30 dB within ±2 bins: the level rule's band
                # is tight and the error's own leakage from the motion would count as drift
                mb = _widen_band(mb, sp.resolution_hz, fs)
                mb_source += (
                    f", widened by {_BAND_WIDEN_CELLS:g} resolution bandwidths for the "
                    "error's leakage"
                )
        else:
            mb = (0.0, fs / 2.0)
            mb_source = "the reference has no variance: the whole band"
        mb_given = None
    else:
        mb_given = _check_band(motion_band, fs, "motion_band")
        mb = _widen_band(mb_given, sp.resolution_hz, fs)
        mb_source = "given" if mb == mb_given else (
            f"given {mb_given[0]:.4g}–{mb_given[1]:.4g} Hz, widened by "
            f"{_BAND_WIDEN_CELLS:g} resolution bandwidths for the estimate's leakage"
        )
    weights = None if sp.nperseg is None else _estimator_weights(n, sp.nperseg)
    dofs = _DofEngine(ec, weights, split=mb[1], q=max(1, (sp.nperseg or 0) // 32))
    dof_sigma, dof_lag, dof_closed = dofs.dof(fs)
    ci = _sigma_ci(sigma, dof_sigma)
    dof_method = "correlation" if dof_closed else "correlation-unclosed"
    loss = min(dofs.centring_loss(dof_lag), _MAX_CENTRING_LOSS) if variance > 0 else 0.0
    if loss > 0:
        # E[σ̂²] = σ²(1 − loss): the interval of the process σ is the χ² one over √(1 − loss)
        ci = (ci[0] / math.sqrt(1.0 - loss), ci[1] / math.sqrt(1.0 - loss))
    interval = {
        "dof_lag_s": dof_lag / fs, "closed": dof_closed, "widened_to_time": False,
        "centring_loss": loss, "slow_share": dofs.slow_share(_SLOW_CYCLES),
    }
    if (
        sp.method == "welch"
        and sigma_time > 0
        and abs(sigma - sigma_time) / sigma_time > _SIGMA_MISMATCH
    ):
        # Welch's per-segment centring loses what varies slower than a segment: a bias the
        # χ² interval does not hold. The interval then spans the time-domain σ's as well.
        ci_t = _sigma_ci(sigma_time, dofs.dof(fs, weights="uniform")[0])
        ci = (min(ci[0], ci_t[0]), max(ci[1], ci_t[1]))
        dof_method += "+time-domain"
        interval["widened_to_time"] = True

    bands = {
        "drift": _band_share("drift", sp.f, sp.G_e, 0.0, mb[0], variance, dofs, fs),
        "motion": _band_share("motion", sp.f, sp.G_e, mb[0], mb[1], variance, dofs, fs),
        "noise": _band_share("noise", sp.f, sp.G_e, mb[1], fs / 2.0, variance, dofs, fs),
    }
    user_band = None
    if band is not None:
        b1, b2 = _check_band(band, fs, "band")
        user_band = _band_share("band", sp.f, sp.G_e, b1, b2, variance, dofs, fs)

    from analysis.response import _response_from_spectra

    response = _response_from_spectra(sp)
    findings = _findings(
        sigma=sigma,
        sigma_time=sigma_time,
        mean=e_mean,
        bands=bands,
        user_band=user_band,
        f=sp.f,
        G=sp.G_e,
        variance=variance,
        resolution_hz=sp.resolution_hz,
        method=sp.method,
        duration=duration,
        dof_sigma=dof_sigma,
        interval=interval,
        motion_band_given=mb_given,
        motion_band=mb,
        ci=ci,
    )
    params = {
        "method": sp.method,
        "window": sp.window,
        "max_lag_s": max_lag_s,
        "resolution_hz": resolution_hz,
        "nperseg": nperseg,
        "motion_band": None if motion_band is None else [float(v) for v in motion_band],
        "band": None if band is None else [float(v) for v in band],
        "detrend": detrend,
        "heading": bool(heading),
    }
    return Evaluation(
        n=n,
        fs_hz=fs,
        duration_s=duration,
        heading=bool(heading),
        mean=e_mean,
        sigma=sigma,
        sigma_time=sigma_time,
        rms=math.hypot(e_mean, sigma),
        sigma_ci95=ci,
        dof=sp.dof,
        dof_sigma=dof_sigma,
        dof_sigma_method=dof_method,
        method=sp.method,
        window=sp.window,
        max_lag_s=None if sp.max_lag is None else sp.max_lag / fs,
        nperseg=sp.nperseg,
        resolution_hz=sp.resolution_hz,
        f=sp.f,
        psd=sp.G_e,
        cumulative=cumulative,
        lags=np.arange(sp.r_e.size) / fs,
        r_e=sp.r_e,
        bands=bands,
        motion_band=(float(mb[0]), float(mb[1])),
        motion_band_source=mb_source,
        band=user_band,
        findings=tuple(x["text"] for x in findings),
        finding_details=tuple(findings),
        response=response,
        params=params,
        notes=tuple(notes) + tuple(sp.notes),
    )


def evaluate_pair(pair, **kw) -> Evaluation:
    """:func:`evaluate` on a :class:`analysis.prepare.Pair`.

    Parameters
    ----------
    pair : Pair
        Aligned reference and device (``pair.x``, ``pair.y`` on one clock at ``pair.fs``);
        ``pair.heading`` sets the heading mode unless `heading` is passed.
    **kw
        Options of :func:`evaluate`.

    Returns
    -------
    Evaluation
        With the pair's latency, sources and notes attached, and the pair's own findings
        (``pair.findings``: time base, gaps, interpolation, headings — each
        ``{"code", "text", ...}``) ahead of the evaluation's in ``finding_details`` and, as
        English text, in ``findings``.
    """
    kw.setdefault("heading", bool(pair.heading))
    ev = evaluate(pair.x, pair.y, pair.fs, **kw)
    own = tuple(dict(d) for d in (getattr(pair, "findings", None) or ()))
    return _replace(
        ev,
        latency_s=float(pair.latency_s),
        latency_compensated=bool(pair.latency_compensated),
        sources=tuple(pair.sources),
        notes=tuple(pair.notes) + ev.notes,
        finding_details=own + ev.finding_details,
        findings=tuple(str(d.get("text", "")) for d in own) + ev.findings,
    )


# --------------------------------------------------------------------------------------------
# display helpers (the web layer thins curves with these; analysis itself keeps full arrays)


def decimate_minmax(t, v, n_buckets: int) -> tuple[np.ndarray, np.ndarray]:
    """Thin a time series for display, keeping its peaks.

    Parameters
    ----------
    t, v : array_like
        Time (any unit) and values, same length.
    n_buckets : int
        Number of equal-count buckets.

    Returns
    -------
    t_out, v_out : ndarray
        For each bucket its minimum and its maximum sample, in time order (``2·n_buckets``
        points at most); the input unchanged (copied) when it is already that short. The
        global extremes are always kept.
    """
    t = np.asarray(t)
    v = np.asarray(v)
    if t.shape != v.shape or t.ndim != 1:
        raise AnalysisError(f"t and v must be 1-D of one length, got {t.shape} and {v.shape}")
    if n_buckets < 1:
        raise AnalysisError(f"n_buckets must be at least 1, got {n_buckets}")
    n = v.size
    if n <= 2 * n_buckets:
        return t.copy(), v.copy()
    k = -(-n // n_buckets)
    nb = -(-n // k)
    padded = np.concatenate((v, np.full(nb * k - n, v[-1])))
    blocks = padded.reshape(nb, k)
    base = np.arange(nb) * k
    i_min = np.minimum(base + np.argmin(blocks, axis=1), n - 1)
    i_max = np.minimum(base + np.argmax(blocks, axis=1), n - 1)
    idx = np.unique(np.concatenate((i_min, i_max)))
    return t[idx], v[idx]


def log_bin(f, G, n_per_decade: int = 20, *, return_edges: bool = False) -> tuple:
    """Average a PSD in logarithmic frequency bins, keeping its area.

    Parameters
    ----------
    f : array_like
        Increasing frequencies, Hz (``f[0]`` may be 0).
    G : array_like
        PSD, unit²/Hz.
    n_per_decade : int
        Bins per decade of frequency.
    return_edges : bool
        Also return the bin edges (Hz), ``len(fc) + 1`` values.

    Returns
    -------
    fc : ndarray
        Bin centres, Hz: the geometric mean of the edges (half the upper edge for the first bin
        when it starts at 0 Hz).
    Gb : ndarray
        Mean PSD over each bin, ``(C(f_b) − C(f_a))/(f_b − f_a)`` with ``C`` the running
        trapezoid area; unit²/Hz.
    edges : ndarray
        Only with `return_edges`.

    Notes
    -----
    Bin edges are grid frequencies (where the grid is coarser than a log bin, a bin is one grid
    cell), the first bin starts at ``f[0]``, so ``Σ Gb·(f_b − f_a)`` equals the trapezoid area
    of ``G`` over ``[f[0], f[-1]]`` exactly.
    """
    f = np.asarray(f, dtype=float)
    G = np.asarray(G, dtype=float)
    if f.shape != G.shape or f.ndim != 1 or f.size < 2:
        raise AnalysisError("f and G must be 1-D of one length (at least 2 points)")
    if n_per_decade < 1:
        raise AnalysisError(f"n_per_decade must be at least 1, got {n_per_decade}")
    positive = f[f > 0]
    if positive.size < 2:
        fc = np.array([f.mean()])
        Gb = np.array([band_variance(f, G, f[0], f[-1]) / np.ptp(f)])
        return (fc, Gb, f[[0, -1]]) if return_edges else (fc, Gb)
    lo, hi = positive[0], positive[-1]
    n_edges = max(2, math.ceil(math.log10(hi / lo) * n_per_decade) + 1)
    targets = np.geomspace(lo, hi, n_edges)
    idx = np.unique(np.concatenate(([0], np.searchsorted(f, targets), [f.size - 1])))
    idx = idx[idx < f.size]
    c = _cumtrapz(G, f)
    a, b = idx[:-1], idx[1:]
    Gb = (c[b] - c[a]) / (f[b] - f[a])
    fc = np.where(f[a] > 0, np.sqrt(np.abs(f[a] * f[b])), 0.5 * f[b])
    return (fc, Gb, f[idx]) if return_edges else (fc, Gb)


# --------------------------------------------------------------------------------------------
# private engine


class _Spectra(NamedTuple):
    """Auto/cross spectra of one estimator, shared by :func:`evaluate` and the response."""

    f: np.ndarray
    G_xx: np.ndarray
    G_yy: np.ndarray
    G_xy: np.ndarray  # complex
    G_e: np.ndarray
    r_e: np.ndarray
    method: str
    window: str
    max_lag: int | None
    nperseg: int | None
    resolution_hz: float
    dof: float
    notes: tuple[str, ...]


def _spectra(xc, yc, fs, *, method, max_lag_s, resolution_hz, nperseg, window) -> _Spectra:
    n = xc.size
    duration = n / fs
    if method == "blackman-tukey":
        if nperseg is not None:
            raise AnalysisError("nperseg applies to method='welch'; use max_lag_s")
        window = window or "parzen"
        if window not in LAG_WINDOWS:
            raise AnalysisError(
                f"unknown lag window {window!r} "
                f"(expected one of {', '.join(sorted(LAG_WINDOWS))})"
            )
        c_w = LAG_WINDOWS[window]
        m = _bt_lag(n, fs, c_w, window, max_lag_s, resolution_hz)
        r_x, r_y, r_xy, r_yx = _correlate(xc, yc, m)
        r_e = r_x + r_y - r_xy - r_yx  # formula 2
        w = lag_window(window, m)
        scale = 2.0 / fs  # G = 2·Δt·Σ w R e^{−jωτ}: one-sided, formula 1
        G_xx = _bt_sym(w * r_x, m) * scale
        G_yy = _bt_sym(w * r_y, m) * scale
        G_xy = _bt_cross(w * r_xy, w * r_yx, m) * scale
        G_e = _bt_sym(w * r_e, m) * scale
        sum_w2 = 2.0 * np.sum(w**2) - 1.0  # Σ_{k=−M}^{M} w_k²
        return _Spectra(
            f=_grid(m, fs),
            G_xx=G_xx,
            G_yy=G_yy,
            G_xy=G_xy,
            G_e=G_e,
            r_e=r_e,
            method="blackman-tukey",
            window=window,
            max_lag=m,
            nperseg=None,
            resolution_hz=fs / sum_w2,
            dof=2.0 * n / sum_w2,
            notes=(
                f"Blackman–Tukey: formula 2 on biased (1/N) FFT correlation functions, "
                f"{window} lag window, maximum lag {m / fs:.4g} s",
            ),
        )

    if max_lag_s is not None:
        raise AnalysisError("max_lag_s applies to method='blackman-tukey'; use nperseg")
    if window not in (None, "hann"):
        raise AnalysisError(f"Welch uses the Hann segment window, got window={window!r}")
    seg = _welch_segment(n, fs, nperseg, resolution_hz)
    nfft = next_fast_len(seg)
    kw = {
        "fs": fs,
        "window": "hann",
        "nperseg": seg,
        "noverlap": seg // 2,
        "nfft": nfft,
        "detrend": "constant",
        "scaling": "density",
    }
    import scipy.signal  # Welch only: the Blackman–Tukey path does not import scipy.signal

    f, G_xx = scipy.signal.welch(xc, **kw)
    _, G_yy = scipy.signal.welch(yc, **kw)
    _, G_xy = scipy.signal.csd(xc, yc, **kw)  # conj(X)·Y: R_xy(τ) = E[x(t) y(t+τ)]
    # scipy halves nothing at 0 and Nyquist, doubles the rest; make all ordinates densities
    # so the trapezoid rule gives scipy's area.
    edge = [0, -1] if nfft % 2 == 0 else [0]
    for arr in (G_xx, G_yy, G_xy):
        arr[edge] *= 2.0
    G_e = G_xx + G_yy - 2.0 * G_xy.real  # Fourier transform of formula 2
    import scipy.signal

    win = scipy.signal.get_window("hann", seg)
    r_e = _autocorrelate(yc - xc, seg)
    return _Spectra(
        f=f,
        G_xx=G_xx,
        G_yy=G_yy,
        G_xy=G_xy,
        G_e=G_e,
        r_e=r_e,
        method="welch",
        window="hann",
        max_lag=None,
        nperseg=seg,
        resolution_hz=fs * np.sum(win**2) / np.sum(win) ** 2,
        dof=_welch_dof(win, seg // 2, n),
        notes=(
            f"Welch: Hann segments of {seg / fs:.4g} s, 50 % overlap, "
            f"{1 + (n - seg) // (seg - seg // 2)} segments, record {duration:.4g} s",
        ),
    )


def _prepare(x, y, fs, *, heading, detrend):
    """Validate, wrap (headings), centre and detrend; return x_c, y_c, mean error, notes."""
    if not (isinstance(fs, int | float | np.floating | np.integer) and math.isfinite(fs)):
        raise AnalysisError(f"fs must be a finite number of hertz, got {fs!r}")
    if fs <= 0:
        raise AnalysisError(f"fs must be positive, got {fs} Hz")
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.ndim != 1 or y.ndim != 1 or x.size != y.size:
        raise AnalysisError(
            f"x and y must be 1-D arrays of one length, got shapes {x.shape} and {y.shape}"
        )
    for name, arr in (("x", x), ("y", y)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise AnalysisError(
                f"{name} has {bad.size} non-finite values (first at index {bad[0]}); "
                "expected finite angles in degrees"
            )
    n = x.size
    if n < _MIN_SAMPLES:
        raise RecordTooShortError(
            f"record of {n} samples is too short for a spectral estimate "
            f"(expected at least {_MIN_SAMPLES})",
            duration_s=n / fs,
            required_s=_MIN_SAMPLES / fs,
            code="too_few_samples", params={"samples": int(n), "required": _MIN_SAMPLES},
        )
    notes = []
    if heading:
        e = _wrap180(y - x)
        x = np.unwrap(x, period=360.0)
        y = x + e
        notes.append(
            "heading: error wrapped into (−180°, 180°]; R_x, R_y, R_xy, R_yx computed on the "
            "unwrapped reference x_u and the device on the same turn, y_u = x_u + wrap(y − x)"
        )
    e_mean = float(np.mean(y - x))
    if detrend in (None, "constant"):
        xc = x - x.mean()
        yc = y - y.mean()
    elif detrend == "linear":
        import scipy.signal

        xc = scipy.signal.detrend(x, type="linear")
        yc = scipy.signal.detrend(y, type="linear")
        notes.append("a least-squares line was removed from x and y (and so from the error)")
    else:
        raise AnalysisError(f"detrend must be None, 'constant' or 'linear', got {detrend!r}")
    return xc, yc, e_mean, notes


def _wrap180(a):
    """Wrap degrees into (−180, 180]."""
    return 180.0 - np.mod(180.0 - a, 360.0)


def _method_name(method: str) -> str:
    key = str(method).lower().replace("_", "-")
    if key in ("blackman-tukey", "bt"):
        return "blackman-tukey"
    if key == "welch":
        return "welch"
    raise AnalysisError(f"unknown method {method!r} (expected 'blackman-tukey', 'bt' or 'welch')")


def _default_lag(n: int) -> int:
    return max(2, int(n * _BT_DEFAULT_LAG_FRACTION))


def _bt_lag(n, fs, c_w, window, max_lag_s, resolution_hz) -> int:
    duration = n / fs
    if max_lag_s is not None and resolution_hz is not None:
        raise AnalysisError("give max_lag_s or resolution_hz, not both")
    if resolution_hz is not None:
        if not resolution_hz > 0:
            raise AnalysisError(f"resolution_hz must be positive, got {resolution_hz}")
        m = math.ceil(fs / (resolution_hz * c_w))
        asked = f"a resolution of {resolution_hz:g} Hz with the {window} lag window"
    elif max_lag_s is not None:
        if not max_lag_s > 0:
            raise AnalysisError(f"max_lag_s must be positive, got {max_lag_s}")
        m = round(max_lag_s * fs)
        asked = f"a maximum lag of {max_lag_s:g} s"
    else:
        return _default_lag(n)
    m = max(m, 2)
    if m > _BT_MAX_LAG_FRACTION * n:
        need = m / (_BT_MAX_LAG_FRACTION * fs)
        raise RecordTooShortError(
            f"record of {duration:.4g} s is too short for {asked}: it needs at least "
            f"{need:.4g} s (maximum lag {m / fs:.4g} s at most a fifth of the record)",
            duration_s=duration,
            required_s=need,
            code="record_too_short", params={"duration_s": duration, "required_s": need},
        )
    return m


def _welch_segment(n, fs, nperseg, resolution_hz) -> int:
    duration = n / fs
    if nperseg is not None and resolution_hz is not None:
        raise AnalysisError("give nperseg or resolution_hz, not both")
    if resolution_hz is not None:
        if not resolution_hz > 0:
            raise AnalysisError(f"resolution_hz must be positive, got {resolution_hz}")
        seg = math.ceil(1.5 * fs / resolution_hz)  # Hann ENBW = 1.5·fs/nperseg
        asked = f"a resolution of {resolution_hz:g} Hz (Hann segments of {seg / fs:.4g} s)"
    elif nperseg is not None:
        seg = int(nperseg)
        if seg < 8:
            raise AnalysisError(f"nperseg must be at least 8 samples, got {nperseg}")
        asked = f"segments of {seg} samples ({seg / fs:.4g} s)"
    else:
        return max(8, int(n * _WELCH_DEFAULT_SEGMENT_FRACTION))
    seg = max(seg, 8)
    if seg * _WELCH_MIN_SEGMENTS > n:
        need = seg * _WELCH_MIN_SEGMENTS / fs
        raise RecordTooShortError(
            f"record of {duration:.4g} s is too short for {asked}: it needs at least "
            f"{need:.4g} s (three segment lengths)",
            duration_s=duration,
            required_s=need,
            code="record_too_short", params={"duration_s": duration, "required_s": need},
        )
    return seg


def _correlate(xc, yc, m):
    """Biased R_x, R_y, R_xy, R_yx at lags 0…m by FFT zero-padded to L ≥ N + m (no wrap)."""
    n = xc.size
    nfft = next_fast_len(n + m)
    X = np.fft.rfft(xc, nfft)
    Y = np.fft.rfft(yc, nfft)
    r_x = np.fft.irfft(X.real**2 + X.imag**2, nfft)[: m + 1] / n
    r_y = np.fft.irfft(Y.real**2 + Y.imag**2, nfft)[: m + 1] / n
    X = np.conj(X, out=X)
    X *= Y  # conj(X)·Y
    del Y
    c = np.fft.irfft(X, nfft)
    r_xy = c[: m + 1] / n
    r_yx = np.concatenate((c[:1], c[: nfft - m - 1 : -1])) / n  # R_xy(−k), k = 0…m
    return r_x, r_y, r_xy, r_yx


def _autocorrelate(ec, m):
    n = ec.size
    nfft = next_fast_len(n + m)
    E = np.fft.rfft(ec, nfft)
    return np.fft.irfft(E.real**2 + E.imag**2, nfft)[: m + 1] / n


def _grid(m, fs):
    return np.arange(m + 1) * (fs / (2.0 * m))


def _bt_sym(c, m):
    """Σ_{k=−M}^{M} c_|k| e^{−jπjk/M} at j = 0…M for an even sequence (length-2M DFT)."""
    seq = np.empty(2 * m)
    seq[: m + 1] = c
    seq[m + 1 :] = c[1:m][::-1]
    return np.fft.rfft(seq).real


def _bt_cross(c_pos, c_neg, m):
    """Σ_k c_k e^{−jπjk/M} at j = 0…M with c_k = c_pos[k] (k ≥ 0), c_neg[−k] (k < 0)."""
    seq = np.empty(2 * m)
    seq[: m + 1] = c_pos
    seq[m + 1 :] = c_neg[1:m][::-1]
    return np.fft.rfft(seq)


def _cumtrapz(G, f):
    out = np.zeros(f.size)
    np.cumsum(0.5 * (G[1:] + G[:-1]) * np.diff(f), out=out[1:])
    return out


class _DofEngine:
    """ν of quadratic estimates ``Σ a_t ε_t²`` from the error's own correlation function.

    Bartlett (1946): for a Gaussian ε, ``Var(Σ a_t ε_t²) = 2 Σ_k A(k)·R(k)²`` with
    ``A(k) = Σ_t a_t a_{t+k}``, so with ``Σ a_t = 1``

        ν = 2·E²/Var = R(0)² / Σ_k A(k)·R(k)² = 1 / (A(0)·τ),   τ = Σ_k (A(k)/A(0))·ρ(k)²

    (``a_t = 1/N`` for the Blackman–Tukey area ``R̂_ε(0)``: ``ν = N/τ``; the Hann² weights of
    the overlapping segments for Welch). ``τ`` is estimated from ``R̂_ε`` of the whole record
    (for a band, of the band-limited error: ``|E_j|²`` zeroed outside the band), rescaled by
    ``N/(N − k)`` (the biased estimator's ``E R̂(k) = (1 − k/N)·R(k)``), and summed over
    ``|k| ≤ M`` with Sokal's automatic window: the first ``M ≥ c·τ̂(M)``, ``c = 5``. No lag
    window widens the bandwidth: a resonance of damping ζ keeps its ``τ ≈ fs/(2ζω₀)``. The
    noise of ``R̂(k)²`` (``Var R̂(k) ≈ Σ R²/N``, growing ``τ̂`` by about ``2M/N``) is left in:
    it offsets the downward bias of ``ρ̂(k)`` on records only a few ``τ`` long, and
    ``benchmarks/bench_coverage.py`` shows ν's median within some 20 % of the true ν and the
    coverage at 95 ± 2 % with it. When no ``M ≤ N/2`` meets the rule the error is correlated
    over a good part of the record (a drift the record does not resolve): ν is then that of
    ``M = N/2`` and the result is marked unclosed. O(N log N): one forward FFT, one inverse FFT
    per band.

    References: M. S. Bartlett, J. R. Statist. Soc. Suppl. 8 (1946) 27–41; A. D. Sokal,
    "Monte Carlo methods in statistical mechanics", in Functional Integration, Plenum, 1997,
    Sect. 3 (automatic windowing).
    """

    def __init__(self, ec, a=None, *, split=None, q=1):
        n = ec.size
        self.n = n
        self.split = split
        self.m_max = max(2, n // 2)
        self.nfft = next_fast_len(n + self.m_max)
        E = np.fft.rfft(ec, self.nfft)
        self.power = E.real**2 + E.imag**2
        self.freq = np.arange(self.power.size) / self.nfft  # cycles per sample
        m = self.m_max
        k = np.arange(m + 1)
        self.unbias = (n / (n - k)) ** 2
        # uniform weights 1/N: A(k)/A(0) = 1 − k/N (the time-domain variance, BT's area)
        self.weights = {"uniform": (1.0 / n, 1.0 - k / n)}
        if a is not None:
            self.weights["estimator"] = (float(np.dot(a, a)), _weights_acf(a, m, q))
        else:
            self.weights["estimator"] = self.weights["uniform"]
        self._r = {}

    def _acf(self, fs, f1, f2):
        """``R̂`` of the error (or of its band [f1, f2] Hz) and the lag step ``s`` (samples).

        A band well below fs/2 is band-limited, and so is ``ρ²`` (to twice its top): its
        inverse FFT is taken on a grid 16× its top frequency, i.e. at lags ``k·s`` with
        ``s = nfft/n'`` — Poisson's summation formula then gives the lag sums exactly as
        ``s·Σ_k' g(k's)`` at a fraction of the cost. The whole error's ``R̂`` is that of the
        band above ``split`` (an inverse FFT) plus that of the band below it, interpolated
        from its 16× oversampled grid (linear: relative error below 1 %).
        """
        key = (f1, f2)
        if key in self._r:
            return self._r[key]
        if f1 is None:
            if self.split is not None and 0 < self.split < fs / 2:
                hi, _ = self._band_acf(fs, self.split, fs / 2.0)
                self._r[(self.split, fs / 2.0)] = (hi, 1.0)  # the noise band's
                lo, step = self._band_acf(fs, 0.0, self.split, upper_open=True)
                if step != 1.0:
                    lo = np.interp(np.arange(hi.size), np.arange(lo.size) * step, lo)
                out = (hi + lo[: hi.size], 1.0)
            else:
                out = (np.fft.irfft(self.power, self.nfft)[: self.m_max + 1], 1.0)
        else:
            out = self._band_acf(fs, f1, f2)
        self._r[key] = out
        return out

    def _band_acf(self, fs, f1, f2, *, upper_open=False):
        fc = self.freq * fs
        sel = (fc >= f1) & ((fc < f2) if upper_open else (fc <= f2))
        top = int(np.flatnonzero(sel)[-1]) if sel.any() else 0
        n_small = next_fast_len(16 * (top + 1))
        if n_small % 2 or 2 * n_small > self.nfft:
            return np.fft.irfft(np.where(sel, self.power, 0.0), self.nfft)[
                : self.m_max + 1
            ], 1.0
        p = np.zeros(n_small // 2 + 1)
        p[: top + 1] = np.where(sel[: top + 1], self.power[: top + 1], 0.0)
        step = self.nfft / n_small
        k_max = int(self.m_max / step) + 2
        return np.fft.irfft(p, n_small)[: k_max + 1] * (n_small / self.nfft), step

    def dof(self, fs, f1=None, f2=None, *, weights="estimator"):
        """(ν, M, closed) for the whole error or the band [f1, f2] Hz."""
        r, step = self._acf(fs, f1, f2)
        if not r[0] > 0:
            return float("nan"), 0, False
        a0, wacf = self.weights[weights]
        lags = np.arange(1, r.size) * step
        if step == 1.0:
            g = wacf[1 : r.size] * self.unbias[1 : r.size]
        else:
            grid = np.arange(wacf.size)
            g = np.interp(lags, grid, wacf) * np.interp(lags, grid, self.unbias)
        tau = step * (1.0 + 2.0 * np.cumsum(g * (r[1:] / r[0]) ** 2))
        ok = np.flatnonzero(lags >= _DOF_WINDOW_C * tau)
        closed = ok.size > 0
        i = int(ok[0]) if closed else tau.size - 1
        t = max(float(tau[i]), 1.0)  # τ ≥ ρ(0)² = 1
        return float(1.0 / (a0 * t)), round(float(lags[i])), closed

    def slow_share(self, periods):
        """Share of the error variance at frequencies below ``periods/T`` (raw periodogram)."""
        total = float(np.sum(self.power[1:]))
        if not total > 0:
            return 0.0
        sel = self.freq[1:] * self.n < periods * (1.0 + 1e-9)
        return float(np.sum(self.power[1:][sel]) / total)


    def centring_loss(self, m):
        """``Var(ē)/R̂(0)``: the share of the variance the record's own centring removes.

        ``E[s²] = σ²·(1 − Σ_k (1 − |k|/N)·ρ(k)/N)``; the sum is estimated as
        ``Σ_{|k|≤m} w_k R̂(k)/N`` with a Parzen lag window to ``m`` (non-negative: the Parzen
        estimate of the spectrum at 0 Hz). ``R̂`` of the centred record runs low at long lags,
        so for a drift slower than the record this is a lower bound.
        """
        r = self._acf(None, None, None)[0]
        m = int(min(max(m, 2), self.m_max))
        w = lag_window("parzen", m)
        return max(float((r[0] + 2.0 * np.sum(w[1:] * r[1 : m + 1])) / (self.n * r[0])), 0.0)


def _weights_acf(a, m, q):
    """``A(k)/A(0)``, k = 0…m, of smooth weights ``a`` from every `q`-th sample.

    ``A(k) = Σ_t a_t a_{t+k}``; Welch's Hann² weights vary over a segment, so with
    ``q ≤ nperseg/32`` the Riemann sums of the decimated weights give ``A`` to well under
    1 % and the FFT is `q` times shorter.
    """
    ad = a[::q]
    nfft = next_fast_len(ad.size + m // q + 2)
    fa = np.fft.rfft(ad, nfft)
    ac = np.fft.irfft(fa.real**2 + fa.imag**2, nfft)[: m // q + 2]
    return np.interp(np.arange(m + 1), np.arange(ac.size) * q, ac / ac[0])


def _estimator_weights(n, seg):
    """Weights ``a_t`` (Σ = 1) Welch's area puts on ``ε_t²``: Hann² of each segment, summed."""
    import scipy.signal

    win = scipy.signal.get_window("hann", seg) ** 2
    step = seg - seg // 2
    nb = 1 + (n - seg) // step
    a = np.zeros(n)
    for s in range(nb):
        a[s * step : s * step + seg] += win
    return a / a.sum()


def _sigma_ci(sigma, dof):
    if not (math.isfinite(dof) and dof > 0 and sigma > 0):
        return (float("nan"), float("nan"))
    # χ²_ν quantiles without importing scipy.stats (half a second of the CLI)
    lo = sigma * math.sqrt(dof / chi2_ppf(0.975, dof))
    hi = sigma * math.sqrt(dof / chi2_ppf(0.025, dof))
    return (float(lo), float(hi))


def _welch_dof(win, noverlap, n):
    """Welch dof, Percival & Walden (1993) eq. (292b).

    ``ν = 2N_B / (1 + 2 Σ_{m=1}^{N_B−1} (1 − m/N_B)·|Σ_t h_t h_{t+m·s}|²)`` with ``Σ h² = 1``,
    N_B segments and step s.
    """
    seg = win.size
    step = seg - noverlap
    nb = 1 + (n - seg) // step
    h = win / math.sqrt(np.sum(win**2))
    acc = 0.0
    for mm in range(1, nb):
        lag = mm * step
        if lag >= seg:
            break
        acc += (1.0 - mm / nb) * float(np.dot(h[: seg - lag], h[lag:])) ** 2
    return 2.0 * nb / (1.0 + 2.0 * acc)


def _check_band(band, fs, name):
    try:
        f1, f2 = (float(v) for v in band)
    except (TypeError, ValueError):
        raise AnalysisError(
            f"{name} must be two frequencies (f1, f2) in Hz, got {band!r}"
        ) from None
    if not (0.0 <= f1 < f2 <= fs / 2.0 + 1e-12):
        raise AnalysisError(
            f"{name} = [{f1:g}, {f2:g}] Hz is not a band inside [0, {fs / 2:g}] Hz "
            "(expected 0 ≤ f1 < f2 ≤ fs/2)"
        )
    return f1, min(f2, fs / 2.0)


def _widen_band(band, resolution_hz, fs):
    """A given motion band widened by ``_BAND_WIDEN_CELLS`` resolution bandwidths each side.

    The lag (or segment) window spreads each line over about ±2 b; a band given exactly at the
    program's edges would file that leakage under drift and noise. The lower edge is not
    moved below ``_BAND_FLOOR_CELLS·b`` (so the drift band keeps the cells the estimate
    resolves) unless it was given lower.
    """
    f1, f2 = band
    d = _BAND_WIDEN_CELLS * resolution_hz
    lo = max(f1 - d, min(f1, _BAND_FLOOR_CELLS * resolution_hz))
    hi = min(f2 + d, fs / 2.0)
    return (float(lo), float(hi))


def _band_share(name, f, G, f1, f2, total, dofs, fs):
    v = band_variance(f, G, f1, f2)
    dof = dofs.dof(fs, f1, f2)[0] if f2 > f1 else float("nan")
    s = math.sqrt(max(v, 0.0))
    return BandShare(
        name=name,
        f1=float(f1),
        f2=float(f2),
        variance=v,
        sigma=s,
        fraction=v / total if total > 0 else float("nan"),
        dof=dof,
        ci95=_sigma_ci(s, dof),
    )


_BAND_WORDS = {
    "drift": "low-frequency drift",
    "motion": "the motion band",
    "noise": "high-frequency noise",
}


def _findings(
    *,
    sigma,
    sigma_time,
    mean,
    bands,
    user_band,
    f,
    G,
    variance,
    resolution_hz,
    method,
    duration,
    dof_sigma,
    interval,
    motion_band_given,
    motion_band,
    ci=None,
):
    """Plain findings, each ``{"code", "text", ...values}``.

    ``text`` is the English sentence; the code and values let a user interface say the same
    in another language without parsing it.
    """
    out = []

    def say(code, text, **values):
        out.append({"code": code, "text": text, **{k: _num(v) if isinstance(v, float) else v
                                                    for k, v in values.items()}})

    d, m, z = bands["drift"], bands["motion"], bands["noise"]
    say(
        "band_split",
        f"Error variance split: {_pct(d.fraction)} low-frequency drift (below {d.f2:.3g} Hz), "
        f"{_pct(m.fraction)} motion band ({m.f1:.3g}–{m.f2:.3g} Hz), "
        f"{_pct(z.fraction)} high-frequency noise (above {z.f1:.3g} Hz).",
        drift_pct=100.0 * d.fraction, drift_hz=float(d.f2), motion_pct=100.0 * m.fraction,
        motion_lo_hz=float(m.f1), motion_hi_hz=float(m.f2), noise_pct=100.0 * z.fraction,
        noise_hz=float(z.f1),
    )
    for share in (d, z):
        if share.fraction >= _FINDING_SHARE:
            say(
                "band_dominant",
                f"{_BAND_WORDS[share.name].capitalize()} holds {_pct(share.fraction)} of the "
                f"error variance (σ = {share.sigma:.3g}° of {sigma:.3g}°).",
                band=share.name, pct=100.0 * share.fraction, band_sigma_deg=float(share.sigma),
                sigma_deg=float(sigma),
            )
    if sigma_time > 0:
        mismatch = abs(sigma - sigma_time) / sigma_time
        if mismatch > _SIGMA_MISMATCH:
            say(
                "sigma_mismatch",
                f"Spectral and time-domain σ disagree by {_pct(mismatch)} ({sigma:.3g}° vs "
                f"{sigma_time:.3g}°, {method}): the record may not be stationary.",
                pct=100.0 * mismatch, sigma_deg=float(sigma), sigma_time_deg=float(sigma_time),
                method=method,
            )
    if interval["widened_to_time"] and ci is not None:
        say(
            "interval_widened",
            f"The 95 % interval of σ was extended to {ci[0]:.3g}–{ci[1]:.3g}° so that it holds "
            f"the time-domain σ {sigma_time:.3g}° as well: Welch's per-segment centring loses "
            "the error that varies slower than a segment.",
            ci_lo_deg=float(ci[0]), ci_hi_deg=float(ci[1]), sigma_time_deg=float(sigma_time),
        )
    long_period = duration / _SLOW_CYCLES
    slow_share = interval["slow_share"]
    if slow_share >= _SLOW_SHARE:
        say(
            "interval_unreliable",
            f"The 95 % interval of σ (ν = {dof_sigma:.3g}) may not hold the true σ: "
            f"{_pct(slow_share)} of the error variance is at periods longer than "
            f"{long_period:.4g} s (half the record), a drift the record hardly resolves; "
            "centring the record removes part of it, so σ and its interval may be low. "
            "Record longer, or find the drift's cause.",
            pct=100.0 * slow_share, period_s=float(long_period), dof_sigma=float(dof_sigma),
            centring_loss_pct=100.0 * float(interval["centring_loss"]),
        )
    if motion_band_given is not None and tuple(motion_band) != tuple(motion_band_given):
        say(
            "motion_band_widened",
            f"The given motion band {motion_band_given[0]:.4g}–{motion_band_given[1]:.4g} Hz "
            f"was widened to {motion_band[0]:.4g}–{motion_band[1]:.4g} Hz "
            f"({_BAND_WIDEN_CELLS:g} × the {resolution_hz:.3g} Hz resolution each side) so "
            "that the estimate's leakage from the motion is not counted as drift or noise.",
            given_lo_hz=float(motion_band_given[0]), given_hi_hz=float(motion_band_given[1]),
            lo_hz=float(motion_band[0]), hi_hz=float(motion_band[1]),
            resolution_hz=float(resolution_hz),
        )
    slow = band_variance(f, G, 0.0, resolution_hz)
    if variance > 0 and slow / variance >= _UNRESOLVED_SHARE:
        say(
            "unresolved_drift",
            f"{_pct(slow / variance)} of the error variance lies below {resolution_hz:.3g} Hz, "
            f"the estimate's resolution (periods longer than {1 / resolution_hz:.4g} s): a drift "
            "slower than the analysis resolves, so σ depends on the record length and the "
            "record may not be stationary.",
            pct=100.0 * slow / variance, resolution_hz=float(resolution_hz),
            period_s=float(1 / resolution_hz),
        )
    if sigma > 0 and abs(mean) > sigma:
        say(
            "mean_dominates",
            f"The mean (systematic) error {mean:.3g}° exceeds σ {sigma:.3g}°: "
            f"RMS = {math.hypot(mean, sigma):.3g}° is dominated by it; check the zero alignment.",
            mean_deg=float(mean), sigma_deg=float(sigma), rms_deg=float(math.hypot(mean, sigma)),
        )
    if user_band is not None:
        say(
            "user_band",
            f"σ in {user_band.f1:.3g}–{user_band.f2:.3g} Hz is {user_band.sigma:.3g}° "
            f"({_pct(user_band.fraction)} of the error variance).",
            f1_hz=float(user_band.f1), f2_hz=float(user_band.f2),
            band_sigma_deg=float(user_band.sigma), pct=100.0 * user_band.fraction,
        )
    return out


def _replace(ev, **changes):
    return dataclasses.replace(ev, **changes)


def _pct(v):
    return f"{100.0 * v:.0f} %"


def _num(v):
    v = float(v)
    return v if math.isfinite(v) else None


def _jsonable(a):
    a = np.asarray(a, dtype=float)
    if np.all(np.isfinite(a)):
        return a.tolist()
    return [float(v) if math.isfinite(v) else None for v in a.tolist()]
