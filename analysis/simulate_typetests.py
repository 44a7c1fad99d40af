"""Bench programs and simulated devices for the type tests beyond the dynamic error.

Programs (:class:`BenchProgram`, piecewise constant acceleration, evaluated analytically at
any time): :func:`turntable_ramps` (ramps to named rates), :func:`course_change_program`
(a 180° turn), :func:`static_holds` (holds on N equidistant headings); the swirl test is a
course change at 6°/s. Devices, each a pure function of the program, the rate and a seed:
:func:`latency_device` (a THD whose output is its input delayed by τ, plus noise and
quantisation), :func:`deviating_compass` (deviation
``δ(ψ) = A + B sin ψ + C cos ψ + D sin 2ψ + E cos 2ψ``), :func:`settling_gyro` (an
exponential or damped oscillation toward the meridian from switch-on), :func:`swirl_compass`
(a card dragged by its liquid), :func:`card_release` (a card deflected and released, a damped
second-order system) and :func:`nmea_output` (an HDT output with a quantisation step, a rate,
timing jitter and ``Power fail`` / ``System fault`` alert sentences at a power cut).
Same arguments and seed, same record.

References
----------
.. [1] ISO 22090-1:2002, 5.3.3–5.3.4 and 6; ISO 22090-2:2014; ISO 25862 (4.5.3, 4.5.4).
.. [2] NMEA 0183 v4.11 (HDT, ALR); IEC 61162-1:2016 ALF (bridge alert management).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import numpy as np
import scipy.signal

from analysis.errors import AnalysisError
from analysis.simulate import nmea_checksum

__all__ = [
    "DEFAULT_T0",
    "BenchProgram",
    "card_friction_record",
    "card_release",
    "course_change_program",
    "deviating_compass",
    "deviation_deg",
    "latency_device",
    "nmea_output",
    "settling_gyro",
    "static_holds",
    "steady_course_gyro",
    "swirl_compass",
    "turntable_ramps",
    "type_test_records",
    "write_lines",
    "write_table",
    "write_type_test",
]

DEFAULT_T0 = datetime(2026, 12, 1, 8, 0, 0, tzinfo=UTC)


def _bad(message: str, code: str, **params) -> AnalysisError:
    err = AnalysisError(message)
    err.code = code
    err.params = params
    return err


@dataclass(frozen=True)
class BenchProgram:
    """A turntable program of constant-acceleration segments.

    Attributes
    ----------
    name : str
    start_deg : float
        Heading at t = 0, deg.
    segments : tuple of (float, float)
        ``(duration_s, accel_dps2)``; the rate starts at 0.

    Notes
    -----
    On segment k starting at ``t_k`` with angle ``a_k`` and rate ``w_k``:
    ``a(t) = a_k + w_k (t − t_k) + ½ α_k (t − t_k)²`` — exact at any t, so a device delayed
    by τ is the program at ``t − τ``. Before 0 the heading is `start_deg`, after the end the
    last heading (rate 0 when the program ends at rest).
    """

    name: str
    start_deg: float
    segments: tuple[tuple[float, float], ...]

    @property
    def duration_s(self) -> float:
        return float(sum(d for d, _ in self.segments))

    def _nodes(self):
        t, a, w = [0.0], [float(self.start_deg)], [0.0]
        for d, acc in self.segments:
            a.append(a[-1] + w[-1] * d + 0.5 * acc * d * d)
            w.append(w[-1] + acc * d)
            t.append(t[-1] + d)
        return np.array(t), np.array(a), np.array(w)

    def angle(self, t) -> np.ndarray:
        """Unwrapped heading at times `t`, deg."""
        t = np.asarray(t, dtype=float)
        tn, an, wn = self._nodes()
        acc = np.array([a for _, a in self.segments] + [0.0])
        k = np.clip(np.searchsorted(tn, t, side="right") - 1, 0, len(tn) - 1)
        dt = np.clip(t - tn[k], 0.0, None)
        dt = np.where(t < 0, 0.0, dt)
        last = k == len(tn) - 1
        return np.where(last, an[-1] + wn[-1] * dt, an[k] + wn[k] * dt + 0.5 * acc[k] * dt**2)

    def rate(self, t) -> np.ndarray:
        """Rate at times `t`, °/s."""
        t = np.asarray(t, dtype=float)
        tn, _, wn = self._nodes()
        acc = np.array([a for _, a in self.segments] + [0.0])
        k = np.clip(np.searchsorted(tn, t, side="right") - 1, 0, len(tn) - 1)
        dt = np.where(t < 0, 0.0, np.clip(t - tn[k], 0.0, None))
        return np.where(t < 0, 0.0, wn[k] + acc[k] * dt)

    def sample(self, fs: float) -> tuple[np.ndarray, np.ndarray]:
        """``(t, heading)`` at `fs` over the program, heading in [0, 360)."""
        t = np.arange(math.floor(self.duration_s * fs) + 1) / fs
        return t, np.mod(self.angle(t), 360.0)


def _move(delta_deg: float, rate_dps: float, accel_dps2: float) -> list[tuple[float, float]]:
    """Segments turning by `delta_deg` with peak rate `rate_dps` (triangular when short)."""
    s = math.copysign(1.0, delta_deg)
    d = abs(delta_deg)
    if d == 0:
        return []
    ta = rate_dps / accel_dps2
    if accel_dps2 * ta * ta >= d:  # never reaches the rate
        ta = math.sqrt(d / accel_dps2)
        return [(ta, s * accel_dps2), (ta, -s * accel_dps2)]
    cruise = (d - accel_dps2 * ta * ta) / rate_dps
    return [(ta, s * accel_dps2), (cruise, 0.0), (ta, -s * accel_dps2)]


def _positive(**values) -> None:
    for name, v in values.items():
        if not (v is not None and math.isfinite(v) and v > 0):
            raise _bad(f"{name} must be a positive number, got {v!r}", "not_positive", name=name)


def turntable_ramps(
    rates_dps,
    *,
    accel_dps2: float = 5.0,
    hold_s: float = 30.0,
    pause_s: float = 10.0,
    start_deg: float = 0.0,
    alternate: bool = True,
) -> BenchProgram:
    """Ramps to each named rate: accelerate, hold the rate `hold_s`, decelerate, pause.

    Parameters
    ----------
    rates_dps : sequence of float
        The plateau rates, °/s (ISO 22090-1 5.3.4: up to 10 and 10–20°/s).
    accel_dps2 : float
        Acceleration and deceleration, °/s².
    hold_s, pause_s : float
        Time at the rate, and at rest after each ramp, s.
    alternate : bool
        Turn the other way on every second ramp.
    """
    _positive(accel_dps2=accel_dps2, hold_s=hold_s)
    segs: list[tuple[float, float]] = [(pause_s, 0.0)]
    for i, r in enumerate(rates_dps):
        _positive(rate_dps=r)
        s = -1.0 if (alternate and i % 2) else 1.0
        ta = r / accel_dps2
        segs += [(ta, s * accel_dps2), (hold_s, 0.0), (ta, -s * accel_dps2), (pause_s, 0.0)]
    return BenchProgram("turntable_ramps", float(start_deg), tuple(segs))


def course_change_program(
    *,
    turn_deg: float = 180.0,
    rate_dps: float = 20.0,
    accel_dps2: float = 5.0,
    before_s: float = 60.0,
    after_s: float = 120.0,
    start_deg: float = 0.0,
) -> BenchProgram:
    """A rapid course change: rest, a turn of `turn_deg` at up to `rate_dps`, rest.

    ISO 22090-1:2002 5.3.3: 180° at up to 20°/s. The swirl test of ISO 25862 4.5.4 is the
    same program at 6°/s.
    """
    _positive(rate_dps=rate_dps, accel_dps2=accel_dps2)
    segs = [(before_s, 0.0), *_move(turn_deg, rate_dps, accel_dps2), (after_s, 0.0)]
    return BenchProgram("course_change", float(start_deg), tuple(segs))


def static_holds(
    n_headings: int,
    *,
    hold_s: float = 60.0,
    slew_rate_dps: float = 5.0,
    accel_dps2: float = 2.0,
    start_deg: float = 0.0,
) -> BenchProgram:
    """Holds on `n_headings` equidistant headings (360/N apart), slewing between them.

    ISO 22090-2:2014: static error on at least four equidistant headings.
    """
    if int(n_headings) < 1:
        raise _bad(f"n_headings must be ≥ 1, got {n_headings}", "not_positive", name="n")
    step = 360.0 / int(n_headings)
    segs: list[tuple[float, float]] = [(hold_s, 0.0)]
    for _ in range(int(n_headings) - 1):
        segs += [*_move(step, slew_rate_dps, accel_dps2), (hold_s, 0.0)]
    return BenchProgram("static_holds", float(start_deg), tuple(segs))


# --------------------------------------------------------------------------------------------
# devices


def _finish(y, *, noise_deg, resolution_deg, rng):
    y = y + noise_deg * rng.standard_normal(y.size) if noise_deg else y
    if resolution_deg:
        y = np.round(y / resolution_deg) * resolution_deg
    return np.mod(y, 360.0)


def latency_device(
    program: BenchProgram,
    fs: float,
    *,
    latency_s: float,
    noise_deg: float = 0.0,
    resolution_deg: float = 0.0,
    offset_deg: float = 0.0,
    seed: int = 1,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A THD whose output is its input `latency_s` late: ``y(t) = x(t − τ) + b + n(t)``.

    On a ramp at ω its follow-up error is ``−ω·τ`` once the ramp has lasted τ.

    Returns
    -------
    t, reference, device : ndarray
        Time (s) and headings (deg, [0, 360)).
    """
    rng = np.random.default_rng(seed)
    t, x = program.sample(fs)
    y = program.angle(t - float(latency_s)) + offset_deg
    return t, x, _finish(y, noise_deg=noise_deg, resolution_deg=resolution_deg, rng=rng)


