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

import numpy as np

from analysis._engine import (
    _BAND_WIDEN_CELLS,
    _BT_MAX_LAG_FRACTION,
    _SIGMA_MISMATCH,
    _SLOW_CYCLES,
    LAG_WINDOWS,
    _bt_lag,
    _bt_sym,
    _correlate,
    _cumtrapz,
    _default_lag,
    _DofEngine,
    _dot,
    _estimator_weights,
    _grid,
    _jsonable,
    _num,
    _prepare,
    _sigma_ci,
    _spectra,
    _welch_segment,
    band_variance,
    lag_window,
)
from analysis._numeric import t_ppf
from analysis.display import decimate_minmax, log_bin
from analysis.errors import AnalysisError, OptionError, RecordTooShortError
from analysis.estimators import (
    BLACKMAN_TUKEY,
    DEFAULT_ESTIMATOR,
    ESTIMATOR_ALIASES,
    ESTIMATORS,
    LAG_WINDOW_NAMES,
    WELCH,
    method_name,
)
from analysis.findings import _SLOW_SHARE, spectral_findings
from analysis.nongauss import (
    dof_fourth_moment,
    motion_period,
    motion_repeats,
    non_gaussian,
    nonlinear_part,
)
from analysis.options import AnalysisOptions
from analysis.response import FrequencyResponse

__all__ = [
    "DEFAULT_ESTIMATOR",
    "ESTIMATORS",
    "ESTIMATOR_ALIASES",
    "LAG_WINDOWS",
    "MOTION_BAND_LEVEL_DB",
    "BandShare",
    "Correlations",
    "Evaluation",
    "band_variance",
    "check_options",
    "correlation_functions",
    "decimate_minmax",
    "evaluate",
    "evaluate_pair",
    "lag_window",
    "log_bin",
    "method_name",
    "motion_band_from_psd",
    "psd_from_correlation",
]

#: The estimated motion band is where the reference's PSD is within this many dB of its peak.
MOTION_BAND_LEVEL_DB = -30.0
#: Largest share of the variance the centring correction of the interval allows for.
_MAX_CENTRING_LOSS = 0.5
#: An estimated motion band starts at least this many resolution bandwidths above 0 Hz: the
#: DC cell and the first ones hold the reference's own mean and drift, not its motion — unless
#: the reference's own motion starts lower (:func:`_motion_floor`).
_BAND_FLOOR_CELLS = 2.0
#: The reference's motion, at the record's own resolution, starts where its Hann-tapered
#: periodogram is within ``MOTION_BAND_LEVEL_DB`` of its peak, above this many cells of 1/T
#: (DC and the Hann main lobe of what the linear detrend leaves of a drift).
_MOTION_FLOOR_RAW_CELLS = 3.0
#: ... and the floor is this many cells of 1/T below that start, so the Fejér leakage of the
#: error's periodogram (the band variances) from the lowest motion line stays out of drift.
_MOTION_FLOOR_MARGIN_CELLS = 2.0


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
            "fraction": _num(self.fraction),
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
        the time-domain σ's interval too; ``"+fourth-moment"`` when ν comes from the squared
        error's autocovariance (a non-Gaussian error, or one with lighter tails than a
        Gaussian's, as a quantised one); ``"+motion-repeats"`` when the reference repeats
        within the record and ν counts the squared error's correlation at the repeat lags
        (the ``motion_repeats`` finding when it stands out).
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
    response: FrequencyResponse | None = None
    finding_details: tuple[dict, ...] = ()
    params: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    latency_s: float | None = None
    latency_compensated: bool | None = None
    sources: tuple[str, ...] = ()
    dof_sigma_method: str = "correlation"
    mean_u: float = math.nan
    mean_dof: float = math.nan
    mean_ci95: tuple[float, float] = (math.nan, math.nan)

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
            "mean_u_deg": _num(self.mean_u),
            "mean_dof": _num(self.mean_dof),
            "mean_ci95_deg": [_num(self.mean_ci95[0]), _num(self.mean_ci95[1])],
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
        return _finite_tree(out)


