"""Device simulators with an analytic error, and log writers (CSV, NMEA 0183).

Demo data and tests need a device whose dynamic error is known exactly. A simulated device
responds to the bench motion through a linear transfer function ``H(f)`` applied exactly to each
harmonic component of the program (steady state), then adds a small cubic gain error, white
noise, a low-frequency drift and output quantisation. The error ``ε = y − x`` then has the
variance

``σ² = Σ A_i²/2 · |H(f_i) − 1|² + σ_nl² + σ_noise² + σ_drift² + Δ²/12``

(the linear part is exact for the components; the other terms are described on
:func:`simulate_run`), which is what the spectral method (Gryazin & Belova 2025, formulas (1)
and (2): the variance is the area under the error's PSD and ``R_ε(0)``) must find.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import ClassVar

import numpy as np
from scipy.signal import lfilter

from .angles import wrap_deg
from .errors import AnalysisError
from .program import BenchProgram, _uniform_sum

__all__ = [
    "DEFAULT_T0",
    "DEVICES",
    "Inclinometer",
    "MagneticCompass",
    "SimulatedRun",
    "make_device",
    "nmea_checksum",
    "simulate_harmonic",
    "simulate_run",
    "write_csv",
    "write_nmea",
    "write_pair",
]

DEFAULT_T0 = datetime(2025, 6, 2, 8, 0, 0, tzinfo=UTC)  # instant of t = 0 in written logs


# --------------------------------------------------------------------------------------------
# Devices
# --------------------------------------------------------------------------------------------
def _second_order(f, natural_hz, damping):
    """``H(f) = ω_n² / (ω_n² − ω² + 2jζω_nω)``: unit static gain, natural frequency, damping."""
    r = np.asarray(f, dtype=float) / natural_hz
    return 1.0 / (1.0 - r**2 + 2j * damping * r)


@dataclass(frozen=True)
class Inclinometer:
    """Electronic inclinometer (MEMS gyros and accelerometers): fast, quiet, no drift.

    Parameters
    ----------
    natural_hz : float
        Natural frequency of its second-order response, Hz.
    damping : float
        Damping ratio ζ of that response.
    noise_deg : float
        Standard deviation of white output noise, deg.
    nonlinear_coeff : float
        Cubic gain term c, 1/deg²: the output is ``L + c·L³`` with L the linear response, so
        a ±10 deg swing reads ``10(1 + 100c)`` deg.
    bias_deg : float
        Constant offset, deg (the systematic error; not part of σ).
    quantization_deg : float
        Output resolution Δ, deg (0: none).

    Notes
    -----
    ``H(f) = ω_n² / (ω_n² − ω² + 2jζω_nω)``, ``ω = 2πf``, ``ω_n = 2π·natural_hz``.
    """

    natural_hz: float = 5.0
    damping: float = 0.7
    noise_deg: float = 0.02
    nonlinear_coeff: float = 3e-4
    bias_deg: float = 0.0
    quantization_deg: float = 0.0

    kind: ClassVar[str] = "inclinometer"
    heading: ClassVar[bool] = False
    drift_deg: ClassVar[float] = 0.0

    def __post_init__(self):
        _positive(self, "natural_hz", "damping")
        _non_negative(self, "noise_deg", "quantization_deg")

    def response(self, f) -> np.ndarray:
        """Complex frequency response ``H(f)`` of the linear part (dimensionless)."""
        return _second_order(f, self.natural_hz, self.damping)

    @property
    def mean_error_deg(self) -> float:
        """The constant part of the error, deg."""
        return self.bias_deg

    def to_dict(self) -> dict:
        """JSON-safe parameters, with ``kind``."""
        return {"kind": self.kind, **_fields(self)}


@dataclass(frozen=True)
class MagneticCompass:
    """Magnetic compass: a slow damped card, low-frequency drift, quantised heading output.

    Parameters
    ----------
    natural_period_s : float
        Natural period of the card, s (10–20 s for ship compasses).
    damping : float
        Damping ratio ζ of the card.
    drift_deg : float
        Standard deviation of the low-frequency drift, deg (deviation changing as the hull
        rolls and heels, local field disturbances).
    drift_tau_s : float
        Correlation time of the drift, s, for ``drift_model="ar1"``.
    drift_model : {"ar1", "sine"}
        ``"ar1"``: a first-order Gauss–Markov (AR(1)) process of variance ``drift_deg²`` and
        autocorrelation ``exp(−|τ|/drift_tau_s)``. ``"sine"``: ``√2·drift_deg·sin(2πt/P + φ)``
        with P = `drift_period_s` and a random phase, variance ``drift_deg²`` over whole
        periods.
    drift_period_s : float
        Period P of the sine drift, s.
    quantization_deg : float
        Output resolution Δ, deg.
    heading_offset_deg : float
        Constant heading error (residual deviation, lubber-line misalignment), deg.
    noise_deg : float
        White output noise, deg.
    """

    natural_period_s: float = 15.0
    damping: float = 0.5
    drift_deg: float = 0.5
    drift_tau_s: float = 60.0
    drift_model: str = "ar1"
    drift_period_s: float = 300.0
    quantization_deg: float = 0.1
    heading_offset_deg: float = 0.0
    noise_deg: float = 0.0

    kind: ClassVar[str] = "compass"
    heading: ClassVar[bool] = True
    nonlinear_coeff: ClassVar[float] = 0.0

    def __post_init__(self):
        _positive(self, "natural_period_s", "damping", "drift_tau_s", "drift_period_s")
        _non_negative(self, "drift_deg", "quantization_deg", "noise_deg")
        if self.drift_model not in ("ar1", "sine"):
            raise AnalysisError(f"drift_model must be 'ar1' or 'sine', got {self.drift_model!r}")

    def response(self, f) -> np.ndarray:
        """Complex frequency response ``H(f)`` of the card (second order, unit static gain)."""
        return _second_order(f, 1.0 / self.natural_period_s, self.damping)

    @property
    def mean_error_deg(self) -> float:
        """The constant part of the heading error, deg."""
        return self.heading_offset_deg

    def to_dict(self) -> dict:
        """JSON-safe parameters, with ``kind``."""
        return {"kind": self.kind, **_fields(self)}


DEVICES = {"inclinometer": Inclinometer, "compass": MagneticCompass}


def make_device(kind: str, **params):
    """Device of `kind` (``"inclinometer"`` or ``"compass"``) with keyword parameters."""
    try:
        cls = DEVICES[kind]
    except KeyError:
        raise AnalysisError(f"device kind {kind!r} is not one of {tuple(DEVICES)}") from None
    try:
        return cls(**params)
    except TypeError as exc:
        raise AnalysisError(f"bad parameters for a {kind}: {exc}") from None


def _fields(obj):
    return {k: getattr(obj, k) for k in obj.__dataclass_fields__}


def _positive(obj, *names):
    for n in names:
        v = getattr(obj, n)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise AnalysisError(f"{type(obj).__name__}.{n} must be > 0, got {v!r}")


def _non_negative(obj, *names):
    for n in names:
        v = getattr(obj, n)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise AnalysisError(f"{type(obj).__name__}.{n} must be >= 0, got {v!r}")


# --------------------------------------------------------------------------------------------
# The run
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SimulatedRun:
    """A simulated bench run: reference x, device y, and the analytic error statistics.

    Attributes
    ----------
    t : ndarray
        Time from the start, s.
    x, y : ndarray
        Reference (bench) and device readings, deg. For a heading device both are headings
        in [0, 360): the bench angle added to `base_heading_deg`.
    fs : float
        Sampling rate, Hz.
    heading : bool
        True for headings (errors are wrapped into (−180, 180]).
    sigma_analytic : float
        Standard deviation of ``ε = y − x``, deg: ``√Σ parts``.
    mean_analytic : float
        Mean of ε, deg (the bias or heading offset).
    parts : dict
        Variance contributions, deg²: ``linear``, ``nonlinear``, ``noise``, ``drift``,
        ``quantization``.
    axis : str
    base_heading_deg : float or None
    device : dict
        The device's parameters.
    source : str
        Program id, or ``"harmonic A deg T s"``.
    seed : int
    notes : tuple of str
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    fs: float
    heading: bool
    sigma_analytic: float
    mean_analytic: float
    parts: dict
    axis: str = "roll"
    base_heading_deg: float | None = None
    device: dict = field(default_factory=dict)
    source: str = ""
    seed: int = 0
    notes: tuple[str, ...] = ()

    @property
    def rms_analytic(self) -> float:
        """RMS error ``√(mean² + σ²)``, deg."""
        return math.hypot(self.mean_analytic, self.sigma_analytic)

    @property
    def duration_s(self) -> float:
        """Record length ``N/fs``, s."""
        return self.t.size / self.fs

    def error(self) -> np.ndarray:
        """``ε = y − x``, deg, wrapped into (−180, 180] for headings."""
        e = self.y - self.x
        if self.heading:
            e = wrap_deg(e)
        return e

    def to_dict(self, arrays: bool = False) -> dict:
        """JSON-safe summary; with ``arrays=True`` also ``t``, ``x``, ``y``."""
        out = {
            "n": int(self.t.size),
            "fs_hz": self.fs,
            "duration_s": self.duration_s,
            "heading": self.heading,
            "axis": self.axis,
            "base_heading_deg": self.base_heading_deg,
            "sigma_analytic_deg": self.sigma_analytic,
            "mean_analytic_deg": self.mean_analytic,
            "rms_analytic_deg": self.rms_analytic,
            "parts_deg2": {k: float(v) for k, v in self.parts.items()},
            "device": dict(self.device),
            "source": self.source,
            "seed": self.seed,
            "notes": list(self.notes),
        }
        if arrays:
            out.update(t=self.t.tolist(), x=self.x.tolist(), y=self.y.tolist())
        return out


