"""Sea-state profiles: the one-sided PSD of a motion angle that a bench program reproduces.

A profile is the target of the spectral method's bench test (Gryazin & Belova 2025, section on
the bench program): the one-sided power spectral density ``G(f)`` of the roll, pitch or yaw
angle, in deg²/Hz against Hz, over a frequency band. The variance of the motion is the area
``D = ∫ G df`` over the band, as in the paper's formula (1) written in hertz.

Profiles are built three ways:

- from a sea-trial record of a reference instrument (:func:`profile_from_record`): Welch's
  estimate, then a smoothing that keeps the variance (the paper leaves the smoothing open and
  asks to keep the area and show both curves);
- from a parametric sea state (:func:`profile_parametric`): a JONSWAP or Pierson–Moskowitz wave
  spectrum turned into a wave-slope spectrum and passed through a one-degree-of-freedom
  response of the hull;
- from a table of ``(f, G)`` (:func:`profile_from_table`, :func:`read_profile_csv`).

Wave-buoy spectra (elevation, m²/Hz) are read by :func:`read_wave_spectrum`, and
:func:`wave_metrics` gives their spectral moments, Hm0, Tp, Te, T0 and Tm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypedDict

import numpy as np
from scipy import signal

from .errors import AnalysisError, RecordTooShortError
from .estimators import WELCH

__all__ = [
    "AXES",
    "G_STANDARD",
    "SeaStateProfile",
    "WaveSpectrum",
    "paper_vessel_profile",
    "profile_from_record",
    "profile_from_table",
    "profile_parametric",
    "read_profile_csv",
    "read_wave_spectrum",
    "roll_rao",
    "spectral_moments",
    "wave_metrics",
    "wave_spectrum",
]

AXES = ("roll", "pitch", "yaw")
G_STANDARD = 9.80665  # m/s², standard gravity (deep-water dispersion ω² = g k)


# --------------------------------------------------------------------------------------------
# The profile
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SeaStateProfile:
    """One-sided PSD of a motion angle over a band, deg²/Hz against Hz.

    Parameters
    ----------
    name : str
        Human-readable name ("Hakusan roll, record", "JONSWAP Hs 1.5 m Tp 6 s roll").
    axis : {"roll", "pitch", "yaw"}
        The bench axis the profile is for.
    f : array_like
        Frequencies, Hz, strictly increasing, finite, at least two.
    G : array_like
        One-sided PSD of the angle at `f`, deg²/Hz, finite and non-negative.
    band : (float, float)
        ``(f_lo, f_hi)``, Hz, inside ``[f[0], f[-1]]``: the band the motion occupies. Outside
        it the profile is zero.
    source : str
        How the profile was made: ``"record"``, ``"parametric"``, ``"table"``, ``"dict"``.
    meta : dict
        JSON-safe details of how it was made (parameters, raw curve, variances).

    Notes
    -----
    The profile is the piecewise-linear interpolant of ``(f, G)`` restricted to `band`
    (:meth:`density`). Its variance is the exact area of that interpolant over the band,
    ``D = ∫_{f_lo}^{f_hi} G(f) df`` (Gryazin & Belova 2025, formula (1) in hertz: the variance is
    the area under the one-sided PSD), and its spectral moments are
    ``m_n = ∫ f^n G(f) df`` over the band, evaluated by the trapezoidal rule on the grid.
    """

    name: str
    axis: str
    f: np.ndarray
    G: np.ndarray
    band: tuple[float, float]
    source: str = "table"
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        f = np.array(self.f, dtype=float).ravel()
        G = np.array(self.G, dtype=float).ravel()
        if self.axis not in AXES:
            raise AnalysisError(f"profile axis {self.axis!r} is not one of {AXES}")
        if f.size < 2 or f.size != G.size:
            raise AnalysisError(
                f"profile needs f and G of the same length >= 2, got {f.size} and {G.size}"
            )
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(G))):
            raise AnalysisError("profile f and G must be finite")
        if np.any(np.diff(f) <= 0):
            k = int(np.argmax(np.diff(f) <= 0))
            raise AnalysisError(
                f"profile frequencies must be strictly increasing: f[{k}]={f[k]:g} Hz, "
                f"f[{k + 1}]={f[k + 1]:g} Hz"
            )
        if f[0] < 0:
            raise AnalysisError(f"profile frequencies must be >= 0 Hz, got {f[0]:g}")
        if np.any(G < 0):
            k = int(np.argmax(G < 0))
            raise AnalysisError(f"profile PSD must be >= 0, got G={G[k]:g} at {f[k]:g} Hz")
        lo, hi = (float(v) for v in self.band)
        if not (f[0] - 1e-12 <= lo < hi <= f[-1] + 1e-12):
            raise AnalysisError(
                f"profile band ({lo:g}, {hi:g}) Hz must lie inside the grid "
                f"[{f[0]:g}, {f[-1]:g}] Hz with f_lo < f_hi"
            )
        f.setflags(write=False)
        G.setflags(write=False)
        object.__setattr__(self, "f", f)
        object.__setattr__(self, "G", G)
        object.__setattr__(self, "band", (lo, hi))
        object.__setattr__(self, "meta", _jsonable(dict(self.meta)))

    # -- integrals ------------------------------------------------------------------------
    def _band_grid(self) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = self.band
        inside = (self.f > lo) & (self.f < hi)
        fb = np.concatenate(([lo], self.f[inside], [hi]))
        return fb, np.interp(fb, self.f, self.G)

    @property
    def variance(self) -> float:
        """Variance of the angle, deg²: ``∫ G df`` over the band (exact for the interpolant)."""
        fb, gb = self._band_grid()
        return float(np.trapezoid(gb, fb))

    @property
    def sigma(self) -> float:
        """Standard deviation of the angle, deg: ``√variance``."""
        return math.sqrt(self.variance)

    @property
    def peak_hz(self) -> float:
        """Frequency of the largest value of G inside the band, Hz."""
        fb, gb = self._band_grid()
        return float(fb[int(np.argmax(gb))])

    def moment(self, n: float) -> float:
        """Spectral moment ``m_n = ∫ f^n G(f) df`` over the band, deg²·Hz^n (trapezoid).

        Negative orders need a band that starts above 0 Hz.
        """
        fb, gb = self._band_grid()
        if n < 0 and fb[0] <= 0:
            raise AnalysisError(f"moment of order {n} needs a band above 0 Hz")
        return float(np.trapezoid(fb**n * gb, fb))

    @property
    def moments(self) -> dict[str, float]:
        """Spectral moments m_-1 … m_4 (keys ``"-1"`` … ``"4"``); m_-1 only if f_lo > 0."""
        orders = (-1, 0, 1, 2, 3, 4) if self.band[0] > 0 else (0, 1, 2, 3, 4)
        return {str(n): self.moment(n) for n in orders}

    @property
    def mean_period_s(self) -> float:
        """Zero-crossing period of the angle ``T0 = √(m0/m2)``, s."""
        return math.sqrt(self.moment(0) / self.moment(2))

    def density(self, f) -> np.ndarray:
        """G at arbitrary frequencies, deg²/Hz: linear interpolation, zero outside the band."""
        f = np.asarray(f, dtype=float)
        lo, hi = self.band
        out = np.interp(f, self.f, self.G)
        return np.where((f >= lo) & (f <= hi), out, 0.0)

    def band_variance(self, f_lo: float, f_hi: float) -> float:
        """Exact area of the interpolant over ``[f_lo, f_hi] ∩ band``, deg²."""
        lo, hi = max(f_lo, self.band[0]), min(f_hi, self.band[1])
        if hi <= lo:
            return 0.0
        inside = (self.f > lo) & (self.f < hi)
        fb = np.concatenate(([lo], self.f[inside], [hi]))
        return float(np.trapezoid(np.interp(fb, self.f, self.G), fb))

    # -- transforms -----------------------------------------------------------------------
    def resample(self, f, *, keep_variance: bool = False) -> SeaStateProfile:
        """The profile on another frequency grid.

        Parameters
        ----------
        f : array_like
            New grid, Hz, strictly increasing. The band becomes the intersection of the old
            band with ``[f[0], f[-1]]``.
        keep_variance : bool
            Rescale G so that the variance over the new band equals the old profile's
            variance over that band (the linear interpolation onto a coarse grid otherwise
            changes the area a little).
        """
        f = np.asarray(f, dtype=float)
        lo, hi = max(self.band[0], float(f[0])), min(self.band[1], float(f[-1]))
        if hi <= lo:
            raise AnalysisError(
                f"resample grid [{f[0]:g}, {f[-1]:g}] Hz misses the band "
                f"({self.band[0]:g}, {self.band[1]:g}) Hz"
            )
        G = self.density(f)
        out = SeaStateProfile(self.name, self.axis, f, G, (lo, hi), self.source, dict(self.meta))
        if keep_variance and out.variance > 0:
            G = G * (self.band_variance(lo, hi) / out.variance)
            out = SeaStateProfile(
                self.name, self.axis, f, G, (lo, hi), self.source, dict(self.meta)
            )
        return out

    def scaled(self, factor: float) -> SeaStateProfile:
        """The same shape with G multiplied by `factor` (variance × factor)."""
        return SeaStateProfile(
            self.name,
            self.axis,
            self.f,
            self.G * float(factor),
            self.band,
            self.source,
            dict(self.meta, scaled_by=float(factor)),
        )

    # -- (de)serialisation ----------------------------------------------------------------
    def to_dict(self) -> dict:
        """JSON-safe dict: the fields plus the derived variance, sigma, peak and moments."""
        return {
            "name": self.name,
            "axis": self.axis,
            "f": self.f.tolist(),
            "G": self.G.tolist(),
            "band": [self.band[0], self.band[1]],
            "source": self.source,
            "meta": _jsonable(self.meta),
            "unit": "deg^2/Hz",
            "variance_deg2": self.variance,
            "sigma_deg": self.sigma,
            "peak_hz": self.peak_hz,
            "moments": self.moments,
        }

    @classmethod
    def from_dict(cls, d: dict) -> SeaStateProfile:
        """Inverse of :meth:`to_dict` (derived keys are ignored and recomputed)."""
        try:
            return cls(
                name=str(d["name"]),
                axis=str(d["axis"]),
                f=d["f"],
                G=d["G"],
                band=tuple(d["band"]),
                source=str(d.get("source", "dict")),
                meta=dict(d.get("meta") or {}),
            )
        except KeyError as exc:
            raise AnalysisError(f"profile dict lacks the key {exc.args[0]!r}") from None


# --------------------------------------------------------------------------------------------
# From a record
# --------------------------------------------------------------------------------------------
def profile_from_record(
    x,
    fs: float,
    *,
    axis: str,
    band: tuple[float, float] | None = None,
    nperseg: int | None = None,
    smoothing: str = "log",
    smoothing_width: float | None = None,
    detrend: str = "constant",
    scale: float = 1.0,
    name: str | None = None,
) -> SeaStateProfile:
    """Profile from a sea-trial record of the angle: Welch's PSD, smoothed keeping the variance.

    Parameters
    ----------
    x : array_like
        The angle, deg (or any unit times `scale`), sampled uniformly.
    fs : float
        Sampling rate, Hz.
    axis : {"roll", "pitch", "yaw"}
    band : (float, float), optional
        Band of the profile, Hz. Default: from the first non-zero Welch frequency ``fs/nperseg``
        to the Nyquist frequency ``fs/2``.
    nperseg : int, optional
        Welch segment length, samples. Default: the power of two nearest ``N/4`` (6 to 9
        half-overlapping segments); 256 for N = 1000.
    smoothing : {"log", "fixed", "none"}
        ``"log"``: moving average over a constant relative width, `smoothing_width` octaves
        (default 1/3), so the smoothing is light near the low-frequency peak and stronger in
        the noisy high-frequency tail. ``"fixed"``: moving average over a constant width,
        `smoothing_width` Hz (default 5 Welch bins). ``"none"``: Welch's curve as is.
    detrend : str
        Passed to :func:`scipy.signal.welch` (``"constant"`` or ``"linear"``).
    scale : float
        Multiplier that turns `x` into degrees (G scales with ``scale²``).
    name : str, optional

    Returns
    -------
    SeaStateProfile
        ``G`` is the smoothed curve renormalised so that its area over the band equals the
        raw Welch area. ``meta`` holds both curves and their variances: ``raw_G``
        (deg²/Hz on the same `f`), ``raw_variance`` (deg²), ``smoothed_variance_before``
        (deg², the smoothed area before renormalisation), ``renormalisation`` (the factor),
        ``variance`` (deg², = raw_variance), ``record_variance`` (deg², the time-domain
        variance of the detrended record), and the Welch parameters (``nperseg``,
        ``resolution_hz``, ``n_segments``, ``dof``).

    Notes
    -----
    Welch's estimate with a Hann window, 50 % overlap, density scaling, one-sided
    (:func:`scipy.signal.welch`). Its equivalent degrees of freedom (``meta["dof"]``) are
    ``ν = 2K / (1 + 2·0.167²)`` for K segments: the overlap correction of Welch (1967), 0.167
    being the correlation of adjacent half-overlapping Hann segments for white noise. The
    smoothing is a moving average of G over a window of bins; the variance is then restored,
    ``G_s ← G_s · ∫G_raw df / ∫G_s df`` over the band, so the record's variance
    (formula (1): the area under G) is kept exactly while the shape is smoothed.

    References
    ----------
    P. D. Welch, "The use of fast Fourier transform for the estimation of power spectra",
    IEEE Trans. Audio Electroacoust., AU-15(2), 70–73, 1967.
    """
    x = np.asarray(x, dtype=float).ravel()
    if x.size == 0 or not np.all(np.isfinite(x)):
        raise AnalysisError("record must be a non-empty finite array")
    if not fs > 0:
        raise AnalysisError(f"fs must be > 0 Hz, got {fs!r}")
    n = x.size
    if nperseg is None:
        nperseg = min(1 << round(math.log2(max(n / 4, 1))), n)
    nperseg = int(nperseg)
    if nperseg < 16 or n < nperseg:
        raise RecordTooShortError(
            f"record of {n} samples is too short for a Welch profile with nperseg={nperseg} "
            "(need at least 16 samples per segment and one segment)",
            duration_s=n / fs,
            required_s=max(nperseg, 16) / fs,
        )
    xs = x * float(scale)
    f, g_raw = signal.welch(
        xs,
        fs=fs,
        window="hann",
        nperseg=nperseg,
        noverlap=nperseg // 2,
        detrend=detrend,
        scaling="density",
    )
    df = fs / nperseg
    if band is None:
        band = (f[1], f[-1])
    lo, hi = (float(v) for v in band)
    if not (0 <= lo < hi <= fs / 2 + 1e-12):
        raise AnalysisError(f"band ({lo:g}, {hi:g}) Hz must satisfy 0 <= f_lo < f_hi <= fs/2")

    g_smooth = _smooth(f, g_raw, smoothing, smoothing_width, df)

    # Grid: the Welch bins inside the band plus the two band edges.
    inside = (f > lo) & (f < hi)
    fb = np.concatenate(([lo], f[inside], [hi]))
    raw_b = np.interp(fb, f, g_raw)
    sm_b = np.interp(fb, f, g_smooth)
    var_raw = float(np.trapezoid(raw_b, fb))
    var_sm = float(np.trapezoid(sm_b, fb))
    factor = var_raw / var_sm if var_sm > 0 else 1.0
    sm_b = sm_b * factor

    n_seg = 1 + (n - nperseg) // (nperseg // 2)
    dof = 2 * n_seg / (1 + 2 * 0.167**2) if n_seg > 1 else 2.0
    if detrend == "linear":
        t = np.arange(n)
        rec = xs - np.polyval(np.polyfit(t, xs, 1), t)
    else:
        rec = xs - xs.mean()
    meta = {
        "method": WELCH,
        "window": "hann",
        "nperseg": nperseg,
        "noverlap": nperseg // 2,
        "n_segments": n_seg,
        "dof": dof,
        "resolution_hz": df,
        "fs_hz": float(fs),
        "n": n,
        "duration_s": n / fs,
        "detrend": detrend,
        "scale": float(scale),
        "smoothing": smoothing,
        "smoothing_width": smoothing_width,
        "raw_G": raw_b.tolist(),
        "raw_variance": var_raw,
        "smoothed_variance_before": var_sm,
        "renormalisation": factor,
        "variance": var_raw,
        "record_variance": float(np.mean(rec**2)),
    }
    return SeaStateProfile(
        name=name or f"{axis} profile from record",
        axis=axis,
        f=fb,
        G=sm_b,
        band=(lo, hi),
        source="record",
        meta=meta,
    )


def _smooth(f, g, method, width, df):
    """Moving average of g over a window of bins: constant relative width or constant Hz."""
    if method == "none":
        return g.copy()
    if method == "log":
        w = 1.0 / 3.0 if width is None else float(width)
        if w <= 0:
            raise AnalysisError(f"log smoothing width must be > 0 octave, got {w:g}")
        r = 2.0 ** (w / 2.0)
        lo_f, hi_f = f / r, f * r
    elif method == "fixed":
        w = 5 * df if width is None else float(width)
        if w <= 0:
            raise AnalysisError(f"fixed smoothing width must be > 0 Hz, got {w:g}")
        lo_f, hi_f = f - w / 2, f + w / 2
    else:
        raise AnalysisError(f"smoothing {method!r} is not one of 'log', 'fixed', 'none'")
    # Windows [lo_f, hi_f] as index ranges; cumulative sums give each mean in O(1).
    i0 = np.searchsorted(f, lo_f - 1e-12 * df, side="left")
    i1 = np.searchsorted(f, hi_f + 1e-12 * df, side="right")
    c = np.concatenate(([0.0], np.cumsum(g)))
    out = (c[i1] - c[i0]) / np.maximum(i1 - i0, 1)
    out[0] = g[0]  # the DC bin is not part of any motion band; keep it as estimated
    return out


# --------------------------------------------------------------------------------------------
# Parametric sea state
# --------------------------------------------------------------------------------------------
def wave_spectrum(f, *, model: str = "jonswap", hs_m: float, tp_s: float, gamma: float = 3.3):
    """Wave-elevation spectrum, one-sided, m²/Hz.

    Parameters
    ----------
    f : array_like
        Frequencies, Hz (values <= 0 give 0).
    model : {"jonswap", "pm"}
    hs_m : float
        Significant wave height Hs = 4√m0, m.
    tp_s : float
        Peak period Tp = 1/fp, s.
    gamma : float
        JONSWAP peak-enhancement factor (1 gives Pierson–Moskowitz). DNV-RP-C205 gives the
        normalising factor below for 1 <= γ <= 7.

    Returns
    -------
    ndarray
        ``S(f)``, m²/Hz.

    Notes
    -----
    Pierson–Moskowitz, in frequency (DNV-RP-C205 §3.5.5.1 with ω = 2πf, ``S(f) = 2π S(ω)``):

    ``S_PM(f) = (5/16) Hs² fp⁴ f⁻⁵ exp(−(5/4)(fp/f)⁴)``, ``∫₀^∞ S_PM df = Hs²/16`` exactly.

    JONSWAP (DNV-RP-C205 §3.5.5.2–3.5.5.4; Hasselmann et al. 1973):

    ``S_J(f) = A_γ S_PM(f) γ^{exp(−(f − fp)² / (2 σ² fp²))}``, ``A_γ = 1 − 0.287 ln γ``,
    ``σ = 0.07`` for f <= fp and 0.09 above. ``A_γ`` keeps ``∫ S_J df ≈ Hs²/16`` to about 1 %.

    References
    ----------
    DNV-RP-C205, "Environmental conditions and environmental loads", Det Norske Veritas,
    §3.5.5. K. Hasselmann et al., "Measurements of wind-wave growth and swell decay during the
    Joint North Sea Wave Project (JONSWAP)", Ergänzungsheft zur Deutschen Hydrographischen
    Zeitschrift, Reihe A (8°), Nr. 12, 1973. W. J. Pierson, L. Moskowitz, "A proposed spectral
    form for fully developed wind seas", J. Geophys. Res. 69(24), 5181–5190, 1964.
    """
    if not (hs_m > 0 and tp_s > 0):
        raise AnalysisError(f"hs_m and tp_s must be > 0, got hs_m={hs_m!r}, tp_s={tp_s!r}")
    f = np.asarray(f, dtype=float)
    fp = 1.0 / tp_s
    out = np.zeros_like(f)
    pos = f > 0
    fr = f[pos]
    s = (5.0 / 16.0) * hs_m**2 * fp**4 * fr**-5 * np.exp(-1.25 * (fp / fr) ** 4)
    if model == "jonswap":
        if not 1.0 <= gamma <= 7.0:
            raise AnalysisError(f"JONSWAP gamma must be in [1, 7] (DNV-RP-C205), got {gamma:g}")
        sig = np.where(fr <= fp, 0.07, 0.09)
        s = (
            (1.0 - 0.287 * math.log(gamma))
            * s
            * gamma ** np.exp(-((fr - fp) ** 2) / (2.0 * sig**2 * fp**2))
        )
    elif model != "pm":
        raise AnalysisError(f"wave model {model!r} is not one of 'jonswap', 'pm'")
    out[pos] = s
    return out


def roll_rao(f, *, period_s: float, damping: float) -> np.ndarray:
    """Complex response of a one-degree-of-freedom hull angle to the wave slope.

    ``H(f) = 1 / (1 − r² + 2jζr)``, ``r = f·T_n`` (T_n the natural period, ζ the damping ratio),
    from ``φ'' + 2ζω_n φ' + ω_n² φ = ω_n² α(t)`` with α the effective wave slope: at low
    frequency the hull follows the wave slope, at resonance the response is ``1/(2ζ)``.

    References
    ----------
    A. R. J. M. Lloyd, "Seakeeping: Ship Behaviour in Rough Weather", Ellis Horwood, 1989
    (linear roll in beam seas). O. M. Faltinsen, "Sea Loads on Ships and Offshore Structures",
    Cambridge University Press, 1990.
    """
    if not (period_s > 0 and damping > 0):
        raise AnalysisError(
            f"natural period and damping must be > 0, got {period_s!r}, {damping!r}"
        )
    r = np.asarray(f, dtype=float) * period_s
    return 1.0 / (1.0 - r**2 + 2j * damping * r)


def profile_parametric(
    *,
    model: str = "jonswap",
    hs_m: float,
    tp_s: float,
    gamma: float = 3.3,
    roll_period_s: float,
    damping: float,
    axis: str = "roll",
    band: tuple[float, float] | None = None,
    slope_coefficient: float = 1.0,
    max_slope: float | None = None,
    n_points: int = 801,
    g: float = G_STANDARD,
    name: str | None = None,
) -> SeaStateProfile:
    """Profile of a hull angle from a parametric sea state and a 1-DOF hull response.

    Parameters
    ----------
    model, hs_m, tp_s, gamma
        The wave spectrum, see :func:`wave_spectrum`.
    roll_period_s : float
        Natural period of the angle's 1-DOF response, s: the roll period for roll; for pitch
        the pitch period; for yaw the period of the hull with its autopilot (a yaw profile from
        this model is a demonstration device, not a seakeeping prediction).
    damping : float
        Damping ratio ζ of that response (roll of small vessels: 0.05–0.2).
    axis : {"roll", "pitch", "yaw"}
    band : (float, float), optional
        Band of the profile, Hz. Default: from the frequency below which 0.1 % of the angle's
        variance lies to the one above which 0.1 % lies (the 99.8 % band), on a grid
        0.002–2 Hz; rounded outwards to 0.005 Hz.
    slope_coefficient : float
        Effective wave-slope coefficient (the IMO weather criterion's ``r``): the fraction of
        the wave slope that acts on the hull, 1 for a small hull.
    max_slope : float, optional
        Largest accepted significant steepness ``S_p = 2π Hs / (g Tp²)``. Default: the limit
        DNV-RP-C205 gives for sea states, 1/15 for Tp <= 8 s, 1/25 for Tp >= 15 s, linear in
        between. A steeper sea state raises :class:`AnalysisError`.
    n_points : int
        Points of the frequency grid over the band.
    g : float
        Gravity, m/s².
    name : str, optional

    Returns
    -------
    SeaStateProfile
        ``meta`` holds the parameters, the wave spectrum's area over the band (m²) and
        the ``hs_check_m`` = 4√(that area).

    Notes
    -----
    Deep-water linear waves: the slope of a component of amplitude a and wavenumber
    ``k = ω²/g`` is ``k·a``, so the wave-slope spectrum is ``S_α(f) = k² S(f) = (ω²/g)² S(f)``
    (rad²/Hz). The angle's PSD is then

    ``G(f) = (180/π)² · c² · |H(f)|² · (ω²/g)² · S(f)``  (deg²/Hz),

    with ``H`` from :func:`roll_rao`, ``c`` the `slope_coefficient` and ``ω = 2πf``.

    References
    ----------
    See :func:`wave_spectrum` and :func:`roll_rao`. M. St. Denis, W. J. Pierson, "On the
    motions of ships in confused seas", Trans. SNAME 61, 280–357, 1953 (linear superposition
    of the response to the wave spectrum).
    """
    if axis not in AXES:
        raise AnalysisError(f"axis {axis!r} is not one of {AXES}")
    steep = 2 * math.pi * hs_m / (g * tp_s**2)
    if max_slope is None:
        max_slope = float(np.interp(tp_s, [8.0, 15.0], [1 / 15, 1 / 25]))
    if steep > max_slope:
        raise AnalysisError(
            f"sea state Hs={hs_m:g} m, Tp={tp_s:g} s has steepness 2πHs/(gTp²)={steep:.4f}, "
            f"above the limit {max_slope:.4f}"
        )

    def angle_psd(f):
        w = 2 * np.pi * f
        s = wave_spectrum(f, model=model, hs_m=hs_m, tp_s=tp_s, gamma=gamma)
        h = roll_rao(f, period_s=roll_period_s, damping=damping)
        return (180 / np.pi) ** 2 * slope_coefficient**2 * np.abs(h) ** 2 * (w**2 / g) ** 2 * s

    if band is None:
        fg = np.linspace(0.002, 2.0, 20000)
        gg = angle_psd(fg)
        c = np.concatenate(([0.0], np.cumsum(0.5 * (gg[1:] + gg[:-1]))))
        c /= c[-1]
        lo = math.floor(np.interp(1e-3, c, fg) / 0.005) * 0.005
        hi = math.ceil(np.interp(1 - 1e-3, c, fg) / 0.005) * 0.005
        band = (max(lo, 0.005), hi)
    lo, hi = (float(v) for v in band)
    if not 0 < lo < hi:
        raise AnalysisError(f"band ({lo:g}, {hi:g}) Hz must satisfy 0 < f_lo < f_hi")
    f = np.linspace(lo, hi, int(n_points))
    G = angle_psd(f)
    s_band = wave_spectrum(f, model=model, hs_m=hs_m, tp_s=tp_s, gamma=gamma)
    m0_band = float(np.trapezoid(s_band, f))
    meta = {
        "model": model,
        "hs_m": hs_m,
        "tp_s": tp_s,
        "gamma": gamma if model == "jonswap" else None,
        "natural_period_s": roll_period_s,
        "damping": damping,
        "slope_coefficient": slope_coefficient,
        "steepness": steep,
        "g": g,
        "wave_m0_band_m2": m0_band,
        "hs_check_m": 4 * math.sqrt(m0_band),
    }
    label = "JONSWAP" if model == "jonswap" else "PM"
    return SeaStateProfile(
        name=name or f"{label} Hs {hs_m:g} m Tp {tp_s:g} s, {axis} T {roll_period_s:g} s",
        axis=axis,
        f=f,
        G=G,
        band=(lo, hi),
        source="parametric",
        meta=meta,
    )


# Demo vessel like the paper's (a 100-tonne vessel, 15-minute trial). The hull numbers are
# typical of a 25-30 m patrol/survey boat, chosen so that the motion is a few degrees RMS; the
# paper does not publish its vessel's parameters.
class _SeaParams(TypedDict):
    model: str
    hs_m: float
    tp_s: float
    gamma: float


class _HullParams(TypedDict):
    roll_period_s: float
    damping: float
    slope_coefficient: float


_PAPER_SEA: _SeaParams = {"model": "jonswap", "hs_m": 1.25, "tp_s": 5.5, "gamma": 3.3}
_PAPER_VESSEL: dict[str, _HullParams] = {
    "roll": {"roll_period_s": 5.0, "damping": 0.12, "slope_coefficient": 0.5},
    "pitch": {"roll_period_s": 3.5, "damping": 0.3, "slope_coefficient": 0.4},
    "yaw": {"roll_period_s": 8.0, "damping": 0.5, "slope_coefficient": 1.0},
}


def paper_vessel_profile(axis: str = "roll") -> SeaStateProfile:
    """Demo profile for a 100-tonne vessel like the one in Gryazin & Belova (2025).

    Sea state 3-4: JONSWAP, Hs = 1.25 m, Tp = 5.5 s, γ = 3.3, and a 1-DOF hull response
    (:func:`profile_parametric`), band 0.05-0.6 Hz (periods 1.7-20 s):

    =====  =================  ====  =================  ===========
    axis   natural period, s  ζ     slope coefficient  σ, deg
    =====  =================  ====  =================  ===========
    roll   5.0                0.12  0.5                about 4.1
    pitch  3.5                0.30  0.4                about 2.2
    yaw    8.0                0.50  1.0                about 1.3
    =====  =================  ====  =================  ===========

    The yaw profile (for the magnetic compass) is the wave-frequency yaw of the hull; its
    "slope coefficient" is an effective yaw-moment factor picked for a yaw of about 1.3 deg
    RMS, the order of the compass errors in the paper. It is a demonstration, not a seakeeping
    prediction; the paper does not publish its vessel's parameters.
    """
    if axis not in _PAPER_VESSEL:
        raise AnalysisError(f"axis {axis!r} is not one of {tuple(_PAPER_VESSEL)}")
    return profile_parametric(
        axis=axis,
        band=(0.05, 0.6),
        name=f"paper vessel (100 t) {axis}",
        **_PAPER_SEA,
        **_PAPER_VESSEL[axis],
    )


# --------------------------------------------------------------------------------------------
# Tables
# --------------------------------------------------------------------------------------------
def profile_from_table(
    f,
    G,
    *,
    axis: str,
    band: tuple[float, float] | None = None,
    name: str = "table",
    source: str = "table",
    meta: dict | None = None,
) -> SeaStateProfile:
    """Profile from arrays of frequency (Hz) and one-sided PSD (deg²/Hz).

    `band` defaults to the table's range ``(f[0], f[-1])``.
    """
    f = np.asarray(f, dtype=float)
    if band is None:
        band = (float(f[0]), float(f[-1])) if f.size else (0.0, 0.0)
    return SeaStateProfile(
        name=name, axis=axis, f=f, G=G, band=band, source=source, meta=dict(meta or {})
    )


def read_profile_csv(
    path,
    *,
    axis: str,
    band: tuple[float, float] | None = None,
    name: str | None = None,
    delimiter: str | None = None,
) -> SeaStateProfile:
    """Profile from a two-column CSV table ``f_hz, G_deg2_per_hz``.

    Lines starting with ``#`` and blank lines are skipped; a first line whose first field is
    not a number is a header. The delimiter (comma, semicolon, tab or whitespace) is detected
    from the first data line unless given. A line that is not two numbers, a negative G or a
    non-increasing frequency raises :class:`LogFormatError` naming the file and line. The
    file is read by :func:`analysis.readers.tables.read_profile_table`.
    """
    from analysis.readers.tables import read_profile_table

    path = Path(path)
    fs_, gs, _ = read_profile_table(path, delimiter=delimiter)
    meta = {"file": path.name}
    return profile_from_table(
        fs_, gs, axis=axis, band=band, name=name or path.stem, source="table", meta=meta
    )


# --------------------------------------------------------------------------------------------
# Wave-buoy spectra and their metrics
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class WaveSpectrum:
    """A wave-elevation spectrum from a buoy file.

    Attributes
    ----------
    f : ndarray
        Bin centre frequencies, Hz.
    S : ndarray
        Variance density, m²/Hz.
    df : ndarray
        Bin widths, Hz.
    meta : dict
        What the file states of itself (the buoy's own Hs, Tp, … as given, time, position).
    """

    f: np.ndarray
    S: np.ndarray
    df: np.ndarray
    meta: dict = field(default_factory=dict)

    def metrics(self) -> dict[str, float]:
        """:func:`wave_metrics` of this spectrum with its bin widths."""
        return wave_metrics(self.f, self.S, df=self.df)


def spectral_moments(f, S, *, df=None, orders=(-1, 0, 1, 2, 3, 4)) -> dict[str, float]:
    """Spectral moments ``m_n = ∫ f^n S(f) df``.

    With bin widths `df` the integral is the bin sum ``Σ f_i^n S_i Δf_i`` (how buoy spectra
    are defined, and MHKiT's convention); without, the trapezoidal rule. Frequencies <= 0 are
    left out of negative orders.
    """
    f = np.asarray(f, dtype=float)
    S = np.asarray(S, dtype=float)
    out = {}
    for n in orders:
        keep = f > 0 if n < 0 else np.ones(f.shape, bool)
        fn = np.zeros_like(f)
        fn[keep] = f[keep] ** n
        if df is None:
            out[str(n)] = float(np.trapezoid(fn * S, f))
        else:
            out[str(n)] = float(np.sum(fn * S * np.asarray(df, dtype=float)))
    return out


def wave_metrics(f, S, *, df=None) -> dict[str, float]:
    """Sea-state metrics of an elevation spectrum.

    Returns ``Hm0 = 4√m0`` (m), ``Tp = 1/f_peak`` (s, the bin of largest S), ``Te = m_-1/m0``
    (energy period, s), ``T0 = √(m0/m2)`` (zero-crossing period, s), ``Tm = m0/m1`` (mean
    period, s) and the moments ``m_-1`` … ``m_4`` (keys ``"m-1"`` … ``"m4"``). Definitions as in
    IEC TS 62600-101 and MHKiT ``mhkit.wave.resource``.
    """
    f = np.asarray(f, dtype=float)
    S = np.asarray(S, dtype=float)
    m = spectral_moments(f, S, df=df)
    out = {
        "Hm0": 4 * math.sqrt(m["0"]),
        "Tp": 1.0 / float(f[int(np.argmax(S))]),
        "Te": m["-1"] / m["0"],
        "T0": math.sqrt(m["0"] / m["2"]),
        "Tm": m["0"] / m["1"],
    }
    out.update({f"m{k}": v for k, v in m.items()})
    return out


def read_wave_spectrum(path, *, fmt: str | None = None) -> list[WaveSpectrum]:
    """Read buoy spectra: Sofar Spotter CSV, Datawell SPT, TRIAXYS NONDIRSPEC.

    Parameters
    ----------
    path : path-like
    fmt : {"spotter", "datawell", "triaxys"}, optional
        Detected from the content when omitted.

    Returns
    -------
    list of WaveSpectrum
        One per record (Spotter files hold many, the others one). ``meta`` carries the
        buoy's own statistics: Spotter ``hs_m``, ``tp_s``, ``tm_s`` (its Mean Period),
        ``epoch_s``; Datawell ``hm0_m`` (header, converted from cm), ``tz_s``, ``smax``;
        TRIAXYS ``date``. The file is read by :func:`analysis.readers.tables.read_buoy_spectra`.
    """
    from analysis.readers.tables import read_buoy_spectra

    return [WaveSpectrum(f, S, df, meta) for f, S, df, meta in read_buoy_spectra(path, fmt=fmt)]


# --------------------------------------------------------------------------------------------
def _jsonable(obj):
    """Plain-Python copy of obj: numpy scalars and arrays to floats and lists."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating,)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, (bool, int, str)) or obj is None:
        return obj
    return str(obj)
