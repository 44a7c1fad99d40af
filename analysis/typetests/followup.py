"""Follow-up error on turntable ramps and the transient of a rapid course change.

Follow-up error (ISO 22090-1:2002 3.9, 5.3.4; MSC.116(73)): the error caused by the delay
between a heading and the output — on a plateau of constant rate ω the device's error
``ε = y − x`` less its static offset ``b`` (the mean error at rest). A device that is its
input delayed by τ has ``ε − b = −ω·τ`` once the plateau has lasted τ. The limit depends on
the rate: ±0.5° up to 10°/s, ±1.5° at 10–20°/s.

Rapid course change (ISO 22090-1 5.3.3: 180° at up to 20°/s, ±4.5° at 20 kn; IMO A.821(19)
Annex 4.2.3: ±3° for high-speed craft): the largest ``|ε − b|`` from the start of the turn
to the end of the record.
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
    judge,
    pair_series,
    runs,
    unwrap_deg,
)

__all__ = ["CourseChangeResult", "FollowUpResult", "course_change", "follow_up"]

#: |rate| below this (°/s) is "at rest": the static offset is the mean error there.
REST_RATE_DPS = 0.05
#: A plateau must hold its rate this long, s.
MIN_PLATEAU_S = 1.0


def _offset(e, rate, mask=None) -> tuple[float, int]:
    rest = np.abs(rate) < REST_RATE_DPS
    if mask is not None:
        rest &= mask
    if rest.sum() < 3:
        return 0.0, 0
    return float(np.mean(e[rest])), int(rest.sum())


def _resolution_u2(resolution_ref: float, resolution_dev: float) -> float:
    # Each reading rounds to its step: rectangular ±q/2, u² = q²/12 (GUM 4.3.7).
    return (resolution_ref**2 + resolution_dev**2) / 12.0


@dataclass(frozen=True)
class FollowUpResult(ResultMixin):
    """Follow-up error at one rate.

    Attributes
    ----------
    rate_dps : float
        The rate asked for, °/s.
    plateau_rate_dps : float
        Mean |rate| of the reference on the plateau, °/s.
    plateau_s : float
        Time on the plateau, s.
    follow_up_error_deg : float
        ``max |ε − b|`` on the plateau, deg.
    mean_error_deg : float
        Mean of ``ε − b`` on the plateau, signed (negative: the device lags), deg.
    lag_s : float
        ``−mean(ε − b)/ω`` with the signed rate: the device's delay if it is one, s.
    offset_deg : float
        Static offset b, deg (0 when the record has no time at rest).
    U_deg : float
        Expanded uncertainty (k = 2) of the follow-up error:
        ``2·√(q_x²/12 + q_y²/12 + s²)``, s the standard deviation of ``ε`` on the plateau.
    check : Check
    verdict : str
    preset : str
    """

    rate_dps: float
    plateau_rate_dps: float
    plateau_s: float
    follow_up_error_deg: float
    mean_error_deg: float
    lag_s: float
    offset_deg: float
    U_deg: float
    check: Check
    verdict: str
    preset: str


def follow_up(
    reference,
    device,
    fs: float,
    *,
    rate_dps: float,
    preset: str | None = None,
    rule: str = "simple",
    tolerance: float = 0.05,
    resolution_ref_deg: float = 0.0,
    resolution_dev_deg: float = 0.0,
    offset_deg: float | None = None,
) -> FollowUpResult:
    """Follow-up error of a heading device on a turntable plateau at `rate_dps`.

    Parameters
    ----------
    reference, device : array_like
        Turntable (x) and device (y) headings, deg, sampled together.
    fs : float
        Sample rate, Hz.
    rate_dps : float
        The plateau's rate, °/s (either sense).
    preset : str, optional
        :data:`analysis.typetests.presets.PRESETS` ``("follow_up", …)``; the limit is the one
        whose rate band holds `rate_dps`.
    rule : {"simple", "guarded", "non_binary"}
        ILAC-G8 rule.
    tolerance : float
        The plateau: runs of at least 1 s of samples whose |rate| is within
        ``tolerance·rate_dps`` of it (a ramp passing through the band on its way to a
        higher rate is not a plateau).
    resolution_ref_deg, resolution_dev_deg : float
        Steps of the two readings, deg (their rounding enters U).
    offset_deg : float, optional
        The static offset b; by default the mean error at rest (|rate| < 0.05°/s).

    Returns
    -------
    FollowUpResult

    Raises
    ------
    TypeTestError
        ``rate_not_reached``: under 1 s of the record within tolerance of the rate (the
        message gives the highest rate found); ``rate_out_of_range``: no limit for the rate;
        ``not_same_length``, ``not_finite``, ``record_too_short``, ``bad_rate``.

    Notes
    -----
    The rate is ``dx/dt`` of the unwrapped reference by central differences. A device
    delayed by τ on a plateau at ω entered with acceleration α: ``|ε − b|`` grows to ω·τ
    within τ of the plateau's start and stays there, so the maximum is ω·τ.

    Examples
    --------
    >>> from analysis.simulate_typetests import turntable_ramps, latency_device
    >>> t, x, y = latency_device(turntable_ramps([10.0]), 50.0, latency_s=0.02)
    >>> r = follow_up(x, y, 50.0, rate_dps=10.0)
    >>> round(r.follow_up_error_deg, 3), r.verdict
    (0.2, 'pass')
    """
    fs, x, _, e, w = pair_series(reference, device, fs)
    if not (math.isfinite(rate_dps) and rate_dps > 0):
        raise TypeTestError(
            f"rate must be a positive number of °/s, got {rate_dps!r}",
            code="bad_rate",
            params={"rate_dps": rate_dps},
        )
    lim = _follow_limit(preset, rate_dps)
    near = np.abs(np.abs(w) - rate_dps) <= tolerance * rate_dps
    on = np.zeros(x.size, bool)
    for a, b2 in runs(near, math.ceil(MIN_PLATEAU_S * fs)):
        on[a:b2] = True
    if not on.any():
        raise TypeTestError(
            f"the turntable never holds {rate_dps:g}°/s (±{100 * tolerance:g} %) for "
            f"{MIN_PLATEAU_S:g} s: its highest rate is {float(np.max(np.abs(w))):.3g}°/s",
            code="rate_not_reached",
            params={"rate_dps": rate_dps, "max_rate_dps": float(np.max(np.abs(w)))},
        )
    b = _offset(e, w)[0] if offset_deg is None else float(offset_deg)
    d = e[on] - b
    fue = float(np.max(np.abs(d)))
    mean = float(np.mean(d))
    lag = float(-np.mean(d * np.sign(w[on])) / np.mean(np.abs(w[on])))
    s = float(np.std(e[on], ddof=1)) if on.sum() > 1 else 0.0
    U = 2.0 * math.sqrt(_resolution_u2(resolution_ref_deg, resolution_dev_deg) + s * s)
    chk = judge("follow_up_error", fue, lim.value_at(), U=U, rule=rule, source=lim.source())
    return FollowUpResult(
        rate_dps=float(rate_dps),
        plateau_rate_dps=float(np.mean(np.abs(w[on]))),
        plateau_s=float(on.sum() / fs),
        follow_up_error_deg=fue,
        mean_error_deg=mean,
        lag_s=lag,
        offset_deg=b,
        U_deg=U,
        check=chk,
        verdict=chk.verdict,
        preset=preset or presets.default_preset("follow_up"),
    )


def _follow_limit(preset, rate_dps) -> presets.Limit:
    lims = presets.limits("follow_up", preset)
    for lim in lims.values():
        lo, hi = lim.rate_band_dps or (0.0, math.inf)
        if lo <= rate_dps <= hi * (1 + 1e-9):
            return lim
    raise TypeTestError(
        f"no follow-up limit for {rate_dps:g}°/s in this preset (rates up to "
        f"{max((lm.rate_band_dps or (0, 0))[1] for lm in lims.values()):g}°/s)",
        code="rate_out_of_range",
        params={"rate_dps": rate_dps},
    )


@dataclass(frozen=True)
class CourseChangeResult(ResultMixin):
    """The transient of a rapid course change.

    Attributes
    ----------
    turn_deg : float
        Signed heading change of the reference over the turn, deg.
    peak_rate_dps : float
        Largest |rate| of the reference, °/s.
    turn_start_s, turn_end_s : float
        First and last sample with |rate| ≥ 0.05°/s, s from the record's start.
    transient_error_deg : float
        ``max |ε − b|`` from the turn's start to the end of the record, deg.
    transient_at_s : float
        When it occurred, s.
    offset_deg : float
        b: the mean error at rest before the turn (0 without rest), deg.
    residual_deg : float
        Mean ``ε − b`` over the last 10 % of the record (a heading step the turn left), deg.
    U_deg : float
        ``2·√(q_x²/12 + q_y²/12 + s_b²)``, s_b the standard deviation of ε at rest.
    checks : tuple of Check
        ``transient_error`` and ``turn_rate`` (the bench kept within the test's rate).
    verdict : str
    preset : str
    """

    turn_deg: float
    peak_rate_dps: float
    turn_start_s: float
    turn_end_s: float
    transient_error_deg: float
    transient_at_s: float
    offset_deg: float
    residual_deg: float
    U_deg: float
    checks: tuple[Check, ...]
    verdict: str
    preset: str


def course_change(
    reference,
    device,
    fs: float,
    *,
    preset: str | None = None,
    rule: str = "simple",
    min_turn_deg: float = 170.0,
    resolution_ref_deg: float = 0.0,
    resolution_dev_deg: float = 0.0,
) -> CourseChangeResult:
    """Transient error of a device through a rapid course change (180° at up to 20°/s).

    Parameters
    ----------
    reference, device : array_like
        Turntable and device headings, deg.
    fs : float
        Sample rate, Hz.
    preset : str, optional
        ``"iso22090-1"`` (±4.5°, 5.3.3) or ``"a821-hsc"`` (±3°, Annex 4.2.3).
    rule : {"simple", "guarded", "non_binary"}
    min_turn_deg : float
        The reference must turn at least this far, deg.
    resolution_ref_deg, resolution_dev_deg : float
        Reading steps, deg.

    Returns
    -------
    CourseChangeResult

    Raises
    ------
    TypeTestError
        ``no_course_change``: the reference turns less than `min_turn_deg`;
        ``not_same_length``, ``not_finite``, ``record_too_short``, ``bad_rate``.

    Notes
    -----
    A device delayed by τ through a turn at ω has a transient ``ω·τ``; a first-order device
    with time constant T held at ω for ≫ T has ``ω·T``.
    """
    fs, x, _, e, w = pair_series(reference, device, fs)
    lims = presets.limits("course_change", preset)
    xu = unwrap_deg(x)
    moving = np.flatnonzero(np.abs(w) >= REST_RATE_DPS)
    turn = float(xu[moving[-1]] - xu[moving[0]]) if moving.size else 0.0
    if abs(turn) < min_turn_deg:
        raise TypeTestError(
            f"the reference turns {abs(turn):.1f}°: a course change test needs at least "
            f"{min_turn_deg:g}°",
            code="no_course_change",
            params={"turn_deg": abs(turn), "min_turn_deg": min_turn_deg},
        )
    i0, i1 = int(moving[0]), int(moving[-1])
    before = np.zeros(x.size, bool)
    before[:i0] = True
    b, nb = _offset(e, w, before)
    s_b = float(np.std(e[:i0], ddof=1)) if nb > 2 else 0.0
    d = e[i0:] - b
    k = int(np.argmax(np.abs(d)))
    tail = max(1, x.size // 10)
    # the bench's rate to 1e-6 °/s: a program at exactly 20°/s is not "over" by rounding
    peak = round(float(np.max(np.abs(w))), 6)
    U = 2.0 * math.sqrt(_resolution_u2(resolution_ref_deg, resolution_dev_deg) + s_b * s_b)
    lt, lr = lims["transient_error"], lims["turn_rate"]
    checks = (
        judge(
            "transient_error",
            float(np.abs(d[k])),
            lt.value_at(),
            U=U,
            rule=rule,
            source=lt.source(),
        ),
        judge("turn_rate", peak, lr.value_at(), unit="deg/s", source=lr.source()),
    )
    return CourseChangeResult(
        turn_deg=turn,
        peak_rate_dps=peak,
        turn_start_s=i0 / fs,
        turn_end_s=i1 / fs,
        transient_error_deg=float(np.abs(d[k])),
        transient_at_s=(i0 + k) / fs,
        offset_deg=b,
        residual_deg=float(np.mean(e[-tail:] - b)),
        U_deg=U,
        **presets.outcome("course_change", preset, checks),
    )