def simulate_run(
    program: BenchProgram,
    device,
    *,
    fs: float,
    duration_s: float | None = None,
    seed: int,
    base_heading_deg: float | None = None,
) -> SimulatedRun:
    """Simulate a device on a bench running `program`.

    Parameters
    ----------
    program : BenchProgram
    device : Inclinometer or MagneticCompass
    fs : float
        Sampling rate of both records, Hz.
    duration_s : float, optional
        Record length, s; default one program period. Whole periods make the linear part's
        variance exact; other lengths give it to about ``1/(f_min·T)``.
    seed : int
        Seed of the device's noise and drift (independent of the program's seed).
    base_heading_deg : float, optional
        For a heading device: the heading the bench angle is added to. Default 359°, so the
        log crosses north. Not allowed for an inclinometer.

    Returns
    -------
    SimulatedRun

    Notes
    -----
    With the program ``x(t) = Re Σ c_i e^{j2πf_i t}`` the linear response is
    ``L(t) = Re Σ H(f_i) c_i e^{j2πf_i t}`` (steady state, exact per component), and

    ``y = L + c_nl·L³ + b + n(t) + d(t)``, quantised to Δ,

    n white noise, d the drift, b the bias (heading offset). The analytic variance of
    ``ε = y − x`` adds:

    - linear: ``Σ A_i²/2 · |H(f_i) − 1|²`` — exact for a record of whole periods;
    - nonlinear (cubic term): ``⟨(D + cL³)²⟩ − ⟨cL³⟩² − ⟨D²⟩`` with ``D = L − x`` and ⟨·⟩ the
      mean over one period, exact: D and L are trigonometric polynomials of degree k_max
      (in units of 1/T), so the squared error has degree 6·k_max and its period mean is exact on
      a grid of ``6·k_max + 2`` points. ``⟨cL³⟩`` (sum-frequency triads can give a constant)
      goes to `mean_analytic`;
    - noise: ``σ_n²``; drift: ``σ_d²`` (the process variance; a record of length T shows on
      average ``σ_d²`` minus the variance of its own mean, about ``2τ/T·σ_d²`` for AR(1));
    - quantisation: ``Δ²/12`` (uniform rounding error, valid when the signal moves over many
      steps).

    The parts are uncorrelated (noise, drift and rounding are independent of the motion; the
    cubic term's correlation with D is in its own part).
    """
    if not isinstance(program, BenchProgram):
        raise AnalysisError("simulate_run needs a BenchProgram")
    fs, n = _check_rate(fs, program.duration_s if duration_s is None else duration_s)
    c = program.harmonics
    H = device.response(program.f_hz)
    x = _uniform_sum(program.f_hz, c, program.duration_s, fs, n)
    L = _uniform_sum(program.f_hz, c * H, program.duration_s, fs, n)
    A = program.amplitude_deg
    parts = {"linear": float(np.sum(A**2 / 2 * np.abs(H - 1) ** 2))}
    nl_var, nl_mean = _cubic_part(program, H, device.nonlinear_coeff)
    parts["nonlinear"] = nl_var
    return _finish(
        x,
        L,
        device,
        fs,
        seed,
        base_heading_deg,
        parts,
        program.axis,
        program.program_id,
        nonlinear_mean=nl_mean,
        notes=(f"program {program.program_id}, {program.n_components} components",),
    )


