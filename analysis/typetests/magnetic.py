"""Magnetic compass tests: swirl, card settling after a 90° deflection, friction error.

ISO 25862 (clause numbers of ISO/DIS 25862:2006, a draft): swirl error 4.5.4 — the bowl
rotated at a uniform 6°/s through 180°, the card's deflection from the magnetic meridian
then within ``(108/H)°`` (H the horizontal field in µT, as the issue states the limit);
friction error 4.5.3 — a card deflected to one side and then the other shall come back to
within ``(3/H)°`` (class A; ``9/H`` class B) of its original position. Card settling
(ISO 22090-2:2014, limit in its 5.6): the card deflected 90°, held at least 10 s and
released; the time to return finally within 1° of the meridian, the mean over both sides.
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
    check_rate,
    check_series,
    heading_error,
    judge,
    turn_rate,
    unwrap_deg,
)

__all__ = [
    "CardSettlingResult",
    "FrictionResult",
    "SwirlResult",
    "card_settling",
    "friction_error",
    "friction_from_releases",
    "swirl",
]

#: A friction record starts at rest: at least this long before the deflection, s.
MIN_REST_BEFORE_S = 5.0
#: The deflection starts where the card first leaves its starting reading by this much, deg.
DEFLECTION_START_DEG = 5.0

REST_RATE_DPS = 0.05


@dataclass(frozen=True)
class SwirlResult(ResultMixin):
    """Swirl of a liquid compass.

    Attributes
    ----------
    rate_dps : float
        Mean |rate| of the bowl while it turned at (within 10 % of) its peak rate, °/s.
    turn_deg : float
        How far the bowl turned, deg.
    swirl_error_deg : float
        ``|ε − b|`` when the bowl has turned 180° (the clause's reading), deg.
    max_deflection_deg : float
        ``max |ε − b|`` from the start of the rotation to the end of the record, deg.
    offset_deg : float
        b: the mean error before the rotation, deg.
    field_ut : float
    U_deg : float
        ``2·√(q_x²/12 + q_y²/12 + s_b²)``.
    check : Check
    verdict : str
    preset : str
    """

    rate_dps: float
    turn_deg: float
    swirl_error_deg: float
    max_deflection_deg: float
    offset_deg: float
    field_ut: float
    U_deg: float
    check: Check
    verdict: str
    preset: str


def swirl(
    reference,
    device,
    fs: float,
    *,
    field_ut: float,
    rate_dps: float = 6.0,
    turn_deg: float = 180.0,
    rate_tolerance: float = 0.1,
    preset: str | None = None,
    rule: str = "simple",
    resolution_ref_deg: float = 0.0,
    resolution_dev_deg: float = 0.0,
) -> SwirlResult:
    """Swirl error: the card's deflection once the bowl has turned `turn_deg` at `rate_dps`.

    Parameters
    ----------
    reference, device : array_like
        The bowl's magnetic heading (turntable) and the card reading, deg.
    fs : float
        Sample rate, Hz.
    field_ut : float
        Horizontal component H of the field at the compass, µT.
    rate_dps, turn_deg : float
        The test's uniform rate and angle (6°/s through 180°).
    rate_tolerance : float
        The bowl's peak rate must lie within this fraction of `rate_dps`.
    preset : {"iso25862-a"}, optional
    rule : {"simple", "guarded", "non_binary"}
    resolution_ref_deg, resolution_dev_deg : float
        Reading steps, deg.

    Returns
    -------
    SwirlResult

    Raises
    ------
    TypeTestError
        ``rate_not_reached`` (peak rate off by more than the tolerance),
        ``no_course_change`` (the bowl turns less than `turn_deg` − 1°), ``field_required``,
        ``not_same_length``, ``not_finite``, ``record_too_short``, ``bad_rate``.
    """
    fs = check_rate(fs)
    x, y = check_series(reference, device)
    lim = presets.limits("swirl", preset)["swirl_error"]
    limit = lim.value_at(field_ut=field_ut)
    w = turn_rate(x, fs)
    peak = float(np.max(np.abs(w)))
    if abs(peak - rate_dps) > rate_tolerance * rate_dps:
        raise TypeTestError(
            f"the bowl's peak rate is {peak:.3g}°/s: the swirl test turns it at {rate_dps:g}°/s "
            f"(±{100 * rate_tolerance:g} %)",
            code="rate_not_reached",
            params={"rate_dps": rate_dps, "max_rate_dps": peak},
        )
    xu = unwrap_deg(x)
    moving = np.flatnonzero(np.abs(w) >= REST_RATE_DPS)
    i0 = int(moving[0])
    turned = np.abs(xu - xu[i0])
    if turned.max() < turn_deg - 1.0:
        raise TypeTestError(
            f"the bowl turns {turned.max():.1f}°: the swirl test turns it {turn_deg:g}°",
            code="no_course_change",
            params={"turn_deg": float(turned.max()), "min_turn_deg": turn_deg},
        )
    e = heading_error(x, y)
    b = float(np.mean(e[:i0])) if i0 >= 3 else 0.0
    s_b = float(np.std(e[:i0], ddof=1)) if i0 >= 3 else 0.0
    k = (
        int(np.argmax(turned >= turn_deg - 1e-6))
        if turned.max() >= turn_deg
        else int(np.argmax(turned))
    )
    d = np.abs(e - b)
    U = 2.0 * math.sqrt((resolution_ref_deg**2 + resolution_dev_deg**2) / 12.0 + s_b * s_b)
    chk = judge("swirl_error", float(d[k]), limit, U=U, rule=rule, source=lim.source())
    at_rate = np.abs(np.abs(w) - peak) <= rate_tolerance * peak
    return SwirlResult(
        rate_dps=float(np.mean(np.abs(w[at_rate]))),
        turn_deg=float(turned.max()),
        swirl_error_deg=float(d[k]),
        max_deflection_deg=float(d[i0:].max()),
        offset_deg=b,
        field_ut=float(field_ut),
        U_deg=U,
        check=chk,
        verdict=chk.verdict,
        preset=preset or presets.default_preset("swirl"),
    )


@dataclass(frozen=True)
class CardSettlingResult(ResultMixin):
    """Card settling after a deflection.

    Attributes
    ----------
    settling_time_s : float
        Release to the last time the card is more than `band_deg` off its rest, s (the mean
        over the records given).
    times_s : tuple of float
        Each record's settling time (one per side), s.
    deflection_deg : tuple of float
        The deflection at release of each record, deg.
    overshoot_deg : tuple of float
        Largest swing past the rest on the other side, deg.
    rest_deg : tuple of float
        The rest position (mean over the last 10 % of each record), deg.
    band_deg : float
    U_s : float
        ``2·√(1/(12 fs²) + (Δt_band)²)``: the sample spacing and the time the card takes
        to cross the band's width of uncertainty (the rest's standard error over the card's
        speed there).
    check : Check
    verdict : str
    preset : str
    """

    settling_time_s: float
    times_s: tuple[float, ...]
    deflection_deg: tuple[float, ...]
    overshoot_deg: tuple[float, ...]
    rest_deg: tuple[float, ...]
    band_deg: float
    U_s: float
    check: Check
    verdict: str
    preset: str


def _one_release(h, fs, band_deg, min_deflection_deg):
    hu = unwrap_deg(h)
    tail = max(3, hu.size // 10)
    rest = float(np.mean(hu[-tail:]))
    d = hu - rest
    s_rest = float(np.std(hu[-tail:], ddof=1)) / math.sqrt(tail)
    k0 = int(np.argmax(np.abs(d)))
    if abs(d[k0]) < min_deflection_deg:
        raise TypeTestError(
            f"the card is deflected {abs(d[k0]):.1f}° at most: the test deflects it "
            f"{min_deflection_deg:g}° or more",
            code="no_deflection",
            params={"deflection_deg": float(abs(d[k0])), "min_deg": min_deflection_deg},
        )
    # release: the last sample of the hold at the largest deflection
    held = np.abs(d - d[k0]) <= 0.05
    k = k0
    while k + 1 < d.size and held[k + 1]:
        k += 1
    out = np.flatnonzero(np.abs(d[k:]) > band_deg)
    if out.size and out[-1] + k >= d.size - tail:
        raise TypeTestError(
            "the card has not settled within the band before the record's last tenth",
            code="not_settled",
            params={"band_deg": band_deg},
        )
    j = k + (int(out[-1]) if out.size else 0)
    # interpolate the crossing of the band between j and j + 1
    a, b2 = abs(d[j]), abs(d[j + 1])
    frac = (a - band_deg) / (a - b2) if a != b2 else 0.0
    t = (j - k + frac) / fs
    speed = abs(d[j + 1] - d[j]) * fs
    opp = -np.sign(d[k0]) * d[k:]
    return t, float(d[k0]), float(max(0.0, opp.max())), rest % 360.0, s_rest, speed


def card_settling(
    records,
    fs: float,
    *,
    band_deg: float = 1.0,
    min_deflection_deg: float = 80.0,
    limit_s: float | None = None,
    preset: str | None = None,
    rule: str = "simple",
) -> CardSettlingResult:
    """Time for a compass card deflected 90° to return finally within 1° of its rest.

    Parameters
    ----------
    records : array_like or sequence of array_like
        One card-reading record per deflection (deg; one side, then the other), each from
        the hold through release to rest.
    fs : float
        Sample rate, Hz.
    band_deg : float
        Within this of the rest counts as returned (1°).
    min_deflection_deg : float
        A record must show a deflection at least this large, deg.
    limit_s : float, optional
        The limit, s; the ``iso22090-2`` preset holds no number (5.6) and needs it.
    preset : {"iso22090-2"}, optional
    rule : {"simple", "guarded", "non_binary"}

    Returns
    -------
    CardSettlingResult

    Raises
    ------
    TypeTestError
        ``no_deflection``, ``not_settled``, ``limit_unknown`` (no `limit_s`), ``not_finite``,
        ``record_too_short``, ``bad_rate``.

    Notes
    -----
    The rest is the mean of the record's last tenth; release is the last sample of the hold
    at the largest deflection; the settling time is the crossing (linearly interpolated)
    of ``|θ − rest| = band`` after which the card stays inside. For a second-order card
    ``θ = D e^{−ζω_n t}(cos ω_d t + ζ/√(1−ζ²) sin ω_d t)`` it is the last t with
    ``|θ(t)| = 1°``.
    """
    fs = check_rate(fs)
    recs = [records] if np.ndim(records) == 1 else list(records)
    lim = presets.limits("card_settling", preset)["card_settling_time"]
    limit = lim.value_at(override=limit_s)
    res = [
        _one_release(
            check_series(r, names=("card",), min_n=10)[0], fs, band_deg, min_deflection_deg
        )
        for r in recs
    ]
    times = [r[0] for r in res]
    mean_t = float(np.mean(times))
    dt_band = max((r[4] / r[5] if r[5] > 0 else 0.0) for r in res)
    U = 2.0 * math.sqrt(1.0 / (12.0 * fs * fs) + dt_band**2)
    chk = judge("card_settling_time", mean_t, limit, unit="s", U=U, rule=rule, source=lim.source())
    return CardSettlingResult(
        settling_time_s=mean_t,
        times_s=tuple(times),
        deflection_deg=tuple(r[1] for r in res),
        overshoot_deg=tuple(r[2] for r in res),
        rest_deg=tuple(r[3] for r in res),
        band_deg=float(band_deg),
        U_s=U,
        check=chk,
        verdict=chk.verdict,
        preset=preset or presets.default_preset("card_settling"),
    )


@dataclass(frozen=True)
class FrictionResult(ResultMixin):
    """Friction error: how far from its original position the card comes back.

    Attributes
    ----------
    friction_error_deg : float
        ``max |rest_i − original|``, deg.
    returns_deg : tuple of float
        ``rest_i − original`` of each release, deg.
    field_ut : float
    check : Check
    verdict : str
    preset : str
    """

    friction_error_deg: float
    returns_deg: tuple[float, ...]
    field_ut: float
    check: Check
    verdict: str
    preset: str


def friction_error(
    rest_after_release_deg,
    original_deg: float,
    *,
    field_ut: float,
    preset: str | None = None,
    rule: str = "simple",
    U_deg: float | None = None,
) -> FrictionResult:
    """Friction error of a compass card (ISO 25862 4.5.3): deflected to each side of the
    meridian and released, it shall return within ``(3/H)°`` (class A) of where it was.

    Parameters
    ----------
    rest_after_release_deg : sequence of float
        The card's rest reading after each release (one side, then the other), deg.
    original_deg : float
        The reading before the deflections, deg.
    field_ut : float
        Horizontal field H, µT.
    preset : {"iso25862-a", "iso25862-b"}, optional
    rule : {"simple", "guarded", "non_binary"}
    U_deg : float, optional
        Expanded uncertainty of a reading, deg.

    Raises
    ------
    TypeTestError
        ``too_few_releases`` (fewer than two: one to each side), ``field_required``.
    """
    rests = np.asarray(rest_after_release_deg, dtype=float).ravel()
    if rests.size < 2:
        raise TypeTestError(
            f"{rests.size} release(s): the friction test releases the card from each side",
            code="too_few_releases",
            params={"n": int(rests.size)},
        )
    lim = presets.limits("friction", preset)["friction_error"]
    limit = lim.value_at(field_ut=field_ut)
    ret = heading_error(np.full(rests.size, float(original_deg)), rests)
    fe = float(np.max(np.abs(ret)))
    chk = judge("friction_error", fe, limit, U=U_deg, rule=rule, source=lim.source())
    return FrictionResult(
        fe,
        tuple(float(v) for v in ret),
        float(field_ut),
        chk,
        chk.verdict,
        preset or presets.default_preset("friction"),
    )


def _original(h, fs: float) -> tuple[float, float]:
    """The card's reading before the deflection (mean of the samples before it first leaves
    its start by :data:`DEFLECTION_START_DEG`, the last second left out) and the standard
    error of that mean, deg."""
    hu = unwrap_deg(h)
    away = np.flatnonzero(np.abs(hu - hu[0]) > DEFLECTION_START_DEG)
    start = int(away[0]) if away.size else hu.size
    n = start - math.ceil(fs)  # the last second before the move may already lean
    if n < max(3, MIN_REST_BEFORE_S * fs - math.ceil(fs)):
        raise TypeTestError(
            f"the record holds {start / fs:.3g} s before the card is deflected: the friction "
            f"test reads its original position from at least {MIN_REST_BEFORE_S:g} s at rest",
            code="no_original",
            params={"rest_s": start / fs, "min_s": MIN_REST_BEFORE_S},
        )
    seg = hu[:n]
    s = float(np.std(seg, ddof=1)) / math.sqrt(n) if n > 1 else 0.0
    return float(np.mean(seg)), s


def friction_from_releases(
    records,
    fs: float,
    *,
    field_ut: float,
    resolution_deg: float = 0.0,
    band_deg: float = 1.0,
    min_deflection_deg: float = 80.0,
    preset: str | None = None,
    rule: str = "simple",
) -> FrictionResult:
    """Friction error (ISO 25862 4.5.3) from the card's records, one per side: each starts
    at rest (the original position), then the card is deflected, held and released.

    Parameters
    ----------
    records : sequence of array_like
        Card readings, deg, one record per release (one side, then the other).
    fs : float
        Sample rate, Hz.
    field_ut : float
        Horizontal field H, µT.
    resolution_deg : float
        Reading step of the card, deg (its ``q²/12`` enters U twice: original and rest).
    band_deg, min_deflection_deg : float
        As :func:`card_settling` (the record must show a settled release).
    preset : {"iso25862-a", "iso25862-b"}, optional
    rule : {"simple", "guarded", "non_binary"}

    Returns
    -------
    FrictionResult
        :func:`friction_error` of the rests (each the mean of its record's last tenth) from
        the original position (the mean over the records of the readings before each
        deflection), with ``U = 2·max_i √(s²_orig,i + s²_rest,i + 2·q²/12)``.

    Raises
    ------
    TypeTestError
        ``no_original`` (less than :data:`MIN_REST_BEFORE_S` at rest before a deflection, or
        a record that starts deflected: more than half the deflection from its final rest),
        ``too_few_releases``, ``no_deflection``, ``not_settled``, ``field_required``,
        ``not_finite``, ``record_too_short``, ``bad_rate``.
    """
    fs = check_rate(fs)
    recs = [records] if np.ndim(records) == 1 else list(records)
    if len(recs) < 2:
        raise TypeTestError(
            f"{len(recs)} release(s): the friction test releases the card from each side",
            code="too_few_releases",
            params={"n": len(recs)},
        )
    rests, originals, u2 = [], [], []
    for r in recs:
        (h,) = check_series(r, names=("card",), min_n=10)
        orig, s_orig = _original(h, fs)
        _t, _d, _o, rest, s_rest, _speed = _one_release(h, fs, band_deg, min_deflection_deg)
        if abs(float(heading_error(np.array([orig]), np.array([rest]))[0])) > (
            min_deflection_deg / 2
        ):
            # the record starts deflected (held), not at rest: no original position in it
            raise TypeTestError(
                f"the record starts {orig % 360.0:.1f}°, far from where the card comes to rest "
                f"({rest:.1f}°): it starts deflected, not at the card's original position",
                code="no_original",
                params={"start_deg": orig % 360.0, "rest_deg": rest},
            )
        rests.append(rest)
        originals.append(orig)
        u2.append(s_orig**2 + s_rest**2 + 2 * resolution_deg**2 / 12.0)
    original = float(np.mod(np.mean(unwrap_deg(np.asarray(originals))), 360.0))
    return friction_error(
        rests,
        original,
        field_ut=field_ut,
        preset=preset,
        rule=rule,
        U_deg=2.0 * math.sqrt(max(u2)),
    )
