"""The plain findings of a spectral evaluation: codes, values and English sentences.

:func:`spectral_findings` turns the numbers of :func:`analysis.spectral.evaluate` into a list
of ``{"code", "text", ...values}``; ``text`` is the English sentence and the code and values
let a user interface word the same in another language without parsing it
(``dynerr_web.core.findings``). Codes: ``band_split``, ``band_dominant``, ``sigma_mismatch``,
``interval_widened``, ``interval_unreliable``, ``motion_band_widened``, ``unresolved_drift``,
``mean_dominates``, ``user_band``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, Protocol

import numpy as np

from analysis._engine import (
    _BAND_WIDEN_CELLS,
    _SIGMA_MISMATCH,
    _SLOW_CYCLES,
    _num,
    band_variance,
)

__all__ = ["spectral_findings"]

#: A band holding at least this share of the error variance is named in the findings.
_FINDING_SHARE = 0.2
#: Share of the error variance below the resolution bandwidth that is reported as unresolved
#: drift (a random walk puts most of its variance there).
_UNRESOLVED_SHARE = 0.5
#: The interval may not hold the true σ when this share of the error variance lies below
#: ``_SLOW_CYCLES``/T (periods longer than half the record): the centring removes part of it.
_SLOW_SHARE = 0.05
#: ... and it says so only when, with that slow share, the error's integrated correlation time
#: as ν sees it, ``τ = T/ν``, is at most this (s): the record then holds too little of the
#: drift for ν to count it, and σ̂ and ν are off together (σ̂ low, ν high). Calibrated on
#: narrow-band errors with a 15 s and a 120 s drift, 5- and 15-minute records, both
#: estimators (``benchmarks/bench_bands.py``, issue 18): the slow share alone fired on 70–80 %
#: of the records that cover and the misses alike. Since σ's upper end takes the mean's
#: widened variance as the centring loss (spectral._record_centring_loss) the covers include
#: most of the records that missed before, and 8.5 s fires on 71–88 % of the misses at 9–10 %
#: of the covers (two seeds of 200 5-minute records, tests/analysis/test_bands.py).
_UNRELIABLE_TAU_S = 8.5

_BAND_WORDS = {
    "drift": "low-frequency drift",
    "motion": "the motion band",
    "noise": "high-frequency noise",
}


class _Band(Protocol):
    """A band's share of the error variance (:class:`analysis.spectral.BandShare`)."""

    name: str
    f1: float
    f2: float
    sigma: float
    fraction: float