def simulate_harmonic(
    device,
    *,
    amplitude_deg: float,
    period_s: float,
    fs: float,
    duration_s: float,
    seed: int,
    base_heading_deg: float | None = None,
    axis: str | None = None,
) -> SimulatedRun:
    """Simulate one sine of the deterministic method: ``x = A sin(2πt/T)``.

    Notes
    -----
    With ``H = H(1/T)``, ``B = |H|A`` and the cubic gain c, the error's fundamental has the
    complex amplitude ``A[(H − 1) + (3/4)c B² H]`` and its third harmonic the amplitude
    ``c B³/4`` (``sin³θ = (3 sin θ − sin 3θ)/4``), so exactly

    ``σ² = A²|(H − 1) + (3/4)cB²H|²/2 + (cB³/4)²/2 + σ_n² + σ_d² + Δ²/12``,

    ``parts["linear"] = A²|H − 1|²/2`` and ``parts["nonlinear"]`` the rest of the first two
    terms. The RMS error of the method is ``√(mean² + σ²)`` (:attr:`SimulatedRun.rms_analytic`),
    exact over whole periods.
    """
    if not (amplitude_deg > 0 and period_s > 0):
        raise AnalysisError(
            f"amplitude and period must be > 0, got {amplitude_deg!r} deg, {period_s!r} s"
        )
    fs, n = _check_rate(fs, duration_s)
    f0 = 1.0 / period_s
    H = complex(device.response(np.array([f0]))[0])
    t = np.arange(n) / fs
    w = 2 * np.pi * f0
    x = amplitude_deg * np.sin(w * t)
    L = abs(H) * amplitude_deg * np.sin(w * t + np.angle(H))
    cn = device.nonlinear_coeff
    B = abs(H) * amplitude_deg
    lin = amplitude_deg**2 * abs(H - 1) ** 2 / 2
    first = amplitude_deg**2 * abs((H - 1) + 0.75 * cn * B**2 * H) ** 2 / 2
    third = (cn * B**3 / 4) ** 2 / 2
    parts = {"linear": float(lin), "nonlinear": float(first - lin + third)}
    if axis is None:
        axis = "yaw" if device.heading else "roll"
    return _finish(
        x,
        L,
        device,
        fs,
        seed,
        base_heading_deg,
        parts,
        axis,
        f"harmonic {amplitude_deg:g} deg {period_s:g} s",
        notes=(f"x = {amplitude_deg:g} sin(2πt/{period_s:g}) deg",),
    )


