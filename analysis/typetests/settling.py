"""Settling of a gyro-compass: settling time, settle point heading, its error and RMS.

Definitions (ISO 22090-1:2002 3.10–3.12; IMO A.821(19) Annex 4.1): the compass is *settled*
when three readings taken 30 min apart lie within a band of 0.7°; the *settling time* runs
from switch-on to the third of those readings (≤ 6 h up to 70° latitude). The *settle point
heading* is the mean of ten readings at 20-min intervals after the compass has settled; its
difference from the true heading is the *settle point error* (≤ ±0.75°·sec φ), and the RMS
of the ten readings about it shall be < 0.25°·sec φ. The settle point of one run-up shall
repeat that of another within 0.25°·sec φ (A.821 4.1.3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from analysis.typetests import presets
from analysis.typetests._common import (
    NOT_TESTED,
    Check,
    ResultMixin,
    TypeTestError,
    check_rate,
    check_series,
    judge,
    overall,
    unwrap_deg,
)

__all__ = ["RepeatabilityResult", "SettlingResult", "settle_point_repeatability", "settling"]

READING_INTERVAL_S = 1800.0
SETTLE_INTERVAL_S = 1200.0
N_SETTLE_READINGS = 10


@dataclass(frozen=True)
class SettlingResult(ResultMixin):
    """Settling of one run-up.

    Attributes
    ----------
    settled : bool
        Three readings 30 min apart were found within the band.
    settling_time_s : float or None
        Switch-on to the third reading, s.
    readings_at_s : tuple of float
        Times of the three readings, s from switch-on.
    band_deg : float or None
        Spread (max − min) of those readings, deg.
    settle_point_deg : float or None
        Mean of the ten readings at 20-min intervals from the third reading on, deg [0, 360).
    settle_readings_deg : tuple of float
        Those ten readings, deg.
    settle_point_error_deg : float or None
        Settle point − true heading (wrapped), deg; None without a true heading.
    rms_deg : float or None
        RMS of the ten readings about the settle point, deg.
    U_settle_point_deg : float or None
        ``2·√(s²/10 + u_true²)``: the mean's standard error and the true heading's u.
    latitude_deg : float
    checks : tuple of Check
        ``settling_time``, ``settle_point_error``, ``settle_rms``.
    verdict : str
    preset : str
    """

    settled: bool
    settling_time_s: float | None
    readings_at_s: tuple[float, ...]
    band_deg: float | None
    settle_point_deg: float | None
    settle_readings_deg: tuple[float, ...]
    settle_point_error_deg: float | None
    rms_deg: float | None
    U_settle_point_deg: float | None
    latitude_deg: float
    checks: tuple[Check, ...]
    verdict: str
    preset: str


def _reading(h, fs, t_s, window_s):
    i = round(t_s * fs)
    if window_s <= 0:
        return float(h[i])
    k = max(0, round(window_s * fs / 2))
    return float(np.mean(h[max(0, i - k) : i + k + 1]))


def settling(
    heading,
    fs: float,
    *,
    latitude_deg: float,
    true_heading_deg: float | None = None,
    u_true_deg: float = 0.0,
    preset: str | None = None,
    rule: str = "simple",
    reading_window_s: float = 0.0,
) -> SettlingResult:
    """Settling time and settle point of a gyro-compass from a record starting at switch-on.

    Parameters
    ----------
    heading : array_like
        The gyro's heading from switch-on (t = 0) with the compass level and stationary, deg.
    fs : float
        Sample rate, Hz.
    latitude_deg : float
        φ of the test (the limits scale with sec φ).
    true_heading_deg : float, optional
        The true heading of the lubber line; without it no settle point error is checked.
    u_true_deg : float
        Standard uncertainty of the true heading, deg.
    preset : {"a821", "iso22090-1"}, optional
    rule : {"simple", "guarded", "non_binary"}
    reading_window_s : float
        A reading is the mean over this window centred on its time (0: the sample).

    Returns
    -------
    SettlingResult

    Raises
    ------
    TypeTestError
        ``record_too_short``: the record has not settled and is shorter than the settling
        limit (it cannot fail yet), or holds less than 1 h; ``latitude_required``;
        ``not_finite``, ``bad_rate``.

    Notes
    -----
    Every sample is tried as the first reading (the standard does not fix when readings
    start), so the settling time is the earliest ``t + 60 min`` with
    ``max − min`` of ``h(t), h(t + 30 min), h(t + 60 min)`` ≤ 0.7°. For
    ``h = ψ + e₀e^{−t/T}``: ``t = T·ln(e₀(1 − e^{−3600/T})/0.7) + 3600`` s.
    """
    fs = check_rate(fs)
    (h,) = check_series(heading, names=("heading",))
    h = unwrap_deg(h)
    lims = presets.limits("settling", preset)
    band_lim = lims["settle_band"].value_at()
    tl, sl, rl = lims["settling_time"], lims["settle_point_error"], lims["settle_rms"]
    lim_spe = sl.value_at(latitude_deg=latitude_deg)
    lim_rms = rl.value_at(latitude_deg=latitude_deg)
    m = round(READING_INTERVAL_S * fs)
    duration = (h.size - 1) / fs
    if h.size <= 2 * m:
        raise TypeTestError(
            f"the record lasts {duration / 3600:.2f} h: three readings 30 min apart need 1 h",
            code="record_too_short",
            params={"duration_s": duration, "required_s": 2 * READING_INTERVAL_S},
        )
    r = np.stack([h[: h.size - 2 * m], h[m : h.size - m], h[2 * m :]])
    if reading_window_s > 0:
        k = max(1, round(reading_window_s * fs))
        sm = np.convolve(h, np.ones(k) / k, mode="same")
        r = np.stack([sm[: h.size - 2 * m], sm[m : h.size - m], sm[2 * m :]])
    spread = r.max(axis=0) - r.min(axis=0)
    ok = np.flatnonzero(spread <= band_lim + 1e-12)
    tag = preset or presets.default_preset("settling")
    if ok.size == 0:
        limit_s = tl.value_at()
        if duration < limit_s:
            raise TypeTestError(
                f"not settled within the record's {duration / 3600:.2f} h, shorter than the "
                f"{limit_s / 3600:g} h limit: the test cannot be decided",
                code="record_too_short",
                params={"duration_s": duration, "required_s": limit_s},
            )
        fail = Check(
            "settling_time",
            duration,
            "s",
            limit_s,
            "max",
            None,
            rule,
            limit_s,
            None,
            "fail",
            tl.source(),
        )
        return SettlingResult(
            False,
            None,
            (),
            None,
            None,
            (),
            None,
            None,
            None,
            float(latitude_deg),
            (fail,),
            "fail",
            tag,
        )
    i = int(ok[0])
    t_set = (i + 2 * m) / fs
    band = float(spread[i])
    checks = [judge("settling_time", t_set, tl.value_at(), unit="s", source=tl.source())]
    t_last = t_set + (N_SETTLE_READINGS - 1) * SETTLE_INTERVAL_S
    sp = err = rms = U = None
    readings: tuple[float, ...] = ()
    if t_last <= duration + 0.5 / fs:
        rr = np.array(
            [
                _reading(h, fs, t_set + k * SETTLE_INTERVAL_S, reading_window_s)
                for k in range(N_SETTLE_READINGS)
            ]
        )
        readings = tuple(float(v) for v in np.mod(rr, 360.0))
        spu = float(np.mean(rr))
        sp = float(np.mod(spu, 360.0))
        rms = float(np.sqrt(np.mean((rr - spu) ** 2)))
        s = float(np.std(rr, ddof=1))
        U = 2.0 * math.sqrt(s * s / N_SETTLE_READINGS + u_true_deg**2)
        if true_heading_deg is not None:
            err = float((spu - true_heading_deg + 180.0) % 360.0 - 180.0)
        checks.append(
            judge(
                "settle_point_error",
                abs(err) if err is not None else math.nan,
                lim_spe if err is not None else None,
                U=U,
                rule=rule,
                source=sl.source(),
            )
        )
        checks.append(judge("settle_rms", rms, lim_rms, source=rl.source()))
    else:
        for name, lim, src in (("settle_point_error", lim_spe, sl), ("settle_rms", lim_rms, rl)):
            checks.append(
                Check(
                    name,
                    math.nan,
                    "deg",
                    lim,
                    "max",
                    None,
                    rule,
                    None,
                    None,
                    NOT_TESTED,
                    src.source(),
                )
            )
    return SettlingResult(
        settled=True,
        settling_time_s=t_set,
        readings_at_s=(i / fs, (i + m) / fs, t_set),
        band_deg=band,
        settle_point_deg=sp,
        settle_readings_deg=readings,
        settle_point_error_deg=err,
        rms_deg=rms,
        U_settle_point_deg=U,
        latitude_deg=float(latitude_deg),
        checks=tuple(checks),
        verdict=overall(checks),
        preset=tag,
    )


@dataclass(frozen=True)
class RepeatabilityResult(ResultMixin):
    """Run-up to run-up repeatability of the settle point.

    Attributes
    ----------
    settle_points_deg : tuple of float
    spread_deg : float
        Largest difference between two run-ups' settle points (max − min, wrapped), deg.
    check : Check
    verdict : str
    preset : str
    """

    settle_points_deg: tuple[float, ...]
    spread_deg: float
    check: Check
    verdict: str
    preset: str


def settle_point_repeatability(
    settle_points_deg,
    *,
    latitude_deg: float,
    preset: str | None = None,
    rule: str = "simple",
    U_deg: float | None = None,
) -> RepeatabilityResult:
    """Whether the settle points of several run-ups agree within 0.25°·sec φ.

    Parameters
    ----------
    settle_points_deg : sequence of float or SettlingResult
        Two or more settle point headings, deg (or settling results that have one).
    latitude_deg : float
    preset, rule
        As :func:`settling`.
    U_deg : float, optional
        Expanded uncertainty of the spread (e.g. √2 × a settle point's U).

    Raises
    ------
    TypeTestError
        ``too_few_runups``: fewer than two settle points.
    """
    pts = [getattr(p, "settle_point_deg", p) for p in settle_points_deg]
    pts = [float(p) for p in pts if p is not None]
    if len(pts) < 2:
        raise TypeTestError(
            f"{len(pts)} settle point(s): repeatability needs two run-ups or more",
            code="too_few_runups",
            params={"n": len(pts)},
        )
    rel = unwrap_deg(np.array(pts))
    spread = float(rel.max() - rel.min())
    lim = presets.limits("settling", preset)["repeatability"]
    chk = judge(
        "repeatability",
        spread,
        lim.value_at(latitude_deg=latitude_deg),
        U=U_deg,
        rule=rule,
        source=lim.source(),
    )
    return RepeatabilityResult(
        tuple(pts), spread, chk, chk.verdict, preset or presets.default_preset("settling")
    )
