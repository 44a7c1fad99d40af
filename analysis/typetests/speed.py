"""Speed error of a gyro-compass and a check of the device's correction for it.

A gyro-compass settles on the meridian of the combined rotation of the Earth and the ship's
motion over it; its north is deflected by the *speed error*
``tan δ = V cos C / (R Ω cos φ + V sin C)``, with ``R Ω = 900 kn`` (the Earth's surface speed
at the equator, 2π·3440 nmi / 23.93 h). To first order ``δ ≈ V cos C/(900 cos φ)`` rad, i.e.

    δ ≈ V·cos C / (15.7·cos φ)  degrees                                           (S1)

V in knots, C the course, φ the latitude. On northerly courses the uncorrected compass reads
high ("error west, compass best"). ISO 22090-1:2002 5.3.3: the residual after correction at
20 kn within ±0.35°·sec φ; IMO A.821(19) Annex 4.2.3: ±0.25°·sec φ at 70 kn.

References
----------
.. [1] N. Bowditch, "The American Practical Navigator", NGA Pub. 9, 2019 ed., ch. 6
   (gyro speed error).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from analysis.typetests import presets
from analysis.typetests._common import (
    Check,
    ResultMixin,
    TypeTestError,
    check_series,
    heading_error,
    judge,
)

__all__ = ["SpeedCorrectionResult", "speed_correction", "speed_error_deg"]

#: The Earth's surface speed at the equator, kn: 2π·3440.065 nmi per sidereal day.
EARTH_SURFACE_KN = 2 * math.pi * 3440.065 / (86164.0905 / 3600.0)
#: The divisor of (S1) as the standards' literature writes it: ``≈ RΩ·π/180`` with RΩ ≈ 900 kn.
FORMULA_DIVISOR = 15.7
_BATCHES = 10


def speed_error_deg(speed_kn, course_deg, latitude_deg, *, exact: bool = False):
    """The speed error δ of an uncorrected gyro-compass, deg (positive: reads high).

    Parameters
    ----------
    speed_kn, course_deg, latitude_deg : float or array_like
        V (kn), C (deg true), φ (deg).
    exact : bool
        ``atan(V cos C/(RΩ cos φ + V sin C))`` instead of (S1).

    Returns
    -------
    float or ndarray
        (S1): ``V cos C/(15.7 cos φ)`` (15.7 ≈ ``RΩ·π/180``); `exact` uses RΩ = 903.07 kn
        (sidereal day), which differs from (S1) by under 0.5 % plus the ``V sin C`` term.

    Examples
    --------
    >>> round(speed_error_deg(20.0, 0.0, 60.0), 3)
    2.548
    """
    v = np.asarray(speed_kn, dtype=float)
    c = np.deg2rad(np.asarray(course_deg, dtype=float))
    p = np.deg2rad(np.asarray(latitude_deg, dtype=float))
    if exact:
        d = np.rad2deg(np.arctan2(v * np.cos(c), EARTH_SURFACE_KN * np.cos(p) + v * np.sin(c)))
    else:
        d = v * np.cos(c) / (FORMULA_DIVISOR * np.cos(p))
    return float(d) if d.ndim == 0 else d


@dataclass(frozen=True)
class SpeedCorrectionResult(ResultMixin):
    """A gyro's correction for speed error against (S1).

    Attributes
    ----------
    formula_deg : float
        δ of (S1) at the run's speed, course and latitude, deg.
    mean_error_deg : float
        Mean of ``y − x`` over the run, deg.
    residual_deg : float
        What the correction left: ``mean_error`` for a device that corrects itself,
        ``mean_error − δ`` when the correction is applied here (``corrected=False``), deg.
    remaining_share : float or None
        ``mean_error/δ``: 0 for a perfect correction, 1 for none (None when δ = 0).
    U_deg : float
        ``2·s_batch/√10``: batch means of ten equal parts of the run (they hold the slow
        error's correlation, which a per-sample standard error would not).
    check : Check
    verdict : str
    preset : str
    """

    formula_deg: float
    mean_error_deg: float
    residual_deg: float
    remaining_share: float | None
    U_deg: float
    check: Check
    verdict: str
    preset: str


def speed_correction(
    reference,
    device,
    *,
    speed_kn: float,
    course_deg: float,
    latitude_deg: float,
    corrected: bool = True,
    preset: str | None = None,
    rule: str = "simple",
) -> SpeedCorrectionResult:
    """Compare a gyro's steady-course error with the speed error formula (S1).

    Parameters
    ----------
    reference, device : array_like
        True heading (e.g. a GNSS/INS) and gyro heading on a steady course, deg.
    speed_kn, course_deg, latitude_deg : float
    corrected : bool
        True: the device corrects its output itself (its mean error is the residual);
        False: its output is uncorrected and (S1) is applied here.
    preset : {"iso22090-1", "a821-hsc"}, optional
    rule : {"simple", "guarded", "non_binary"}

    Raises
    ------
    TypeTestError
        ``record_too_short`` (< 20 samples), ``latitude_required``, ``not_same_length``,
        ``not_finite``.
    """
    x, y = check_series(reference, device, min_n=2 * _BATCHES)
    lim = presets.limits("speed_error", preset)["residual_speed_error"]
    limit = lim.value_at(latitude_deg=latitude_deg)
    d = float(speed_error_deg(speed_kn, course_deg, latitude_deg))
    e = heading_error(x, y)
    m = float(np.mean(e))
    resid = m if corrected else m - d
    batches = np.array([b.mean() for b in np.array_split(e, _BATCHES)])
    U = float(2 * np.std(batches, ddof=1) / math.sqrt(_BATCHES))
    if not math.isfinite(limit):
        raise TypeTestError("no finite limit", code="latitude_required", params={})
    chk = judge("residual_speed_error", abs(resid), limit, U=U, rule=rule, source=lim.source())
    return SpeedCorrectionResult(
        formula_deg=d,
        mean_error_deg=m,
        residual_deg=resid,
        remaining_share=(m / d) if d != 0 else None,
        U_deg=U,
        check=chk,
        verdict=chk.verdict,
        preset=preset or presets.default_preset("speed_error"),
    )