def _check_rate(fs, duration_s):
    if not (isinstance(fs, (int, float)) and math.isfinite(fs) and fs > 0):
        raise AnalysisError(f"fs must be > 0 Hz, got {fs!r}")
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise AnalysisError(f"duration_s must be > 0 s, got {duration_s!r}")
    n = round(duration_s * fs)
    if n < 2:
        raise AnalysisError(f"{duration_s:g} s at {fs:g} Hz is fewer than two samples")
    return float(fs), n


def _cubic_part(program, H, c):
    """Variance and mean that ``c·L³`` adds to the error, exact over one program period.

    ``L`` has harmonics k_i/T up to k_max, ``c·L³`` up to 3k_max and the squared error up to
    6k_max, so their period means are exact on any grid of more than 6·k_max points per
    period (the mean of a trigonometric polynomial of degree < M over M equally spaced points
    is its constant term).
    """
    if c == 0:
        return 0.0, 0.0
    k_max = round(program.f_hz[-1] * program.duration_s)
    m = 6 * k_max + 2
    fs = m / program.duration_s
    x = _uniform_sum(program.f_hz, program.harmonics, program.duration_s, fs, m)
    L = _uniform_sum(program.f_hz, program.harmonics * H, program.duration_s, fs, m)
    d, cub = L - x, c * L**3
    mean = float(np.mean(cub))
    var = float(np.mean((d + cub) ** 2) - mean**2 - np.mean(d**2))
    return var, mean