def spectral_findings(
    *,
    sigma: float,
    sigma_time: float,
    mean: float,
    bands: Mapping[str, _Band],
    user_band: _Band | None,
    f: np.ndarray,
    G: np.ndarray,
    variance: float,
    resolution_hz: float,
    method: str,
    duration: float,
    dof_sigma: float,
    interval: Mapping[str, Any],
    motion_band_given: tuple[float, float] | None,
    motion_band: tuple[float, float],
    ci: tuple[float, float] | None = None,
) -> list[dict[str, Any]]:
    """Plain findings, each ``{"code", "text", ...values}``.

    Parameters
    ----------
    sigma, sigma_time, mean : float
        Spectral σ, time-domain σ and mean of the error, deg.
    bands : mapping of str to BandShare
        ``drift``, ``motion`` and ``noise``.
    user_band : BandShare or None
        The user's band, when asked.
    f, G : ndarray
        Frequencies (Hz) and the error PSD (deg²/Hz).
    variance : float
        Area under ``G``, deg².
    resolution_hz, method, duration, dof_sigma
        Of the estimate: bandwidth (Hz), estimator name, record length (s), ν of σ.
    interval : mapping
        ``widened_to_time``, ``slow_share``, ``centring_loss`` of the interval of σ.
    motion_band_given, motion_band : (float, float)
        The motion band as given (None when estimated) and as used, Hz.
    ci : (float, float), optional
        The 95 % interval of σ, deg.

    Returns
    -------
    list of dict
        ``text`` is the English sentence; the code and values let a user interface say the
        same in another language without parsing it.
    """
    out: list[dict[str, Any]] = []

    def say(code: str, text: str, **values: Any) -> None:
        out.append(
            {
                "code": code,
                "text": text,
                **{k: _num(v) if isinstance(v, float) else v for k, v in values.items()},
            }
        )

    d, m, z = bands["drift"], bands["motion"], bands["noise"]
    say(
        "band_split",
        f"Error variance split: {_pct(d.fraction)} low-frequency drift (below {d.f2:.3g} Hz), "
        f"{_pct(m.fraction)} motion band ({m.f1:.3g}–{m.f2:.3g} Hz), "
        f"{_pct(z.fraction)} high-frequency noise (above {z.f1:.3g} Hz).",
        drift_pct=100.0 * d.fraction,
        drift_hz=float(d.f2),
        motion_pct=100.0 * m.fraction,
        motion_lo_hz=float(m.f1),
        motion_hi_hz=float(m.f2),
        noise_pct=100.0 * z.fraction,
        noise_hz=float(z.f1),
    )
    for share in (d, z):
        if share.fraction >= _FINDING_SHARE:
            say(
                "band_dominant",
                f"{_BAND_WORDS[share.name].capitalize()} holds {_pct(share.fraction)} of the "
                f"error variance (σ = {share.sigma:.3g}° of {sigma:.3g}°).",
                band=share.name,
                pct=100.0 * share.fraction,
                band_sigma_deg=float(share.sigma),
                sigma_deg=float(sigma),
            )
    if sigma_time > 0:
        mismatch = abs(sigma - sigma_time) / sigma_time
        if mismatch > _SIGMA_MISMATCH:
            say(
                "sigma_mismatch",
                f"Spectral and time-domain σ disagree by {_pct(mismatch)} ({sigma:.3g}° vs "
                f"{sigma_time:.3g}°, {method}): the record may not be stationary.",
                pct=100.0 * mismatch,
                sigma_deg=float(sigma),
                sigma_time_deg=float(sigma_time),
                method=method,
            )
    if interval["widened_to_time"] and ci is not None:
        say(
            "interval_widened",
            f"The 95 % interval of σ was extended to {ci[0]:.3g}–{ci[1]:.3g}° so that it holds "
            f"the time-domain σ {sigma_time:.3g}° as well: Welch's per-segment centring loses "
            "the error that varies slower than a segment.",
            ci_lo_deg=float(ci[0]),
            ci_hi_deg=float(ci[1]),
            sigma_time_deg=float(sigma_time),
        )
    long_period = duration / _SLOW_CYCLES
    slow_share = interval["slow_share"]
    tau = duration / dof_sigma if dof_sigma > 0 else math.inf
    if slow_share >= _SLOW_SHARE and tau <= _UNRELIABLE_TAU_S:
        say(
            "interval_unreliable",
            f"The 95 % interval of σ (ν = {dof_sigma:.3g}) may not hold the true σ: "
            f"{_pct(slow_share)} of the error variance is at periods longer than "
            f"{long_period:.4g} s (half the record), yet the error's correlation as this "
            f"record shows it lasts only {tau:.3g} s: the record holds too little of the "
            "drift for ν to count it, so σ and its interval may be low. Record longer, or "
            "find the drift's cause.",
            pct=100.0 * slow_share,
            period_s=float(long_period),
            dof_sigma=float(dof_sigma),
            tau_s=float(tau),
            centring_loss_pct=100.0 * float(interval["centring_loss"]),
        )
    if motion_band_given is not None and tuple(motion_band) != tuple(motion_band_given):
        say(
            "motion_band_widened",
            f"The given motion band {motion_band_given[0]:.4g}–{motion_band_given[1]:.4g} Hz "
            f"was widened to {motion_band[0]:.4g}–{motion_band[1]:.4g} Hz "
            f"({_BAND_WIDEN_CELLS:g} × the {resolution_hz:.3g} Hz resolution each side) so "
            "that the estimate's leakage from the motion is not counted as drift or noise.",
            given_lo_hz=float(motion_band_given[0]),
            given_hi_hz=float(motion_band_given[1]),
            lo_hz=float(motion_band[0]),
            hi_hz=float(motion_band[1]),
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
            pct=100.0 * slow / variance,
            resolution_hz=float(resolution_hz),
            period_s=float(1 / resolution_hz),
        )
    if sigma > 0 and abs(mean) > sigma:
        say(
            "mean_dominates",
            f"The mean (systematic) error {mean:.3g}° exceeds σ {sigma:.3g}°: "
            f"RMS = {math.hypot(mean, sigma):.3g}° is dominated by it; check the zero alignment.",
            mean_deg=float(mean),
            sigma_deg=float(sigma),
            rms_deg=float(math.hypot(mean, sigma)),
        )
    if user_band is not None:
        say(
            "user_band",
            f"σ in {user_band.f1:.3g}–{user_band.f2:.3g} Hz is {user_band.sigma:.3g}° "
            f"({_pct(user_band.fraction)} of the error variance).",
            f1_hz=float(user_band.f1),
            f2_hz=float(user_band.f2),
            band_sigma_deg=float(user_band.sigma),
            pct=100.0 * user_band.fraction,
        )
    return out


def _pct(v: float) -> str:
    return f"{100.0 * v:.0f} %"
