"""The dynamic error in the standard's own words: peak amplitude, and per band.

MSC.116(73) and ISO 22090-1:2002 5.3.2 limit the dynamic error's *amplitude* to ±1.5°
(ISO: ×sec φ) and, for components faster than 0.033 Hz (periods under 30 s), to ±0.5°.
:func:`band_peak_amplitude` measures what those words ask for — the largest excursion of
the error and of its part above 0.033 Hz — beside the σ-based proxies (2σ) the spectral
evaluation reports and the Rice extreme-value estimate of the band's peak.

References
----------
.. [1] S. O. Rice, "Mathematical analysis of random noise", Bell Syst. Tech. J. 24 (1945)
   46–156, §3.3 (expected number of zero crossings ``ν₀ = √(m₂/m₀)/(2π)``).
.. [2] A. G. Davenport, "Note on the distribution of the largest value of a random function",
   Proc. ICE 28 (1964) 187–196 (expected largest peak ``σ√(2 ln ν₀T)``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.signal

from analysis.typetests import presets
from analysis.typetests._common import (
    Check,
    ResultMixin,
    TypeTestError,
    check_rate,
    check_series,
    judge,
)

__all__ = ["BandPeakResult", "band_peak_amplitude"]

SPLIT_HZ = 0.033


@dataclass(frozen=True)
class BandPeakResult(ResultMixin):
    """Peak amplitude of the dynamic error, whole and above the split frequency.

    Attributes
    ----------
    peak_deg : float
        ``max |ε − mean ε|`` over the evaluated span, deg.
    band_peak_deg : float
        ``max |ε_hp|``, ε_hp the error high-passed at `split_hz` (zero-phase Butterworth),
        deg.
    band_envelope_peak_deg : float
        Largest value of the Hilbert envelope of ε_hp, deg (≥ the sample peak; equal to a
        sine's amplitude).
    band_rice_peak_deg : float
        ``σ_hp·√(2 ln(ν₀T))``: the expected largest peak of a Gaussian ε_hp over the span
        T (Davenport), deg.
    two_sigma_deg, band_two_sigma_deg : float
        The σ proxies: 2σ of ε and of ε_hp, deg.
    split_hz : float
    span_s : float
        The evaluated span (the filter's edges cut off), s.
    U_deg : float
        ``2·√(q_x²/12 + q_y²/12)`` from the reading steps.
    checks : tuple of Check
    verdict : str
    preset : str
    """

    peak_deg: float
    band_peak_deg: float
    band_envelope_peak_deg: float
    band_rice_peak_deg: float
    two_sigma_deg: float
    band_two_sigma_deg: float
    split_hz: float
    span_s: float
    U_deg: float
    checks: tuple[Check, ...]
    verdict: str
    preset: str


def band_peak_amplitude(
    error,
    fs: float,
    *,
    split_hz: float = SPLIT_HZ,
    latitude_deg: float | None = None,
    preset: str | None = None,
    rule: str = "simple",
    order: int = 4,
    resolution_ref_deg: float = 0.0,
    resolution_dev_deg: float = 0.0,
) -> BandPeakResult:
    """Peak amplitude of a heading error, whole and in its band above `split_hz`.

    Parameters
    ----------
    error : array_like
        The error ``ε = y − x`` of a dynamic run, deg (wrapped).
    fs : float
        Sample rate, Hz.
    split_hz : float
        The band edge, Hz (0.033 Hz: the standards' 30 s).
    latitude_deg : float, optional
        Needed by the ``iso22090-1`` preset (±1.5°·sec φ).
    preset : {"msc116", "iso22090-1"}, optional
    rule : {"simple", "guarded", "non_binary"}
    order : int
        Butterworth order; applied forward and backward, so the magnitude response is
        ``1/(1 + (f_c/f)^{4·order})`` (0.99985 at 3·f_c for order 4).
    resolution_ref_deg, resolution_dev_deg : float
        Reading steps, deg.

    Returns
    -------
    BandPeakResult

    Raises
    ------
    TypeTestError
        ``record_too_short``: under four periods of `split_hz` (the edges cut, one period at
        each end, would leave too little); ``band_above_nyquist``; ``not_finite``,
        ``bad_rate``.

    Notes
    -----
    The mean (the static part) is removed first. The filter runs over the record padded by
    its odd extension of three periods of `split_hz` at each end, and one period is left out
    at each end of the result, where the start-up lives (a 0.1 Hz sine's peak then comes
    back within 0.1 %).
    """
    fs = check_rate(fs)
    (e,) = check_series(error, names=("error",))
    if not (0 < split_hz < fs / 2):
        raise TypeTestError(
            f"split frequency {split_hz:g} Hz must lie in (0, {fs / 2:g}) Hz",
            code="band_above_nyquist",
            params={"split_hz": split_hz, "fs": fs},
        )
    edge = math.ceil(fs / split_hz)
    if e.size < 4 * edge:
        raise TypeTestError(
            f"the record lasts {e.size / fs:.0f} s: the band split at {split_hz:g} Hz needs "
            f"at least {4 * edge / fs:.0f} s",
            code="record_too_short",
            params={"duration_s": e.size / fs, "required_s": 4 * edge / fs},
        )
    e = e - e.mean()
    sos = scipy.signal.butter(order, split_hz, btype="highpass", fs=fs, output="sos")
    hp = scipy.signal.sosfiltfilt(sos, e, padlen=min(3 * edge, e.size - 1))
    env = np.abs(scipy.signal.hilbert(hp))
    core = slice(edge, e.size - edge)
    ec, hc = e[core], hp[core]
    span = hc.size / fs
    s_hp = float(np.std(hc))
    ds = float(np.std(np.gradient(hc) * fs))
    nu0 = ds / (2 * np.pi * s_hp) if s_hp > 0 else 0.0
    rice = s_hp * math.sqrt(2 * math.log(nu0 * span)) if nu0 * span > 1 else s_hp
    U = 2.0 * math.sqrt((resolution_ref_deg**2 + resolution_dev_deg**2) / 12.0)
    lims = presets.limits("dynamic", preset)
    la, lb = lims["amplitude"], lims["amplitude_above_0.033hz"]
    peak, bpeak = float(np.max(np.abs(ec))), float(np.max(np.abs(hc)))
    checks = (
        judge(
            "amplitude",
            peak,
            la.value_at(latitude_deg=latitude_deg),
            U=U,
            rule=rule,
            source=la.source(),
        ),
        judge(
            "amplitude_above_0.033hz",
            bpeak,
            lb.value_at(latitude_deg=latitude_deg),
            U=U,
            rule=rule,
            source=lb.source(),
        ),
    )
    return BandPeakResult(
        peak_deg=peak,
        band_peak_deg=bpeak,
        band_envelope_peak_deg=float(np.max(env[core])),
        band_rice_peak_deg=float(rice),
        two_sigma_deg=float(2 * np.std(ec)),
        band_two_sigma_deg=2 * s_hp,
        split_hz=float(split_hz),
        span_s=span,
        U_deg=U,
        **presets.outcome("dynamic", preset, checks),
    )