def _finish(
    x, L, device, fs, seed, base_heading_deg, parts, axis, source, nonlinear_mean=0.0, notes=()
):
    """Add the device's nonlinearity, noise, drift, offset and rounding; build the run."""
    n = x.size
    ss = np.random.SeedSequence(int(seed))
    rng_noise, rng_drift = (np.random.default_rng(s) for s in ss.spawn(2))
    y = L + device.nonlinear_coeff * L**3 if device.nonlinear_coeff else L.copy()
    y = y + device.mean_error_deg
    if device.noise_deg > 0:
        y = y + rng_noise.normal(0.0, device.noise_deg, n)
    parts["noise"] = float(device.noise_deg**2)
    drift = _drift(device, n, fs, rng_drift)
    if drift is not None:
        y = y + drift
    parts["drift"] = float(device.drift_deg**2)

    if device.heading:
        base = 359.0 if base_heading_deg is None else float(base_heading_deg)
        x = np.mod(base + x, 360.0)
        y = np.mod(base + y, 360.0)
    else:
        if base_heading_deg is not None:
            raise AnalysisError(f"a {device.kind} does not measure heading: no base heading")
        base = None
    q = device.quantization_deg
    if q > 0:
        y = q * np.round(y / q)
        if device.heading:
            y = np.mod(y, 360.0)
    parts["quantization"] = float(q * q / 12)
    total = sum(parts.values())
    t = np.arange(n) / fs
    for a in (t, x, y):
        a.setflags(write=False)
    return SimulatedRun(
        t=t,
        x=x,
        y=y,
        fs=fs,
        heading=bool(device.heading),
        sigma_analytic=math.sqrt(max(total, 0.0)),
        mean_analytic=float(device.mean_error_deg + nonlinear_mean),
        parts=parts,
        axis=axis,
        base_heading_deg=base,
        device=device.to_dict(),
        source=source,
        seed=int(seed),
        notes=tuple(notes),
    )


def _drift(device, n, fs, rng):
    """The drift process, deg, or None."""
    sd = device.drift_deg
    if not sd > 0:
        return None
    if device.drift_model == "sine":
        phase = rng.uniform(0, 2 * np.pi)
        t = np.arange(n) / fs
        return math.sqrt(2) * sd * np.sin(2 * np.pi * t / device.drift_period_s + phase)
    # AR(1) sampled at fs: d[k] = ρ d[k-1] + √(1−ρ²) σ w[k], started in its stationary law.
    rho = math.exp(-1.0 / (fs * device.drift_tau_s))
    w = rng.standard_normal(n)
    w[1:] *= math.sqrt(1 - rho * rho)
    return sd * lfilter([1.0], [1.0, -rho], w)


# --------------------------------------------------------------------------------------------
# Writers
# --------------------------------------------------------------------------------------------
def _iso(t0: datetime, seconds: np.ndarray) -> list[str]:
    """ISO-8601 UTC stamps with microseconds, ``2014-08-01T00:00:00.183000Z``."""
    base = t0.astimezone(UTC).replace(tzinfo=None)
    us = np.round(np.asarray(seconds) * 1e6).astype(np.int64)
    return [
        (base + timedelta(microseconds=int(u))).isoformat(timespec="microseconds") + "Z" for u in us
    ]


def _decimate(run: SimulatedRun, rate_hz: float | None) -> np.ndarray:
    """Indices of the samples kept for an output rate (must divide the run's rate)."""
    if rate_hz is None:
        return np.arange(run.t.size)
    if not rate_hz > 0:
        raise AnalysisError(f"rate_hz must be > 0, got {rate_hz!r}")
    step = run.fs / rate_hz
    if abs(step - round(step)) > 1e-9 * step or round(step) < 1:
        raise AnalysisError(f"output rate {rate_hz:g} Hz must divide the run's rate {run.fs:g} Hz")
    return np.arange(0, run.t.size, round(step))


def _heading_rounded(v: np.ndarray, decimals: int) -> np.ndarray:
    """Headings rounded to `decimals` and wrapped, so 359.9996 is written 0.000, not 360.000."""
    return np.mod(np.round(np.asarray(v, dtype=float), decimals), 360.0)


def _fmt(v: np.ndarray, decimals: int, decimal: str) -> list[str]:
    out = [f"{a:.{decimals}f}" for a in v]
    if decimal != ".":
        out = [s.replace(".", decimal) for s in out]
    return out


