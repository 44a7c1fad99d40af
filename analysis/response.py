"""Device frequency response from a bench run, and its σ on another sea-state profile.

A device that is linear in the motion plus an independent error is ``y = h * x + n``. Its
frequency response is estimated from the same auto- and cross-spectra as the error PSD
(:mod:`analysis.spectral`): ``H(f) = G_xy(f)/G_xx(f)``, with the coherence
``γ²(f) = |G_xy|²/(G_xx·G_yy)``. The error ``ε = y − x`` then splits exactly into

    G_ε = |H − 1|²·G_xx + (1 − γ²)·G_yy

(the first term coherent with the motion, the second the device's output not explained by
it: noise, drift, nonlinear products), which lets :func:`predict_sigma` carry the device to a
different motion spectrum ``G_p``: ``σ² ≈ ∫|H − 1|²·G_p df + ∫(1 − γ²)·G_yy df``.

References
----------
.. [1] J. S. Bendat, A. G. Piersol, "Random Data: Analysis and Measurement Procedures", 4th ed.,
   Wiley, 2010, Ch. 6 (single-input/single-output models, coherent output spectrum
   ``γ²·G_yy`` and noise spectrum ``(1 − γ²)·G_yy``).
.. [2] D. G. Gryazin, O. O. Belova, Gyroscopy and Navigation, 2025, vol. 33, no. 2 (129),
   pp. 131–141 (the error is assessed for the motion of a given ship).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from analysis._engine import _jsonable, _num, _prepare, _Spectra, _spectra
from analysis.errors import AnalysisError
from analysis.estimators import DEFAULT_ESTIMATOR, method_name

__all__ = ["FrequencyResponse", "PredictedSigma", "frequency_response", "predict_sigma"]

#: Coherence below which H is not trusted by :func:`predict_sigma`'s coverage figure.
COHERENCE_MIN = 0.5


@dataclass(frozen=True)
class FrequencyResponse:
    """Estimated frequency response of a device, reference → device output.

    Attributes
    ----------
    f : ndarray
        Frequencies, Hz.
    H : ndarray, complex
        ``G_xy/G_xx`` (dimensionless; NaN where the motion has no power).
    coherence : ndarray
        ``γ² = |G_xy|²/(G_xx·G_yy)``, 0–1.
    G_xx, G_yy : ndarray
        One-sided PSDs of the reference and device, deg²/Hz.
    G_xy : ndarray, complex
        One-sided cross-spectrum, ``R_xy(τ) = E[x(t)·y(t+τ)]`` convention, deg²/Hz.
    G_residual : ndarray
        ``(1 − γ²)·G_yy = G_yy − |G_xy|²/G_xx``: device output incoherent with the motion,
        deg²/Hz.
    method, window : str
        Estimator, as in :class:`~analysis.spectral.Evaluation`.
    resolution_hz, dof : float
        Bandwidth (Hz) and degrees of freedom of the spectral estimates.
    """

    f: np.ndarray
    H: np.ndarray
    coherence: np.ndarray
    G_xx: np.ndarray
    G_yy: np.ndarray
    G_xy: np.ndarray
    G_residual: np.ndarray
    method: str
    window: str
    resolution_hz: float
    dof: float

    @classmethod
    def from_spectra(cls, sp: _Spectra) -> FrequencyResponse:
        """H, γ² and the incoherent output from the engine's spectra of one estimator.

        Parameters
        ----------
        sp : analysis._engine._Spectra
            The auto- and cross-spectra :func:`analysis.spectral.evaluate` computed; the
            response shares them, so its H and the evaluation's error PSD agree exactly
            (``G_ε = |H − 1|²·G_xx + (1 − γ²)·G_yy``).

        Returns
        -------
        FrequencyResponse
        """
        gxx, gyy, gxy = sp.G_xx, sp.G_yy, sp.G_xy
        pos = gxx > 0
        both = pos & (gyy > 0)
        cross2 = gxy.real**2 + gxy.imag**2
        with np.errstate(divide="ignore", invalid="ignore"):
            # gxy/gxx by its real and imaginary parts times 1/gxx: the values numpy's complex
            # division by (gxx + 0j) gives (it multiplies by the reciprocal), without its
            # complex loop
            inv = 1.0 / np.where(pos, gxx, 1.0)
            H = np.empty(gxy.shape, dtype=complex)
            np.multiply(gxy.real, inv, out=H.real)
            np.multiply(gxy.imag, inv, out=H.imag)
            H[~pos] = np.nan + 0j
            coh = np.where(both, cross2 / np.where(both, gxx * gyy, 1.0), np.nan)
            resid = np.where(pos, gyy - cross2 / np.where(pos, gxx, 1.0), gyy)
        return cls(
            f=sp.f,
            H=H,
            coherence=coh,
            G_xx=gxx,
            G_yy=gyy,
            G_xy=gxy,
            G_residual=resid,
            method=sp.method,
            window=sp.window,
            resolution_hz=sp.resolution_hz,
            dof=sp.dof,
        )

    @property
    def gain(self) -> np.ndarray:
        """``|H(f)|``, dimensionless."""
        return np.abs(self.H)

    @property
    def phase_deg(self) -> np.ndarray:
        """``arg H(f)``, deg; negative when the device lags the motion."""
        return np.degrees(np.angle(self.H))

    def at(self, f) -> np.ndarray:
        """``H`` at frequencies `f` (Hz), linear interpolation of its real and imaginary parts."""
        f = np.asarray(f, dtype=float)
        return np.interp(f, self.f, self.H.real) + 1j * np.interp(f, self.f, self.H.imag)

    def to_dict(self, arrays: bool = False) -> dict:
        """JSON-safe summary (at the reference's PSD peak); `arrays` adds the curves."""
        ok = np.isfinite(self.H)
        fp: float | None
        gain: float | None
        phase: float | None
        coh: float | None
        delay: float | None
        if np.any(ok & (self.G_xx > 0)):
            i = int(np.argmax(np.where(ok, self.G_xx, -np.inf)))
            fp = float(self.f[i])
            gain = float(np.abs(self.H[i]))
            phase = float(np.degrees(np.angle(self.H[i])))
            coh = _num(self.coherence[i])
            delay = -phase / (360.0 * fp) if fp > 0 else None
        else:
            fp = gain = phase = coh = delay = None
        out = {
            "method": self.method,
            "window": self.window,
            "resolution_hz": float(self.resolution_hz),
            "dof": _num(self.dof),
            "f_peak_hz": fp,
            "gain_at_peak": gain,
            "phase_deg_at_peak": phase,
            "delay_s_at_peak": delay,
            "coherence_at_peak": coh,
        }
        if arrays:
            out.update(
                f_hz=_jsonable(self.f),
                gain=_jsonable(self.gain),
                phase_deg=_jsonable(self.phase_deg),
                coherence=_jsonable(self.coherence),
                G_xx_deg2_per_hz=_jsonable(self.G_xx),
                G_residual_deg2_per_hz=_jsonable(self.G_residual),
            )
        return out


@dataclass(frozen=True)
class PredictedSigma:
    """σ of a device predicted for a motion profile from its measured response.

    Attributes
    ----------
    sigma : float
        ``√variance``, deg.
    variance : float
        ``explained_variance + residual_variance``, deg².
    explained_variance : float
        ``∫|H − 1|²·G_p df`` over the profile's frequencies where H is reliable (coherence
        ≥ `coherence_min`; all of them with ``unreliable="include"``), deg².
    residual_variance : float
        Part not explained by H, deg² (see :func:`predict_sigma`).
    unreliable_variance : float
        ``∫|H − 1|²·G_p df`` over the frequencies where the test's coherence is below
        `coherence_min` (H measured poorly or not at all there), deg²: left out of
        `variance` unless ``unreliable="include"``.
    profile_sigma : float
        σ of the profile motion itself, ``√∫G_p df``, deg.
    coverage : float
        Reliable share of the predicted error variance:
        ``(reliable explained + residual) / (reliable explained + unreliable + residual)``,
        i.e. how much of what H would predict comes from frequencies where it was measured.
    profile_coverage : float
        Share of the profile's motion variance at frequencies where coherence ≥ `coherence_min`.
    sigma_with_unreliable : float
        ``√(reliable explained + unreliable + residual)``: σ if H were trusted everywhere, deg.
    unreliable : str
        ``"exclude"`` or ``"include"``, as used.
    coherence_min : float
        The threshold used.
    residual_source : str
        ``"measured"``, ``"none"`` or ``"given"``.
    notes : tuple of str
        Warnings in plain words.
    """

    sigma: float
    variance: float
    explained_variance: float
    residual_variance: float
    unreliable_variance: float
    profile_sigma: float
    coverage: float
    coherence_min: float
    residual_source: str
    notes: tuple[str, ...]
    profile_coverage: float = float("nan")
    sigma_with_unreliable: float = float("nan")
    unreliable: str = "exclude"

    def to_dict(self) -> dict:
        return {
            "sigma_deg": float(self.sigma),
            "variance_deg2": float(self.variance),
            "explained_variance_deg2": float(self.explained_variance),
            "residual_variance_deg2": float(self.residual_variance),
            "unreliable_variance_deg2": float(self.unreliable_variance),
            "profile_sigma_deg": float(self.profile_sigma),
            "coverage": float(self.coverage),
            "coherence_min": float(self.coherence_min),
            "residual_source": self.residual_source,
            "notes": list(self.notes),
            "profile_coverage": _num(self.profile_coverage),
            "sigma_with_unreliable_deg": _num(self.sigma_with_unreliable),
            "unreliable": self.unreliable,
        }


def frequency_response(
    x,
    y,
    fs: float,
    *,
    heading: bool = False,
    method: str = DEFAULT_ESTIMATOR,
    max_lag_s: float | None = None,
    resolution_hz: float | None = None,
    nperseg: int | None = None,
    window: str | None = None,
    detrend: str | None = None,
) -> FrequencyResponse:
    """Frequency response ``H(f) = G_xy/G_xx`` of a device and the coherence.

    Parameters
    ----------
    x, y : array_like
        Reference and device angles, deg, synchronous at `fs`.
    fs : float
        Sample rate, Hz.
    heading, method, max_lag_s, resolution_hz, nperseg, window, detrend
        As in :func:`analysis.spectral.evaluate`; the spectra are the same ones.

    Returns
    -------
    FrequencyResponse

    Notes
    -----
    With a Parzen or Bartlett lag window (or Welch) the spectral matrix estimate is
    non-negative definite, so ``0 ≤ γ² ≤ 1`` and ``G_residual ≥ 0`` up to rounding.
    ``H`` is meaningful only where the motion has power: look at the coherence.
    """
    xc, yc, _, _ = _prepare(x, y, fs, heading=heading, detrend=detrend)
    sp = _spectra(
        xc,
        yc,
        float(fs),
        method=method_name(method),
        max_lag_s=max_lag_s,
        resolution_hz=resolution_hz,
        nperseg=nperseg,
        window=window,
    )
    return FrequencyResponse.from_spectra(sp)


def predict_sigma(
    response: FrequencyResponse,
    *,
    profile_f,
    profile_G,
    residual="measured",
    coherence_min: float = COHERENCE_MIN,
    unreliable: str = "exclude",
) -> PredictedSigma:
    """σ of the device on another motion profile, from its measured frequency response.

    Parameters
    ----------
    response : FrequencyResponse
        From :func:`frequency_response` or ``Evaluation.response``.
    profile_f : array_like
        Increasing frequencies of the profile, Hz, inside ``[0, max(response.f)]``.
    profile_G : array_like
        One-sided PSD of the profile's motion angle, deg²/Hz.
    residual : {"measured", "none"} or float
        The error not explained by H. ``"measured"``: ``∫(1 − γ²)·G_yy df`` over the whole
        band of the test, i.e. the device's incoherent output (noise, drift, nonlinear
        products) carried over unchanged; ``"none"``: 0; a float: that variance, deg².
    coherence_min : float
        Coherence under which H is unreliable: there ``|H − 1|²`` is the ratio of two
        estimates dominated by noise and can add any amount (with γ² of 0.04–0.2 it added
        +13 % to +807 % to σ on test records).
    unreliable : {"exclude", "include"}
        ``"exclude"`` (default): those frequencies are left out of `variance` and reported
        as `unreliable_variance`; `coverage` then says how much of the full prediction was
        left out. ``"include"``: trust H everywhere (the test's own motion as the profile then
        returns the test's σ exactly).

    Returns
    -------
    PredictedSigma

    Notes
    -----
    ``σ² ≈ ∫_{γ² ≥ γ²_min} |H(f) − 1|²·G_p(f) df + residual``, the integral by the trapezoid
    rule on the profile's grid with ``H`` linearly interpolated (real and imaginary parts).
    With the test's own motion as the profile (``G_p = G_xx``), ``residual="measured"`` and
    ``unreliable="include"`` this returns the test's error variance, because
    ``G_ε = |H − 1|²·G_xx + (1 − γ²)·G_yy`` holds exactly for the estimates. The residual is
    assumed independent of the motion; a device whose error grows with amplitude (e.g. rate
    saturation) is not captured by it.

    The measured residual is biased upward by the estimate's smoothing: within the
    resolution ``b`` the phase of H turns (device delay) and ``|H|`` curves, which lowers
    ``γ²`` by a small amount that ``G_yy`` multiplies. It matters only when the device's
    noise is some 50 dB or more below its motion (then the explained part dominates σ);
    a longer maximum lag reduces it.
    """
    pf = np.asarray(profile_f, dtype=float)
    pG = np.asarray(profile_G, dtype=float)
    if pf.ndim != 1 or pf.shape != pG.shape or pf.size < 2:
        raise AnalysisError(
            f"profile_f and profile_G must be 1-D of one length (≥ 2), got {pf.shape}, {pG.shape}"
        )
    if np.any(np.diff(pf) <= 0):
        i = int(np.flatnonzero(np.diff(pf) <= 0)[0]) + 1
        raise AnalysisError(
            f"profile_f must increase: profile_f[{i}] = {pf[i]:g} Hz follows {pf[i - 1]:g} Hz"
        )
    if pf[0] < 0 or pf[-1] > response.f[-1] * (1 + 1e-12):
        raise AnalysisError(
            f"the profile spans {pf[0]:g}–{pf[-1]:g} Hz but the response is known on "
            f"0–{response.f[-1]:g} Hz (expected a profile inside the test's band)"
        )
    if np.any(~np.isfinite(pG)) or np.any(pG < 0):
        raise AnalysisError("profile_G must be finite and non-negative (deg²/Hz)")

    if unreliable not in ("exclude", "include"):
        raise AnalysisError(f"unreliable must be 'exclude' or 'include', got {unreliable!r}")
    H = response.at(pf)
    gamma2 = np.interp(pf, response.f, np.nan_to_num(response.coherence, nan=0.0))
    known = np.isfinite(H)
    h1 = np.where(known, np.abs(H - 1.0) ** 2, 0.0)
    reliable = known & (gamma2 >= coherence_min)
    kept = float(np.trapezoid(np.where(reliable, h1, 0.0) * pG, pf))
    left_out = float(np.trapezoid(np.where(reliable, 0.0, h1) * pG, pf))
    explained = kept + left_out if unreliable == "include" else kept
    profile_var = float(np.trapezoid(pG, pf))
    profile_coverage = (
        float(np.trapezoid(np.where(reliable, pG, 0.0), pf) / profile_var)
        if profile_var > 0
        else float("nan")
    )

    if isinstance(residual, str):
        if residual == "measured":
            res = float(np.trapezoid(np.clip(response.G_residual, 0.0, None), response.f))
            source = "measured"
        elif residual == "none":
            res, source = 0.0, "none"
        else:
            raise AnalysisError(
                f"residual must be 'measured', 'none' or a variance in deg², got {residual!r}"
            )
    else:
        res = float(residual)
        if not (math.isfinite(res) and res >= 0):
            raise AnalysisError(f"residual variance must be finite and ≥ 0 deg², got {residual}")
        source = "given"

    full = kept + left_out + res
    coverage = (kept + res) / full if full > 0 else float("nan")
    notes = []
    if math.isfinite(coverage) and coverage < 0.9:
        what = "is left out of" if unreliable == "exclude" else "is in"
        notes.append(
            f"only {100 * coverage:.0f} % of the predicted error variance comes from where the "
            f"test measured H reliably (coherence ≥ {coherence_min:g}); the rest "
            f"({left_out:.3g} deg²) {what} σ: the prediction extrapolates"
        )
    if math.isfinite(profile_coverage) and profile_coverage < 0.9:
        notes.append(
            f"only {100 * profile_coverage:.0f} % of the profile's motion variance lies where "
            f"the test measured H reliably (coherence ≥ {coherence_min:g})"
        )
    if np.any(~known & (pG > 0)):
        notes.append("H is undefined at some profile frequencies (no test motion there)")
    variance = explained + res
    return PredictedSigma(
        sigma=math.sqrt(variance),
        variance=variance,
        explained_variance=explained,
        residual_variance=res,
        unreliable_variance=left_out,
        profile_sigma=math.sqrt(profile_var),
        coverage=coverage,
        coherence_min=float(coherence_min),
        residual_source=source,
        notes=tuple(notes),
        profile_coverage=profile_coverage,
        sigma_with_unreliable=math.sqrt(full),
        unreliable=unreliable,
    )