# --------------------------------------------------------------------------------------------
# lag windows and correlation functions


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
    method: str = DEFAULT_ESTIMATOR,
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
    on ``ε_t²``; [5]), summed to Sokal's automatic window ([6]) closed on the correlated
    part's τ (a white component does not end it early). It does not use the smoothed
    PSD: ``2·T·B_s`` with ``B_s = (∫G)²/∫G²`` ([4]) from a lag-windowed ``G`` counts a resonance
    as wide as the window and overstates ν (57 for records that behave like 20). Each band's
    ν is the same formula on the band-limited error. Over ≥ 400 Gaussian records of known
    process σ (narrow-band ζ = 0.05, broad-band, with drift; 5 and 15 min; both estimators)
    the interval covers 95 ± 2 % (``benchmarks/bench_coverage.py``). The variance the
    estimator's centring removes (``E[σ̂²] = σ²(1 − ℓ)``: the record's mean, ``ℓ`` from the
    mean's long-run variance; each Welch segment's mean) is given back in the interval, its
    upper end with the mean's stated, widened variance when a drift is slower than the record
    resolves (:func:`_centring_losses`). What it still cannot hold is said: such a drift (the
    ``interval_unreliable`` finding) and a Welch σ more than 2 % from the time-domain σ (the
    interval is extended to the time-domain σ's, with the ``sigma_mismatch`` finding). An
    error made of a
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
    method = method_name(method)
    xc, yc, e_mean, notes, ec = _prepare(x, y, fs, heading=heading, detrend=detrend, error=True)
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
        shared=True,
        ec=ec,
    )
    duration = n / fs
    sigma_time, e2 = _sigma_time(ec)
    cumulative = _cumtrapz(sp.G_e, sp.f)
    variance = float(cumulative[-1])
    sigma = math.sqrt(max(variance, 0.0))
    mb, mb_source, mb_given = _motion_band(sp, fs, motion_band, xc)
    weights = None if sp.nperseg is None else _estimator_weights(n, sp.nperseg)
    dofs = _DofEngine(sp.err, weights, q=max(1, (sp.nperseg or 0) // 32))
    user = None if band is None else _check_band(band, fs, "band")
    dofs.plan_bands(fs, (*mb, *(user or ())))
    dof_gauss, dof_lag, dof_closed = dofs.dof(fs)
    odd = non_gaussian(ec, yc, fs, dof=dof_gauss, squares=e2)
    del e2
    dof_sigma, dof_method = _fourth_moment_dof(ec, dofs, dof_gauss, dof_closed, odd)
    dof_repeats, repeats = _motion_repeats(
        xc, ec, fs, weights, dof_sigma, dof_closed, dof_method.endswith("+fourth-moment"), odd
    )
    if dof_repeats is not None:
        dof_sigma = dof_repeats
        dof_method += "+motion-repeats"
    ci = _sigma_ci(sigma, dof_sigma)
    mean_var = _mean_variance(dofs, dof_lag)
    mean_iv, mean_findings = _mean_interval(e_mean, dofs, mean_var, dof_closed)
    loss, hi_loss, record_loss = _centring_losses(
        sp, dofs, dof_lag, sigma_time, mean_var[0], mean_iv["mean_u"], variance
    )
    # E[σ̂²] = σ²(1 − ℓ): the interval of the process σ is the χ² one over √(1 − ℓ), its upper
    # end with the most the record's centring may have removed
    ci = (ci[0] / math.sqrt(1.0 - loss), ci[1] / math.sqrt(1.0 - hi_loss))
    interval = {
        "dof_lag_s": dof_lag / fs,
        "closed": dof_closed,
        "widened_to_time": False,
        "centring_loss": loss,
        "centring_loss_upper": hi_loss,
        "slow_share": dofs.slow_share(_SLOW_CYCLES),
    }
    if (
        sp.method == WELCH
        and sigma_time > 0
        and abs(sigma - sigma_time) / sigma_time > _SIGMA_MISMATCH
    ):
        # Welch's per-segment centring loses what varies slower than a segment: a bias the
        # χ² interval does not hold. The interval then spans the time-domain σ's as well.
        ci_t = _sigma_ci(sigma_time, dofs.dof(fs, weights="uniform")[0])
        ci_t = (ci_t[0], ci_t[1] / math.sqrt(1.0 - hi_loss))
        ci = (min(ci[0], ci_t[0]), max(ci[1], ci_t[1]))
        dof_method += "+time-domain"
        interval["widened_to_time"] = True

    bands = {
        "drift": _band_share("drift", 0.0, mb[0], dofs, fs, centring_loss=record_loss),
        "motion": _band_share("motion", mb[0], mb[1], dofs, fs),
        "noise": _band_share("noise", mb[1], fs / 2.0, dofs, fs),
    }
    bands["drift"], drift_finding = _unresolved_drift_band(
        bands["drift"], dofs, fs, record_loss, interval["slow_share"]
    )
    user_band = None
    if user is not None:
        user_band = _band_share("band", user[0], user[1], dofs, fs)

    response = FrequencyResponse.from_spectra(sp)
    findings = [
        *spectral_findings(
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
        ),
        *mean_findings,
    ]
    if odd is not None:
        findings.append(_non_gaussian_finding(odd, dof_gauss, dof_sigma))
    if repeats is not None:
        findings.append(repeats)
    if drift_finding is not None:
        findings.append(drift_finding)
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
    return _exact_when_constant(
        Evaluation(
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
            **mean_iv,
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
        ),
        xc,
        yc,
    )


def _motion_floor(xc, fs: float, resolution_hz: float) -> float:
    """Lowest start (Hz) of an estimated motion band: ``min(2·b, f_ref)``.

    ``2·b`` (``_BAND_FLOOR_CELLS`` resolution bandwidths) keeps the DC cell and the reference's
    own drift out of the −30 dB rule, but on a short record it can pass the motion itself
    (5 min, Parzen: ``2·b`` = 0.124 Hz, above a 0.06–0.2 Hz roll program and on a 0.125 Hz
    roll peak, whose error was then filed as drift). ``f_ref`` is where the motion starts at
    the record's own resolution ``1/T``: the lowest frequency above ``_MOTION_FLOOR_RAW_CELLS/T``
    where the Hann-tapered periodogram of the linearly detrended reference is within 30 dB of
    its peak (Hann sidelobes fall below −31 dB past two cells, so a line at ``f₀`` gives
    ``f_ref ≈ f₀ − 2/T``).
    """
    n = xc.size
    floor = _BAND_FLOOR_CELLS * resolution_hz
    t = np.arange(n, dtype=float)
    t -= (n - 1) / 2.0
    xd = t * (-(_dot(t, xc) / _dot(t, t)))
    xd += xc  # least-squares line removed (xc is centred)
    del t
    # the periodic Hann taper as its 3-tap convolution in frequency:
    # X_h[k] = ½X[k] − ¼(X[k−1] + X[k+1]), X[−1] = conj X[1] (a real record)
    X = np.fft.rfft(xd)
    Xh = 0.5 * X
    Xh[1:-1] -= 0.25 * (X[:-2] + X[2:])
    Xh[0] -= 0.5 * X[1].real
    if n % 2 == 0:
        Xh[-1] -= 0.5 * X[-2].real
    else:
        Xh[-1] -= 0.25 * (X[-2] + np.conj(X[-1]))
    del X
    p = np.square(Xh.real)
    p += np.square(Xh.imag)
    # the cells k·fs/n ≥ _MOTION_FLOOR_RAW_CELLS·fs/n, by index (no array of frequencies)
    df = fs / n
    k0 = 0
    while k0 < p.size and not k0 * df >= _MOTION_FLOOR_RAW_CELLS * fs / n:
        k0 += 1
    p = p[k0:]
    if p.size < 2 or not p.max() > 0:
        return floor
    first = int(np.argmax(p >= p.max() * 10.0 ** (MOTION_BAND_LEVEL_DB / 10.0)))
    edge = max((k0 + first) * df - _MOTION_FLOOR_MARGIN_CELLS * fs / n, k0 * df)
    return float(min(floor, edge))


def _motion_band(sp, fs: float, motion_band, xc):
    """The motion band (Hz), how it was found, and the band as given (None when estimated)."""
    f_floor = _BAND_FLOOR_CELLS * sp.resolution_hz
    if motion_band is None:
        if (sp.f >= f_floor).sum() >= 2 and np.any(sp.G_xx[sp.f >= f_floor] > 0):
            mb = motion_band_from_psd(sp.f, sp.G_xx, level_db=MOTION_BAND_LEVEL_DB, f_min=f_floor)
            if mb[0] <= sp.f[sp.f >= f_floor][0]:
                # the band reaches 2·b: the motion may start below it (_motion_floor)
                f_floor = _motion_floor(xc, fs, sp.resolution_hz)
                mb = motion_band_from_psd(
                    sp.f, sp.G_xx, level_db=MOTION_BAND_LEVEL_DB, f_min=f_floor
                )
            if mb[0] <= sp.f[sp.f >= f_floor][0]:
                # the band reaches the floor: its edge is the floor, not the next ordinate up
                # (on a 5-minute Parzen grid, 1/60 Hz above it: the error of a 0.08 Hz yaw
                # line would fall below that ordinate)
                mb = (f_floor, mb[1])
            mb_source = (
                f"estimated: where the reference's {sp.method} PSD is within "
                f"{-MOTION_BAND_LEVEL_DB:g} dB of its peak, above {f_floor:.3g} Hz ("
                + (
                    f"{_BAND_FLOOR_CELLS:g} resolution bandwidths"
                    if f_floor >= _BAND_FLOOR_CELLS * sp.resolution_hz
                    else "where the reference's motion starts at the record's resolution"
                )
                + ")"
            )
            if sp.method == WELCH:
                # Hann's main lobe falls to −30 dB within ±2 bins: the level rule's band
                # is tight and the error's own leakage from the motion would count as drift
                mb = _widen_band(mb, sp.resolution_hz, fs, floor=f_floor)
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
        f_floor = _BAND_FLOOR_CELLS * sp.resolution_hz
        if mb_given[0] - _BAND_WIDEN_CELLS * sp.resolution_hz < min(mb_given[0], f_floor):
            # the widened edge would pass 2·b: where the reference's motion starts decides
            # (_motion_floor ≤ 2·b; otherwise the edge is f1 − 2.5·b whatever it returns)
            f_floor = _motion_floor(xc, fs, sp.resolution_hz)
        mb = _widen_band(mb_given, sp.resolution_hz, fs, floor=f_floor)
        mb_source = (
            "given"
            if mb == mb_given
            else (
                f"given {mb_given[0]:.4g}–{mb_given[1]:.4g} Hz, widened by "
                f"{_BAND_WIDEN_CELLS:g} resolution bandwidths for the estimate's leakage"
            )
        )
    return mb, mb_source, mb_given


#: The mean's long-run variance is summed to this many times the window of ν (Parzen), or
#: to the first lag past ``_MEAN_TAU_C`` times the error's integrated correlation time τ₁.
_MEAN_WINDOW = 2
_MEAN_TAU_C = 40.0
#: A drift the record does not resolve: the mean's standard uncertainty is multiplied by this.
_MEAN_WIDEN = 2.0


def _mean_variance(dofs, dof_lag):
    """``(Var(ē), ν_μ)``: the long-run variance of the error over N (see :func:`_mean_interval`)."""
    m = max(_MEAN_WINDOW * max(dof_lag, 1), dofs.mean_window(_MEAN_TAU_C))
    return dofs.mean_variance(m)


def _centring_losses(sp, dofs, dof_lag, sigma_time, var_mean, mean_u, variance):
    """``(ℓ, ℓ⁺, (ℓ_rec, ℓ_rec⁺))``: the share of the variance the estimator's centring
    removes, its most, and the record's own pair (the bands' periodogram is the whole
    record's).

    Blackman–Tukey: ``ℓ`` from the mean's long-run variance, ``ℓ⁺`` from its stated
    (widened, for a drift the record does not resolve) ``u_μ²``. Welch: ``ℓ`` the segments'
    centring (:meth:`_DofEngine.segment_centring_loss`, 4 % of a 2-minute broad-band record's
    variance) and ``ℓ⁺`` that plus the widening. Each is at most ``_MAX_CENTRING_LOSS``; all 0
    for a record without variance.
    """
    if not variance > 0:
        return 0.0, 0.0, (0.0, 0.0)
    rec = _record_centring_loss(sigma_time, var_mean)
    # the upper end: the mean's stated variance, at least _MEAN_WIDEN² times the estimate (a
    # Parzen sum to the window is a lower bound for a drift near the window's length: it
    # costs nothing where Var(ē) is small beside σ², and holds a 120 s drift on 15 minutes)
    var_hi = max(mean_u * mean_u if math.isfinite(mean_u) else 0.0, _MEAN_WIDEN**2 * var_mean)
    rec_hi = _record_centring_loss(sigma_time, var_hi)
    lo, hi = rec, max(rec, rec_hi)
    if sp.method == WELCH and sp.nperseg:
        lo = dofs.segment_centring_loss(sp.nperseg, dof_lag)
        hi = lo + (hi - rec)
    cap = _MAX_CENTRING_LOSS
    return min(lo, cap), min(hi, cap), (min(rec, cap), min(max(rec, rec_hi), cap))


def _record_centring_loss(sigma_time, var_mean):
    """``ℓ = Var(ē)/σ²``: the share of the variance the record's own centring removes.

    ``E[s²] = σ² − Var(ē)`` for the centred record's ``s² = R̂_ε(0)``, so
    ``ℓ = Var(ē)/(s² + Var(ē))`` with ``Var(ē) = u_μ²`` the mean's stated variance
    (:func:`_mean_interval`, widened where the record does not resolve its drift): one
    estimate of what a drift slower than the record hides, for the mean's interval and σ's.
    A 120 s drift holding 30 % of the variance of a 5-minute record removes 15 % of it (σ̂ 8 %
    low); Parzen's window to ν's lag saw a quarter of that.
    """
    s2 = sigma_time * sigma_time
    if not (var_mean > 0 and math.isfinite(var_mean) and s2 > 0):
        return 0.0
    return float(var_mean / (s2 + var_mean))


def _mean_interval(e_mean, dofs, mean_var, closed):
    """``({mean_u, mean_dof, mean_ci95}, findings)``: the mean error's interval.

    ``u_μ² = Var(ē)`` from the error's long-run variance (its spectral density at 0 Hz),
    ``R̂_ε`` summed with a Parzen window to ``_MEAN_WINDOW`` times the automatic window of ν
    or, when longer, to Sokal's window on the mean's own correlation time ``τ₁ = Σρ``
    (``m ≥ _MEAN_TAU_C·τ₁``, :meth:`_DofEngine.mean_window`; ν's window follows ``Σρ²`` and
    closes before a drift of a modest share has decayed: the Parzen window's bias at 0 Hz
    then left a 15 s drift's 95 % interval covering 93 % at 15 min), with
    ``ν_μ = N/(0.539·m)`` (:meth:`_DofEngine.mean_variance`); the interval is
    ``ē ± t_{0.975,ν_μ}·u_μ``. When more
    than ``_SLOW_SHARE`` of the variance is at periods longer than half the record, or ν's
    window does not close, the record cannot resolve the drift that moves its mean: ``u_μ``
    is widened by ``_MEAN_WIDEN`` and the ``mean_interval_widened`` finding says so.
    """
    var, nu = mean_var
    if not (var > 0 and math.isfinite(var)):  # a constant error: no interval to state
        return {"mean_u": math.nan, "mean_dof": math.nan, "mean_ci95": (math.nan, math.nan)}, ()
    u = math.sqrt(var)
    slow = dofs.slow_share(_SLOW_CYCLES)
    findings = []
    if slow >= _SLOW_SHARE or not closed:
        u *= _MEAN_WIDEN
        findings.append(
            {
                "code": "mean_interval_widened",
                "text": (
                    f"{100.0 * slow:.0f} % of the error variance is at periods longer than half "
                    f"the record: the record does not resolve the drift that moves its mean, so "
                    f"the mean's uncertainty is widened {_MEAN_WIDEN:g}× (u = {u:.3g}°); a longer "
                    f"record states it better."
                ),
                "slow_share_pct": 100.0 * slow,
                "mean_u_deg": u,
                "factor": _MEAN_WIDEN,
            }
        )
    t = t_ppf(0.975, max(nu, 0.5))
    iv = {"mean_u": u, "mean_dof": float(nu), "mean_ci95": (e_mean - t * u, e_mean + t * u)}
    return iv, tuple(findings)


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


def check_options(n: int, fs: float, options: AnalysisOptions) -> None:
    """Refuse, before any analysis, the options that a record of `n` samples at `fs` cannot take.

    What does not need the record was refused when `options` was made
    (:meth:`AnalysisOptions.from_params <analysis.options.AnalysisOptions.from_params>`: types,
    ranges, the band's order, contradicting options). What :func:`evaluate` would refuse (or
    overflow on) later with this record is refused here with an
    :class:`~analysis.errors.OptionError` naming the option and a code: a maximum lag or
    resolution whose product with `fs` overflows, such as 1e308 s (``not_finite``), a
    Blackman–Tukey maximum lag longer than a fifth of the record (``max_lag_too_long``; the
    same rule as :func:`evaluate`), a band whose upper edge exceeds the Nyquist frequency fs/2
    (``band_above_nyquist``), a resolution the record cannot give (``record_too_short``).

    Parameters
    ----------
    n : int
        Samples of the record (of the aligned pair).
    fs : float
        Sample rate, Hz.
    options : AnalysisOptions
        The analysis options (s, Hz, samples).
    """
    fs = float(fs)
    for name in ("max_lag_s", "resolution_hz"):
        value = getattr(options, name)
        if value is not None and not math.isfinite(float(value) * fs):
            v = float(value)
            raise OptionError(
                name,
                f"{name} = {v!r} is not a finite number",
                code="not_finite",
                params={"value": v},
            )
    if options.band is not None:
        f1, f2 = options.band
        if f2 > fs / 2.0 + 1e-12:
            raise OptionError(
                "band",
                f"band [{f1:g}, {f2:g}] Hz reaches above the Nyquist frequency "
                f"{fs / 2:g} Hz of a record sampled at {fs:g} Hz",
                code="band_above_nyquist",
                params={"value": [f1, f2], "limit": fs / 2.0, "fs_hz": fs},
            )
    max_lag_s, nperseg = options.max_lag_s, options.nperseg
    try:
        if options.method == BLACKMAN_TUKEY:
            win = options.window or LAG_WINDOW_NAMES[0]
            _bt_lag(n, fs, LAG_WINDOWS[win], win, max_lag_s, options.resolution_hz)
        elif options.method == WELCH:
            _welch_segment(n, fs, nperseg, options.resolution_hz)
    except RecordTooShortError as exc:
        option = (
            "max_lag_s"
            if max_lag_s is not None
            else ("nperseg" if nperseg is not None else "resolution_hz")
        )
        code = "max_lag_too_long" if option == "max_lag_s" else "record_too_short"
        raise OptionError(
            option,
            str(exc),
            code=code,
            params={
                "value": max_lag_s if option == "max_lag_s" else None,
                "limit": _BT_MAX_LAG_FRACTION * n / fs,
                "duration_s": n / fs,
            },
        ) from exc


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


def _widen_band(band, resolution_hz, fs, *, floor):
    """A given motion band widened by ``_BAND_WIDEN_CELLS`` resolution bandwidths each side.

    The lag (or segment) window spreads each line over about ±2 b; a band given exactly at the
    program's edges would file that leakage under drift and noise. The lower edge is not
    moved below `floor` (Hz, :func:`_motion_floor`: so the drift band keeps the cells the
    estimate resolves) and never above the band's own lower edge.
    """
    f1, f2 = band
    d = _BAND_WIDEN_CELLS * resolution_hz
    lo = max(f1 - d, min(f1, floor))
    hi = min(f2 + d, fs / 2.0)
    return (float(lo), float(hi))


def _band_share(name, f1, f2, dofs, fs, *, centring_loss=(0.0, 0.0), dof=None):
    """A band's variance from the error's periodogram, with its ν and χ² interval.

    ``v = Σ_{f1 ≤ f_j < f2} w_j |E_j|² / (N·L)`` over the zero-padded (length ``L``) FFT of the
    centred error (``w_j`` = 2, 1 at DC and fs/2): the bands add up to the time-domain
    variance (for Blackman–Tukey, the area under ``G``) and leak only by the record's own
    Fejér kernel (width 1/T), not by the lag or segment window (width ``b``): on a 5-minute
    record ``b`` = 0.06 Hz would spread a 0.1 Hz error over a drift band that ends at
    0.055 Hz, and Welch's per-segment centring would lose the drift. ν is Bartlett's formula
    for exactly this estimate (``_DofEngine.dof`` on the same band-limited error).

    The record's centring removes ``Var(ē) = ℓ·σ²`` from the band holding 0 Hz (the drift
    band; `centring_loss` = ``(ℓ, ℓ⁺)`` as σ's interval takes them): its interval is that of
    ``v + ℓ·V/(1 − ℓ)`` (``V`` the whole variance) at the lower end and of ``ℓ⁺`` at the
    upper, as σ's is divided by ``√(1 − ℓ)`` and ``√(1 − ℓ⁺)``.
    `dof`, when given, replaces Bartlett's ν (:func:`_unresolved_drift_band`).
    """
    total, v = _periodogram_band(dofs, fs, f1, f2)
    if dof is None:
        dof = dofs.dof(fs, f1, f2)[0] if f2 > f1 else float("nan")
    s = math.sqrt(max(v, 0.0))
    ci = _sigma_ci(s, dof)
    lo_loss, hi_loss = centring_loss
    if hi_loss > 0 and v > 0:
        k_lo, k_hi = (math.sqrt(1.0 + c / (1.0 - c) * total / v) for c in (lo_loss, hi_loss))
        ci = (ci[0] * k_lo, ci[1] * k_hi)
    return BandShare(
        name=name,
        f1=float(f1),
        f2=float(f2),
        variance=v,
        sigma=s,
        fraction=v / total if total > 0 else float("nan"),
        dof=dof,
        ci95=ci,
    )


#: ν of the drift band when the record does not resolve the drift: one Fourier cell.
_UNRESOLVED_DRIFT_DOF = 2.0
#: ... when this share of the drift band's variance is at periods longer than half the record.
_UNRESOLVED_DRIFT_SHARE = 0.3


def _unresolved_drift_band(band, dofs, fs, loss, slow):
    """The drift band with ν = 2 when the record holds about one cycle of the drift.

    When ``_SLOW_SHARE`` of the error variance or more is at periods longer than half the
    record (`slow`, the test of ``mean_interval_widened``) and that is at least
    ``_UNRESOLVED_DRIFT_SHARE`` of the drift band's variance, the band sits mostly in the
    record's first Fourier cell (periods between T/2 and T): one χ²₂ cell, whatever the
    band-limited correlation function of the centred record says (its ρ̂ runs low at long
    lags and made ν 8–9 where the band's variance over records varied as ν ≈ 5 does, for a
    120 s drift on 5-minute records: 69 % coverage). The band's interval is then the χ²₂
    one (its centring factor kept), with the ``drift_band_unresolved`` finding. A drift the
    record resolves (a compass's 20 s drift on 5 minutes) keeps its ν. What it cannot hold:
    a record whose drift stayed nearly constant over it looks like an offset without a drift
    (the drift went into the mean error) — no record tells the two apart.
    """
    if not (band.variance > 0 and math.isfinite(band.dof) and band.fraction > 0):
        return band, None
    in_band = slow / band.fraction
    if not (
        slow >= _SLOW_SHARE
        and in_band >= _UNRESOLVED_DRIFT_SHARE
        and band.dof > _UNRESOLVED_DRIFT_DOF
    ):
        return band, None
    wide = _band_share(
        band.name, band.f1, band.f2, dofs, fs, centring_loss=loss, dof=_UNRESOLVED_DRIFT_DOF
    )
    text = (
        f"{100.0 * slow:.0f} % of the error variance ({100.0 * min(in_band, 1.0):.0f} % of the "
        f"drift band's) is at periods longer than half the record: the record holds about one "
        f"cycle of the drift, so the drift band's 95 % interval counts one Fourier cell "
        f"(ν = {_UNRESOLVED_DRIFT_DOF:g}; {band.dof:.3g} from its correlation function): "
        f"{wide.ci95[0]:.3g}–{wide.ci95[1]:.3g}°. A drift that stayed nearly constant over the "
        "record is in the mean error instead; a longer record states the drift better."
    )
    return wide, {
        "code": "drift_band_unresolved",
        "text": text,
        "slow_share_pct": 100.0 * slow,
        "band_slow_pct": 100.0 * min(in_band, 1.0),
        "dof_correlation": float(band.dof),
        "dof_used": _UNRESOLVED_DRIFT_DOF,
        "ci_lo_deg": float(wide.ci95[0]),
        "ci_hi_deg": float(wide.ci95[1]),
    }


def _periodogram_band(dofs, fs, f1, f2):
    """``(total, band)`` variance (deg²) of the error's periodogram, the band ``[f1, f2)``
    (``f2`` at fs/2 closed).

    On the ν grid ``L`` (:class:`analysis._engine._ErrorSpectrum`): the one-sided sum
    ``|E_0|² + 2Σ_{0<j<L/2}|E_j|² + |E_{L/2}|²`` over ``N·L``; the total by Parseval, a band
    as the difference of two sums from 0 Hz, each from the low bins the bands already take.
    """
    err = dofs.err
    L, n = err.nfft, err.n
    e0, e_ny = err.edge_power()
    whole = e0 + 2.0 * err.total_power() - e_ny

    def below(f: float) -> float:
        """The one-sided sum over the bins with ``fc_j = (j/L)·fs < f``."""
        k = dofs._first_bin(f, fs)
        if k >= err.size:
            return whole
        p = err.power_low(k)
        return 2.0 * float(np.sum(p)) - (e0 if k > 0 else 0.0)

    upper = whole if f2 >= fs / 2.0 else below(f2)
    lower = below(f1) if f1 > 0 else 0.0
    scale = 1.0 / (n * L)
    return whole * scale, (upper - lower) * scale


def _sigma_time(ec) -> tuple[float, np.ndarray]:
    """``(np.std(ε), ε²)``: the time-domain σ from Σε² and Σε (the record is centred: Σε is
    rounding), with ε² kept for the non-Gaussian check (no working array of its own)."""
    n = ec.size
    e2 = ec * ec
    e_sum = float(np.sum(ec)) / n
    return math.sqrt(max(float(np.sum(e2)) / n - e_sum * e_sum, 0.0)), e2


def _fourth_moment_dof(ec, dofs, dof_sigma: float, closed: bool, odd) -> tuple[float, str]:
    """ν and its method's name: Bartlett's for a Gaussian error; for an error shown not to be
    Gaussian (`odd`), ``min(ν_Bartlett, ν_4)`` (:func:`analysis.nongauss.dof_fourth_moment`);
    for an error with lighter tails than a Gaussian's (:func:`_light_tails`), ``ν_4``."""
    dof_method = "correlation" if closed else "correlation-unclosed"
    if odd is None:
        if closed and _light_tails(ec, dof_sigma):
            # lighter tails than a Gaussian's (a quantised or sine-like error): Bartlett's ν
            # is conservative (a device rounded to its resolution: 98–99 % intervals)
            a0, wacf = dofs.weights["estimator"]
            dof_4 = dof_fourth_moment(ec, wacf.full(), a0)
            if math.isfinite(dof_4) and dof_4 > 0:
                return dof_4, dof_method + "+fourth-moment"
        return dof_sigma, dof_method
    a0, wacf = dofs.weights["estimator"]
    dof_4 = dof_fourth_moment(ec, wacf.full(), a0)
    if math.isfinite(dof_4) and dof_4 < dof_sigma:
        return dof_4, dof_method + "+fourth-moment"
    return dof_sigma, dof_method


def _motion_repeats(
    xc, ec, fs: float, weights, dof: float, closed: bool, light: bool, odd
) -> tuple[float | None, dict | None]:
    """The ν that counts the motion's repeats (None: ν stays) and the ``motion_repeats``
    finding (None when the repeats do not stand out).

    When the reference repeats within the record (:func:`analysis.nongauss.motion_period`)
    an error that follows the motion nonlinearly repeats with it, and ``Var(σ̂²)`` gains
    the squared error's autocovariance at the repeat lags
    (:func:`analysis.nongauss.motion_repeats`, on the error less its linear fit on the
    motion, :func:`analysis.nongauss.nonlinear_part`): ``ν = 2R̂(0)²/(V₄ + V_rep)`` with
    ``V₄`` the fourth-moment sum over the lags around 0 (the error that repeats is not
    Gaussian) and ``V_rep`` one standard error over its estimate, never above ν as it was.
    Looked for only when the error is not Gaussian (`light`: lighter tails, as a quantised
    error's; or `odd`) — an error that follows the
    motion through a nonlinearity is not, a Gaussian one costs nothing — and ν's window
    closed (else it spans half the record already). Taken with the finding when ``V_rep``
    stands out of the noise (3 standard errors), without it for light tails (a short record
    may not resolve a quantised error's repeats from the noise).
    """
    if not closed or not (light or odd is not None):
        return None, None
    period = motion_period(xc)
    if period is None:
        return None, None
    n = ec.size
    r0 = float(np.dot(ec, ec)) / n
    rep = motion_repeats(nonlinear_part(ec, xc), period, weights)
    if rep is None or not r0 > 0 or not (rep.significant or light):
        return None, None
    # the repeat sum is one record's estimate: one standard error over it, so that the
    # noise of the estimate does not narrow the interval where the repeats are weak
    total = rep.central + max(rep.variance, 0.0) + rep.null_se
    if not rep.central > 0:
        return None, None
    dof_used = min(2.0 * r0 * r0 / total, dof)
    if not rep.significant:
        return dof_used, None
    share = max(1.0 - dof_used / dof, 0.0)
    return dof_used, {
        "code": "motion_repeats",
        "text": (
            f"The reference repeats every {period / fs:.4g} s ({rep.repeats:.3g} times in the "
            f"record): an error that follows the motion (the device's quantisation, a "
            f"nonlinearity) repeats with it, so the record holds fewer independent states of "
            f"it than samples. The interval of σ takes ν = {dof_used:.4g} from the squared "
            f"error's correlation at the repeat lags ({dof:.4g} without them; "
            f"{100.0 * share:.0f} % of the variance of σ̂² is there). A program as long as "
            "the record avoids it."
        ),
        "period_samples": int(period),
        "period_s": float(period / fs),
        "repeats": float(rep.repeats),
        "dof_before": float(dof),
        "dof_used": float(dof_used),
        "repeat_share_pct": 100.0 * share,
    }


#: An excess kurtosis this many Gaussian standard errors below 0 takes ν from the fourth moment.
_LIGHT_TAILS_SE = 3.0


def _light_tails(ec, dof: float) -> bool:
    """Whether the error's excess kurtosis is ``_LIGHT_TAILS_SE`` standard errors below 0.

    ``m₄/m₂² − 3`` against ``√(24/ν)``, its standard error for a Gaussian error of Bartlett's
    ν; a uniform (quantisation) error has −1.2, a sine −1.5. Bartlett's formula then
    overstates ``Var(σ̂²)`` (``C₂(0) = 2R(0)²·(1 + κ/2)``) and ν from the squared error's own
    autocovariance (:func:`analysis.nongauss.dof_fourth_moment`) replaces it.
    """
    if not (dof > 0 and math.isfinite(dof)):
        return False
    e2 = np.square(ec)
    m2 = float(np.mean(e2))
    if not m2 > 0:
        return False
    kurt = float(np.dot(e2, e2)) / e2.size / (m2 * m2) - 3.0
    return kurt < -_LIGHT_TAILS_SE * math.sqrt(24.0 / dof)


def _non_gaussian_finding(odd, dof_gauss: float, dof_used: float) -> dict:
    """The ``non_gaussian`` finding: what was found and the ν the interval used."""
    parts = []
    if "clipping" in odd.reasons:
        parts.append(f"{odd.n_clipped} samples held at the device's extreme (clipping)")
    if "spikes" in odd.reasons:
        times = ", ".join(f"{t:.4g}" for t in odd.spike_times_s)
        parts.append(
            f"{odd.n_spikes} spikes beyond 6 robust σ (up to {odd.max_z:.3g} σ; at {times}"
            + (", …" if odd.n_spikes > len(odd.spike_times_s) else "")
            + " s)"
        )
    if "kurtosis" in odd.reasons:
        parts.append(
            f"excess kurtosis {odd.excess_kurtosis:.3g} (± {odd.kurtosis_se:.2g} for a "
            "Gaussian error)"
        )
    text = (
        "The error is not Gaussian: "
        + "; ".join(parts)
        + f". The interval of σ takes ν from the error's fourth moment ({dof_used:.4g}; "
        f"{dof_gauss:.4g} if it were Gaussian)."
    )
    return {
        "code": "non_gaussian",
        "text": text,
        **odd.to_dict(),
        "dof_gaussian": float(dof_gauss),
        "dof_used": float(dof_used),
    }


def _finite_tree(obj):
    """`obj` with every non-finite float (NaN, ±inf) replaced by None: JSON never holds NaN."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite_tree(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite_tree(v) for v in obj]
    return obj


# Below this σ² (relative to the variance of the signals) the error's variance is rounding:
# G_ε = G_yy + G_xx − 2 Re G_xy cancels to ~ε_machine · (D_x + D_y).
_ROUNDING_VARIANCE = 64.0 * np.finfo(float).eps


def _exact_when_constant(ev: Evaluation, xc: np.ndarray, yc: np.ndarray) -> Evaluation:
    """The degenerate records stated, never a crash or a band split of rounding noise.

    - An error constant within rounding (``y = x + c``): σ = 0 exactly, the interval
      [0, 0], every band 0, and the one finding ``error_constant``.
    - A device whose output does not change while the reference moves: the finding
      ``device_constant`` ahead of the others (σ is then the motion itself).
    """
    # var(v) ≤ Σv²/N: a bound on the floor from one dot product each decides every record
    # whose error is not rounding; only the others take the variances themselves
    bound = _ROUNDING_VARIANCE * (_dot(xc, xc) + _dot(yc, yc)) / xc.size
    if max(ev.sigma**2, ev.sigma_time**2) > bound * (1.0 + 1e-9):
        floor = -1.0
    else:
        floor = _ROUNDING_VARIANCE * (float(np.var(xc)) + float(np.var(yc)))
    if ev.sigma**2 <= floor and ev.sigma_time**2 <= floor:
        zero = {
            k: dataclasses.replace(b, variance=0.0, sigma=0.0, fraction=0.0, ci95=(0.0, 0.0))
            for k, b in ev.bands.items()
        }
        text = (
            f"The error is constant ({ev.mean:.6g}° at every sample): the device equals the "
            "reference plus an offset. σ = 0 exactly; its interval is [0, 0] and no band "
            "split applies."
        )
        finding = {
            "code": "error_constant",
            "text": text,
            "mean_deg": float(ev.mean),
            "rounding_floor_deg": math.sqrt(floor),
        }
        return dataclasses.replace(
            ev,
            sigma=0.0,
            sigma_time=0.0,
            rms=abs(ev.mean),
            sigma_ci95=(0.0, 0.0),
            mean_u=0.0,
            mean_ci95=(float(ev.mean), float(ev.mean)),
            psd=np.zeros_like(ev.psd),
            cumulative=np.zeros_like(ev.cumulative),
            r_e=np.zeros_like(ev.r_e),
            bands=zero,
            band=None if ev.band is None else zero.get("motion", ev.band),
            findings=(text,),
            finding_details=(finding,),
        )
    if yc[0] == yc[-1] and np.ptp(yc) == 0 and np.ptp(xc) > 0:
        text = (
            "The device output does not change over the whole record while the reference "
            "moves: σ is the motion itself. Check the device's connection and the column "
            "or sentence chosen."
        )
        finding = {"code": "device_constant", "text": text}
        return dataclasses.replace(
            ev,
            findings=(text, *ev.findings),
            finding_details=(finding, *ev.finding_details),
        )
    return ev


def _replace(ev, **changes):
    return dataclasses.replace(ev, **changes)