def write_csv(
    run: SimulatedRun,
    path,
    *,
    delimiter: str = ",",
    decimal: str = ".",
    time: str = "seconds",
    unit: str = "deg",
    t0: datetime | None = None,
    rate_hz: float | None = None,
) -> Path:
    """One CSV with time, reference and device columns.

    Header ``time_s,reference_deg,device_deg`` (``time="seconds"``, seconds from the start) or
    ``time_utc,reference_deg,device_deg`` (``time="iso"``, ISO-8601 UTC from `t0`, default
    :data:`DEFAULT_T0`). ``unit="rad"`` writes radians (``reference_rad``…). ``decimal=","``
    needs a delimiter other than a comma. Values have six decimals.
    """
    if decimal not in (".", ","):
        raise AnalysisError(f"decimal must be '.' or ',', got {decimal!r}")
    if decimal == delimiter:
        raise AnalysisError(f"decimal {decimal!r} and delimiter {delimiter!r} must differ")
    if unit not in ("deg", "rad"):
        raise AnalysisError(f"unit must be 'deg' or 'rad', got {unit!r}")
    if time not in ("seconds", "iso"):
        raise AnalysisError(f"time must be 'seconds' or 'iso', got {time!r}")
    idx = _decimate(run, rate_hz)
    k = 1.0 if unit == "deg" else math.pi / 180.0
    if time == "seconds":
        tcol, tname = _fmt(run.t[idx], 6, decimal), "time_s"
    else:
        tcol, tname = _iso(t0 or DEFAULT_T0, run.t[idx]), "time_utc"
    nd = 6 if unit == "deg" else 8
    x, y = run.x[idx], run.y[idx]
    if run.heading and unit == "deg":
        x, y = _heading_rounded(x, nd), _heading_rounded(y, nd)
    xs = _fmt(x * k, nd, decimal)
    ys = _fmt(y * k, nd, decimal)
    path = Path(path)
    with path.open("w", encoding="utf-8", newline="\n") as fh:
        fh.write(delimiter.join([tname, f"reference_{unit}", f"device_{unit}"]) + "\n")
        for row in zip(tcol, xs, ys, strict=True):
            fh.write(delimiter.join(row) + "\n")
    return path


def nmea_checksum(body: str) -> str:
    """NMEA 0183 checksum of the characters between ``$`` and ``*``: XOR, two hex digits."""
    cs = 0
    for ch in body.encode("ascii"):
        cs ^= ch
    return f"{cs:02X}"


def write_nmea(
    run: SimulatedRun,
    path,
    *,
    sentence: str = "HDT",
    talker: str = "HE",
    rate_hz: float | None = None,
    t0: datetime | None = None,
    logger_timestamps: bool = True,
    clock_offset_s: float = 0.0,
    channel: str = "device",
) -> Path:
    """The device (or reference) reading as NMEA 0183 sentences, one per line.

    Parameters
    ----------
    run : SimulatedRun
    path : path-like
    sentence : {"HDT", "HDG", "PASHR"}
        ``$--HDT,hhh.hh,T*cs`` (true heading), ``$--HDG,hhh.h,,,,*cs`` (magnetic heading, no
        deviation or variation), ``$PASHR,hhmmss.sss,hhh.hh,T,±rr.rr,±pp.pp,±0.00,0.000,0.000,
        0.000,1,0*cs`` (heading, roll, pitch; the run's angle goes to the field of its axis).
    talker : str
        Two-letter talker of HDT/HDG (PASHR is proprietary and has none).
    rate_hz : float, optional
        Output rate; must divide the run's rate. Default: the run's rate.
    t0 : datetime, optional
        UTC instant of the run's t = 0 on the device's clock; default :data:`DEFAULT_T0`.
    logger_timestamps : bool
        Prefix each line with an ISO-8601 logger time and a space, as the openrvdas logs do
        (``2014-08-01T00:00:00.183000Z $HEHDT,218.53,T*12``).
    clock_offset_s : float
        Added to every timestamp (the device logger's clock error), s.
    channel : {"device", "reference"}

    Notes
    -----
    The checksum is the XOR of the bytes between ``$`` and ``*`` (NMEA 0183 §5.3), written in
    upper-case hex. Headings are written with two decimals (HDG: one), so the log adds a
    rounding error of at most 0.005° (0.05°).
    """
    sentence = sentence.upper()
    if sentence not in ("HDT", "HDG", "PASHR"):
        raise AnalysisError(f"sentence must be HDT, HDG or PASHR, got {sentence!r}")
    if channel not in ("device", "reference"):
        raise AnalysisError(f"channel must be 'device' or 'reference', got {channel!r}")
    if sentence in ("HDT", "HDG") and not run.heading:
        raise AnalysisError(f"{sentence} carries a heading; this run is a {run.axis} angle")
    if len(talker) != 2 or not talker.isalnum():
        raise AnalysisError(f"talker must be two letters or digits, got {talker!r}")
    idx = _decimate(run, rate_hz)
    values = (run.y if channel == "device" else run.x)[idx]
    if run.heading:
        values = _heading_rounded(values, 1 if sentence == "HDG" else 2)
    times = run.t[idx] + float(clock_offset_s)
    t0 = t0 or DEFAULT_T0
    stamps = _iso(t0, times) if logger_timestamps else None
    path = Path(path)
    with path.open("w", encoding="ascii", newline="\n") as fh:
        for i, v in enumerate(values):
            if sentence == "HDT":
                body = f"{talker}HDT,{v:.2f},T"
            elif sentence == "HDG":
                body = f"{talker}HDG,{v:.1f},,,,"
            else:
                body = _pashr_body(run, v, t0, times[i])
            line = f"${body}*{nmea_checksum(body)}"
            fh.write(f"{stamps[i]} {line}\n" if stamps is not None else line + "\n")
    return path