def deviation_deg(psi_deg, a=0.0, b=0.0, c=0.0, d=0.0, e=0.0) -> np.ndarray:
    """``δ(ψ) = A + B sin ψ + C cos ψ + D sin 2ψ + E cos 2ψ``, deg (the classical deviation
    of a magnetic compass: A constant, B/C semicircular, D/E quadrantal)."""
    p = np.deg2rad(np.asarray(psi_deg, dtype=float))
    return a + b * np.sin(p) + c * np.cos(p) + d * np.sin(2 * p) + e * np.cos(2 * p)


def deviating_compass(
    program: BenchProgram,
    fs: float,
    *,
    coefficients=(0.0, 0.0, 0.0, 0.0, 0.0),
    noise_deg: float = 0.0,
    resolution_deg: float = 0.0,
    seed: int = 1,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A compass reading ``y = ψ + δ(ψ) + n``, ψ the bench's magnetic heading.

    Returns ``(t, reference, device)`` as :func:`latency_device`.
    """
    rng = np.random.default_rng(seed)
    t, x = program.sample(fs)
    y = x + deviation_deg(x, *coefficients)
    return t, x, _finish(y, noise_deg=noise_deg, resolution_deg=resolution_deg, rng=rng)


def settling_gyro(
    duration_s: float,
    fs: float,
    *,
    true_heading_deg: float = 90.0,
    initial_error_deg: float = 30.0,
    time_constant_s: float = 3600.0,
    damped_period_s: float | None = None,
    settle_point_error_deg: float = 0.0,
    noise_deg: float = 0.0,
    seed: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """A gyro-compass switched on at t = 0 with an initial heading error, settling.

    ``h(t) = ψ + s + e₀·e^{−t/T}`` (aperiodic), or ``ψ + s + e₀·e^{−t/T}·cos(2πt/P)``
    (a damped oscillation about the meridian, period P). ψ the true heading, s the settle
    point error.

    Returns
    -------
    t, heading : ndarray
    """
    _positive(duration_s=duration_s, fs=fs, time_constant_s=time_constant_s)
    rng = np.random.default_rng(seed)
    t = np.arange(math.floor(duration_s * fs) + 1) / fs
    env = initial_error_deg * np.exp(-t / time_constant_s)
    if damped_period_s:
        env = env * np.cos(2 * np.pi * t / damped_period_s)
    h = true_heading_deg + settle_point_error_deg + env
    return t, _finish(h, noise_deg=noise_deg, resolution_deg=0.0, rng=rng)


def swirl_compass(
    program: BenchProgram,
    fs: float,
    *,
    drag_s: float = 0.5,
    liquid_time_constant_s: float = 20.0,
    noise_deg: float = 0.0,
    seed: int = 1,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A liquid compass whose card the liquid drags round with the bowl (swirl).

    The liquid's rate follows the bowl's with a first-order lag,
    ``T_l·dω_l/dt = ω_b − ω_l``, and deflects the card from the meridian by
    ``d = k·ω_l`` (k = `drag_s`, s). The reading is ``y = ψ + d``, ψ the bowl's magnetic
    heading. At a rate ω held for t from rest: ``d = k·ω·(1 − e^{−t/T_l})``.

    Returns ``(t, reference, device)``.
    """
    _positive(liquid_time_constant_s=liquid_time_constant_s, fs=fs)
    rng = np.random.default_rng(seed)
    t, x = program.sample(fs)
    wb = program.rate(t)
    sys = scipy.signal.lti([1.0], [liquid_time_constant_s, 1.0])
    _, wl, _ = scipy.signal.lsim(sys, wb, t)
    y = x + drag_s * np.asarray(wl)
    return t, x, _finish(y, noise_deg=noise_deg, resolution_deg=0.0, rng=rng)


def card_release(
    duration_s: float,
    fs: float,
    *,
    deflection_deg: float = 90.0,
    natural_period_s: float = 20.0,
    damping: float = 0.5,
    hold_s: float = 10.0,
    heading_deg: float = 0.0,
    friction_deg: float = 0.0,
    noise_deg: float = 0.0,
    seed: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """A compass card held `deflection_deg` off the meridian for `hold_s`, then released.

    With `friction_deg` the card comes to rest that far short of the meridian, on the side
    it was deflected to: ``θ_f = θ + sign(D)·f·(1 − e^{−ζω_n t'})``.

    After release (t' = t − hold) the deflection of a second-order card (natural angular
    frequency ``ω_n = 2π/T_n``, damping ratio ζ < 1) is
    ``θ = D·e^{−ζω_n t'}(cos ω_d t' + ζ/√(1−ζ²) sin ω_d t')``, ``ω_d = ω_n√(1−ζ²)``;
    ζ ≥ 1 uses the critically/over-damped solution. ISO 22090-2: deflected 90°, held ≥ 10 s.

    Returns
    -------
    t, reading : ndarray
        Reading = `heading_deg` + θ, deg in [0, 360).
    """
    _positive(duration_s=duration_s, fs=fs, natural_period_s=natural_period_s)
    rng = np.random.default_rng(seed)
    t = np.arange(math.floor(duration_s * fs) + 1) / fs
    tp = np.clip(t - hold_s, 0.0, None)
    wn = 2 * np.pi / natural_period_s
    z = float(damping)
    if z < 1:
        wd = wn * math.sqrt(1 - z * z)
        th = np.exp(-z * wn * tp) * (np.cos(wd * tp) + z / math.sqrt(1 - z * z) * np.sin(wd * tp))
    elif z == 1:
        th = np.exp(-wn * tp) * (1 + wn * tp)
    else:
        r = math.sqrt(z * z - 1)
        s1, s2 = -wn * (z - r), -wn * (z + r)
        th = (s2 * np.exp(s1 * tp) - s1 * np.exp(s2 * tp)) / (s2 - s1)
    y = heading_deg + deflection_deg * th
    if friction_deg:
        y = y + math.copysign(friction_deg, deflection_deg) * (1 - np.exp(-z * wn * tp))
    return t, _finish(y, noise_deg=noise_deg, resolution_deg=0.0, rng=rng)


def card_friction_record(
    duration_s: float,
    fs: float,
    *,
    rest_before_s: float = 20.0,
    deflect_s: float = 5.0,
    deflection_deg: float = 90.0,
    natural_period_s: float = 20.0,
    damping: float = 0.5,
    hold_s: float = 10.0,
    heading_deg: float = 0.0,
    friction_deg: float = 0.0,
    noise_deg: float = 0.0,
    seed: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """The friction test's record of one side (ISO 25862 4.5.3): the card at rest at
    `heading_deg` for `rest_before_s`, turned at a uniform rate to `deflection_deg` over
    `deflect_s`, then :func:`card_release` (held `hold_s`, released, resting
    ``sign(D)·friction_deg`` off the original position).

    Returns
    -------
    t, reading : ndarray
        Time (s) and the card's reading (deg, [0, 360)).
    """
    _positive(duration_s=duration_s, fs=fs, rest_before_s=rest_before_s, deflect_s=deflect_s)
    rng = np.random.default_rng(seed)
    t = np.arange(math.floor(duration_s * fs) + 1) / fs
    lead = rest_before_s + deflect_s
    _t2, after = card_release(
        max(duration_s - lead, 1.0 / fs),
        fs,
        deflection_deg=deflection_deg,
        natural_period_s=natural_period_s,
        damping=damping,
        hold_s=hold_s,
        heading_deg=0.0,
        friction_deg=friction_deg,
    )
    after = np.unwrap(after, period=360.0)
    y = np.empty(t.size)
    move = (t >= rest_before_s) & (t < lead)
    y[t < rest_before_s] = 0.0
    y[move] = deflection_deg * (t[move] - rest_before_s) / deflect_s
    k = t >= lead
    y[k] = after[: int(k.sum())] if after.size >= k.sum() else np.resize(after, int(k.sum()))
    return t, _finish(heading_deg + y, noise_deg=noise_deg, resolution_deg=0.0, rng=rng)


def steady_course_gyro(
    duration_s: float,
    fs: float,
    *,
    course_deg: float,
    speed_kn: float,
    latitude_deg: float,
    remaining_share: float = 0.0,
    yaw_deg: float = 1.0,
    yaw_period_s: float = 60.0,
    noise_deg: float = 0.0,
    resolution_deg: float = 0.0,
    seed: int = 1,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A gyro-compass on a steady course whose speed correction leaves `remaining_share` of
    the speed error (S1) ``δ = V cos C/(15.7 cos φ)``: ``y = x + share·δ + n``, the true
    heading ``x = C + yaw·sin(2πt/T)`` (a ship yawing about its course).

    Returns
    -------
    t, reference, device : ndarray
        Time (s) and headings (deg, [0, 360)).
    """
    _positive(duration_s=duration_s, fs=fs, yaw_period_s=yaw_period_s)
    rng = np.random.default_rng(seed)
    t = np.arange(math.floor(duration_s * fs) + 1) / fs
    x = course_deg + yaw_deg * np.sin(2 * np.pi * t / yaw_period_s)
    delta = (
        speed_kn
        * math.cos(math.radians(course_deg))
        / (15.7 * math.cos(math.radians(latitude_deg)))
    )
    y = x + remaining_share * delta
    return (
        t,
        np.mod(x, 360.0),
        _finish(y, noise_deg=noise_deg, resolution_deg=resolution_deg, rng=rng),
    )


def _stamp(t0: datetime, s: float) -> str:
    return (t0 + timedelta(seconds=float(s))).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


def _decimals(step: float) -> int:
    for nd in range(0, 7):
        if abs(round(step * 10**nd) - step * 10**nd) < 1e-9:
            return nd
    return 4


def nmea_output(
    t,
    heading,
    *,
    rate_hz: float = 10.0,
    step_deg: float = 0.1,
    jitter_s: float = 0.0,
    power_cut_s: float | None = None,
    alert_delay_s: float = 1.0,
    alerts=("Power fail", "System fault"),
    talker: str = "HE",
    t0: datetime | None = None,
    seed: int = 1,
) -> list[str]:
    """The NMEA 0183 heading output of a device: logged lines ``<ISO time> $HEHDT,…``.

    Parameters
    ----------
    t, heading : array_like
        The device's internal heading (s, deg); the output samples it by interpolation.
    rate_hz : float
        Nominal sentence rate, Hz.
    step_deg : float
        Quantisation step of the output (0.1°, 1/6°…): ``round(h/q)·q``, written with as
        many decimals as the step needs (4 for a step that is not a decimal fraction).
    jitter_s : float
        Standard deviation of each sentence's time about the nominal ``k/rate``, s (the
        logger time shows it; the order of the sentences is kept).
    power_cut_s : float, optional
        The bench cuts the main power here: each of `alerts` is sent `alert_delay_s` later as
        an ALR (``$HEALR,hhmmss.ss,<id>,A,V,<text>``) and an ALF sentence (IEC 61162-1 BAM),
        then repeated every 30 s; the heading output goes on (a backup supply).
    alerts : sequence of str
        Alert texts (ISO/DIS 22090-1:2025 Annex A: ``Power fail``, ``System fault``).
    """
    _positive(rate_hz=rate_hz, step_deg=step_deg)
    rng = np.random.default_rng(seed)
    t = np.asarray(t, dtype=float)
    h = np.asarray(heading, dtype=float)
    t0 = t0 or DEFAULT_T0
    n = math.floor((t[-1] - t[0]) * rate_hz) + 1
    ts = t[0] + np.arange(n) / rate_hz
    if jitter_s:
        ts = ts + jitter_s * rng.standard_normal(n)
        ts = np.clip(np.maximum.accumulate(ts), t[0], t[-1])
    v = np.mod(np.rad2deg(np.unwrap(np.deg2rad(h))), 360.0)
    hv = np.mod(np.interp(ts, t, np.rad2deg(np.unwrap(np.deg2rad(v)))), 360.0)
    q = np.mod(np.round(hv / step_deg) * step_deg, 360.0)
    nd = _decimals(step_deg)
    events: list[tuple[float, str]] = []
    for s, val in zip(ts, q, strict=True):
        body = f"{talker}HDT,{val:.{nd}f},T"
        events.append((float(s), f"${body}*{nmea_checksum(body)}"))
    if power_cut_s is not None:
        k = 0
        while power_cut_s + alert_delay_s + 30.0 * k <= t[-1]:
            ta = power_cut_s + alert_delay_s + 30.0 * k
            hms = (t0 + timedelta(seconds=ta)).strftime("%H%M%S.%f")[:9]
            for i, text in enumerate(alerts, start=1):
                for body in (
                    f"{talker}ALR,{hms},{i:03d},A,V,{text}",
                    f"{talker}ALF,1,1,{k % 10},{hms},B,W,V,,{191 + i},1,{k + 1},0,{text}",
                ):
                    events.append((ta + 1e-6 * i, f"${body}*{nmea_checksum(body)}"))
            k += 1
    events.sort(key=lambda e: e[0])
    return [f"{_stamp(t0, s)} {line}" for s, line in events]


def write_lines(path, lines) -> Path:
    """Write log lines (one per line, ASCII)."""
    path = Path(path)
    path.write_text("".join(f"{x}\n" for x in lines), encoding="ascii")
    return path


def write_table(path, t, reference=None, device=None) -> Path:
    """A CSV ``time_s,reference_deg,device_deg`` (or ``time_s,device_deg``), 6 decimals."""
    path = Path(path)
    cols = [("time_s", t)]
    if reference is not None:
        cols.append(("reference_deg", reference))
    if device is not None:
        cols.append(("device_deg", device))
    arrays = [np.asarray(c, dtype=float) for _, c in cols]
    with path.open("w", encoding="utf-8", newline="\n") as fh:
        fh.write(",".join(n for n, _ in cols) + "\n")
        for row in zip(*arrays, strict=True):
            fh.write(",".join(f"{v:.6f}" for v in row) + "\n")
    return path


#: The simulated devices of :func:`type_test_records`: a gyro-compass and a magnetic compass
#: (a transmitting one, for the follow-up test), with the parameters their tests recover.
GYRO: dict[str, Any] = {
    "latency_s": 0.03,
    "noise_deg": 0.01,
    "resolution_deg": 0.01,
    "settle_time_constant_s": 3600.0,
    "initial_error_deg": 30.0,
    "settle_point_error_deg": 0.2,
    "true_heading_deg": 90.0,
    "latitude_deg": 55.0,
    "static_coefficients": (0.2, 0.05, -0.05, 0.0, 0.0),
    "output_rate_hz": 10.0,
    "output_step_deg": 0.1,
    "output_jitter_s": 0.002,
    "power_cut_s": 300.0,
    "speed_kn": 20.0,
    "course_deg": 0.0,
    "speed_remaining_share": 0.05,
}
COMPASS: dict[str, Any] = {
    "latency_s": 0.05,
    "noise_deg": 0.02,
    "static_coefficients": (0.3, 1.0, -0.5, 0.2, 0.1),
    "swirl_drag_s": 0.5,
    "swirl_liquid_time_constant_s": 20.0,
    "field_ut": 18.0,
    "card_natural_period_s": 20.0,
    "card_damping": 0.5,
    "friction_deg": 0.1,
    "heading_deg": 0.0,
    "card_noise_deg": 0.01,
}


def _pair_record(fs: float, t, x, y) -> dict:
    return {"fs": fs, "t": t, "reference": x, "device": y}


def _delayed(dev: dict, program: BenchProgram, seed: int) -> dict:
    """The device's record of `program` at 20 Hz as :func:`latency_device` (its latency,
    noise and reading step)."""
    kw = {"latency_s": dev["latency_s"], "noise_deg": dev["noise_deg"]}
    return _pair_record(
        20.0,
        *latency_device(
            program, 20.0, resolution_deg=dev.get("resolution_deg", 0.0), seed=seed, **kw
        ),
    )


def _held(dev: dict, seed: int) -> dict:
    """The device's record of holds on 8 headings at 10 Hz (its deviation A–E and noise)."""
    return _pair_record(
        10.0,
        *deviating_compass(
            static_holds(8),
            10.0,
            coefficients=dev["static_coefficients"],
            noise_deg=dev["noise_deg"],
            seed=seed,
        ),
    )


def type_test_records(kind: str, *, seed: int = 1) -> dict:
    """The records of a complete type test of one simulated device.

    Parameters
    ----------
    kind : {"gyro", "compass"}
        ``"gyro"``: follow-up ramps (5, 10, 15, 20°/s at 20 Hz), a 180° turn at 20°/s, an
        8-hour settling record at 0.1 Hz, holds on 8 headings, a 10-minute NMEA output with
        a power cut, 20 min on a steady course at 20 kn (speed correction leaving 5 % of δ).
        ``"compass"``: ramps to 20°/s, holds on 8 headings (deviation A–E), swirl at 6°/s
        over 180°, the card released from ±90° (with friction), and the friction test's
        records (at rest 20 s, deflected ±90°, held, released).
    seed : int

    Returns
    -------
    dict
        ``{"device": parameters, "records": {name: {"fs": …, "t": …, "reference": …,
        "device": …}}, "lines": {name: [NMEA lines]}}``.
    """
    rng = np.random.default_rng(seed)
    seeds = [int(v) for v in rng.integers(0, 2**31 - 1, 8)]
    rec: dict = {}
    lines: dict = {}
    if kind == "gyro":
        g = GYRO
        rec["ramps"] = _delayed(g, turntable_ramps([5.0, 10.0, 15.0, 20.0]), seeds[0])
        rec["course_change"] = _delayed(g, course_change_program(start_deg=350.0), seeds[1])
        t, h = settling_gyro(
            8 * 3600.0,
            0.1,
            true_heading_deg=g["true_heading_deg"],
            initial_error_deg=g["initial_error_deg"],
            time_constant_s=g["settle_time_constant_s"],
            settle_point_error_deg=g["settle_point_error_deg"],
            noise_deg=g["noise_deg"],
            seed=seeds[2],
        )
        rec["settling"] = {"fs": 0.1, "t": t, "reference": None, "device": h}
        rec["static"] = _held(g, seeds[3])
        prog = course_change_program(turn_deg=90.0, rate_dps=2.0, before_s=200.0, after_s=340.0)
        t = np.arange(0, prog.duration_s, 0.01)
        lines["output"] = nmea_output(
            t,
            np.mod(prog.angle(t), 360.0),
            rate_hz=g["output_rate_hz"],
            step_deg=g["output_step_deg"],
            jitter_s=g["output_jitter_s"],
            power_cut_s=g["power_cut_s"],
            seed=seeds[4],
        )
        t, x, y = steady_course_gyro(
            1200.0,
            1.0,
            course_deg=g["course_deg"],
            speed_kn=g["speed_kn"],
            latitude_deg=g["latitude_deg"],
            remaining_share=g["speed_remaining_share"],
            noise_deg=g["noise_deg"],
            resolution_deg=g["resolution_deg"],
            seed=seeds[5],
        )
        rec["speed"] = {"fs": 1.0, "t": t, "reference": x, "device": y}
        return {"device": dict(g), "records": rec, "lines": lines}
    if kind == "compass":
        c = COMPASS
        rec["ramps"] = _delayed(c, turntable_ramps([10.0, 20.0]), seeds[0])
        rec["static"] = _held(c, seeds[1])
        prog = course_change_program(
            turn_deg=180.0, rate_dps=6.0, accel_dps2=600.0, before_s=20.0, after_s=60.0
        )
        t, x, y = swirl_compass(
            prog,
            20.0,
            drag_s=c["swirl_drag_s"],
            liquid_time_constant_s=c["swirl_liquid_time_constant_s"],
            seed=seeds[2],
        )
        rec["swirl"] = _pair_record(20.0, t, x, y)
        for name, d, sd in (("card_left", 90.0, seeds[3]), ("card_right", -90.0, seeds[4])):
            t, h = card_release(
                240.0,
                20.0,
                deflection_deg=d,
                natural_period_s=c["card_natural_period_s"],
                damping=c["card_damping"],
                heading_deg=c["heading_deg"],
                friction_deg=c["friction_deg"],
                seed=sd,
            )
            rec[name] = {"fs": 20.0, "t": t, "reference": None, "device": h}
        for name, d, sd in (("friction_left", 90.0, seeds[5]), ("friction_right", -90.0, seeds[6])):
            t, h = card_friction_record(
                260.0,
                20.0,
                deflection_deg=d,
                natural_period_s=c["card_natural_period_s"],
                damping=c["card_damping"],
                heading_deg=c["heading_deg"],
                friction_deg=c["friction_deg"],
                noise_deg=c["card_noise_deg"],
                seed=sd,
            )
            rec[name] = {"fs": 20.0, "t": t, "reference": None, "device": h}
        return {"device": dict(c), "records": rec, "lines": lines}
    raise _bad(f"kind must be 'gyro' or 'compass', got {kind!r}", "unknown_kind", kind=kind)


def write_type_test(kind: str, directory, *, seed: int = 1) -> list[Path]:
    """Write :func:`type_test_records` as ``<name>.csv`` (and ``<name>.log`` for NMEA)."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    recs = type_test_records(kind, seed=seed)
    written = []
    for name, r in recs["records"].items():
        written.append(write_table(out / f"{name}.csv", r["t"], r["reference"], r["device"]))
    for name, ls in recs["lines"].items():
        written.append(write_lines(out / f"{name}.log", ls))
    return written