def _pashr_body(run, v, t0, seconds):
    when = t0.astimezone(UTC) + timedelta(seconds=float(seconds))
    hms = when.strftime("%H%M%S") + f".{when.microsecond // 1000:03d}"
    heading, roll, pitch = 0.0, 0.0, 0.0
    if run.heading:
        heading = v
    elif run.axis == "pitch":
        pitch = v
    else:
        roll = v
    return (
        f"PASHR,{hms},{heading:06.2f},T,{roll:+06.2f},{pitch:+06.2f},+00.00,0.000,0.000,0.000,1,0"
    )


def write_pair(
    run: SimulatedRun,
    bench_path,
    device_path,
    *,
    bench_rate_hz: float | None = None,
    device_rate_hz: float | None = None,
    clock_offset_s: float = 0.0,
    sentence: str | None = None,
    talker: str = "HE",
    t0: datetime | None = None,
) -> dict:
    """Two files on their own clocks: the bench CSV and the device NMEA log.

    The bench file is ``time_utc,reference_deg`` (ISO-8601 from `t0` on the bench's clock) at
    `bench_rate_hz`; the device file is NMEA with logger timestamps at `device_rate_hz` on a
    clock `clock_offset_s` ahead of the bench's. `sentence` defaults to HDT for a heading run
    and PASHR otherwise.

    Returns
    -------
    dict
        ``bench_path``, ``device_path``, ``bench_rate_hz``, ``device_rate_hz``,
        ``clock_offset_s``, ``sentence``, ``t0`` (ISO).
    """
    t0 = t0 or DEFAULT_T0
    sentence = sentence or ("HDT" if run.heading else "PASHR")
    idx = _decimate(run, bench_rate_hz)
    bench_path = Path(bench_path)
    stamps = _iso(t0, run.t[idx])
    with bench_path.open("w", encoding="utf-8", newline="\n") as fh:
        fh.write("time_utc,reference_deg\n")
        x = _heading_rounded(run.x[idx], 6) if run.heading else run.x[idx]
        for s, v in zip(stamps, x, strict=True):
            fh.write(f"{s},{v:.6f}\n")
    write_nmea(
        run,
        device_path,
        sentence=sentence,
        talker=talker,
        rate_hz=device_rate_hz,
        t0=t0,
        clock_offset_s=clock_offset_s,
    )
    return {
        "bench_path": str(bench_path),
        "device_path": str(device_path),
        "bench_rate_hz": bench_rate_hz or run.fs,
        "device_rate_hz": device_rate_hz or run.fs,
        "clock_offset_s": float(clock_offset_s),
        "sentence": sentence,
        "t0": t0.astimezone(UTC).isoformat(),
    }
