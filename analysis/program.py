"""Bench motion programs: polyharmonic motion whose spectrum matches a sea-state profile.

The spectral method drives the bench with stationary pseudo-random polyharmonic motion whose
spectrum matches the ship's (Gryazin & Belova 2025, section on the bench program). For a target
one-sided PSD ``G(f)`` over a band the components

``x(t) = Σ A_i cos(2π f_i t + φ_i)``,  ``A_i = √(2 G(f_i) Δf_i)``,

with phases φ_i drawn from a seeded generator give a motion of variance ``Σ A_i²/2 = ∫ G df``
(formula (1) in hertz: the variance is the area under G). :func:`synthesize_program` builds such
a program inside a bench's limits; :func:`check_motion` compares the motion a bench actually
made with its target, band by band, in decibels.
"""

from __future__ import annotations

import hashlib
import io
import itertools
import json
import math
from dataclasses import dataclass, field

import numpy as np
from scipy import fft as sp_fft
from scipy import signal

from .errors import AnalysisError, BenchLimitError, RecordTooShortError
from .profiles import SeaStateProfile

__all__ = [
    "MOTION_ABORT_DB",
    "MOTION_ALARM_DB",
    "BenchLimits",
    "BenchProgram",
    "MotionCheck",
    "bench_limit_problems",
    "check_motion",
    "synthesize_program",
]

# The usual tolerances of the achieved motion spectrum against its target, ±dB per band
# (:func:`check_motion`): a band reaching the alarm level raises an alarm, one reaching the
# abort level makes the run invalid. The one definition: the web side's program defaults,
# forms and serializers use these.
MOTION_ALARM_DB = 3.0
MOTION_ABORT_DB = 6.0

_GRID_PER_PERIOD = 128  # samples per period of the highest component for the peak search


# --------------------------------------------------------------------------------------------
# Limits
# --------------------------------------------------------------------------------------------
def bench_limit_problems(
    *,
    max_angle_deg: float | None = None,
    max_rate_dps: float | None = None,
    max_accel_dps2: float | None = None,
    f_min_hz: float | None = None,
    f_max_hz: float | None = None,
) -> dict[str, str]:
    """What is wrong with a bench's limits: ``{limit name: problem}``, empty when they hold.

    The one definition of valid bench limits (:class:`BenchLimits` refuses what this names;
    the web side's bench forms and services word each problem for the user). Problems:
    ``"not_positive"`` (an angle, rate, acceleration or highest frequency that is not a finite
    number > 0), ``"negative"`` (a lowest frequency that is not a finite number ≥ 0),
    ``"empty_range"`` (on ``f_max_hz``: the frequency range does not end above its start;
    it takes the place of ``"not_positive"`` there). None means "not limited" and is never a
    problem.
    """
    out: dict[str, str] = {}
    for name, v in (
        ("max_angle_deg", max_angle_deg),
        ("max_rate_dps", max_rate_dps),
        ("max_accel_dps2", max_accel_dps2),
        ("f_max_hz", f_max_hz),
    ):
        if v is not None and not (math.isfinite(v) and v > 0):
            out[name] = "not_positive"
    if f_min_hz is not None and not (math.isfinite(f_min_hz) and f_min_hz >= 0):
        out["f_min_hz"] = "negative"
    if f_min_hz is not None and f_max_hz is not None and f_min_hz >= f_max_hz:
        out["f_max_hz"] = "empty_range"
    return out


@dataclass(frozen=True)
class BenchLimits:
    """What a motion bench can do about one axis.

    Parameters
    ----------
    max_angle_deg : float, optional
        Largest platform angle from the mid position, deg.
    max_rate_dps : float, optional
        Largest angular rate, deg/s.
    max_accel_dps2 : float, optional
        Largest angular acceleration, deg/s².
    f_min_hz, f_max_hz : float, optional
        Frequency range the bench reproduces, Hz.

    None means "not limited".
    """

    max_angle_deg: float | None = None
    max_rate_dps: float | None = None
    max_accel_dps2: float | None = None
    f_min_hz: float | None = None
    f_max_hz: float | None = None

    def __post_init__(self):
        problems = bench_limit_problems(**self.to_dict())
        for name, problem in problems.items():
            v = getattr(self, name)
            if problem == "not_positive":
                raise AnalysisError(f"bench limit {name} must be a finite number > 0, got {v!r}")
            if problem == "negative":
                raise AnalysisError(f"bench limit f_min_hz must be >= 0, got {v!r}")
            raise AnalysisError(
                f"bench f_min_hz={self.f_min_hz:g} must be below f_max_hz={self.f_max_hz:g}"
            )

    def to_dict(self) -> dict:
        """JSON-safe dict of the five limits (None = not limited)."""
        return {
            "max_angle_deg": self.max_angle_deg,
            "max_rate_dps": self.max_rate_dps,
            "max_accel_dps2": self.max_accel_dps2,
            "f_min_hz": self.f_min_hz,
            "f_max_hz": self.f_max_hz,
        }

    @classmethod
    def from_dict(cls, d: dict) -> BenchLimits:
        """Inverse of :meth:`to_dict`."""
        return cls(**{k: (None if d.get(k) is None else float(d[k])) for k in cls().to_dict()})


# --------------------------------------------------------------------------------------------
# The program
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class BenchProgram:
    """A polyharmonic bench motion program, periodic over `duration_s`.

    Attributes
    ----------
    program_id : str
        ``"BP-"`` and ten hex digits of a hash of the components (same inputs, same id).
    axis : str
        Bench axis (the profile's).
    profile : SeaStateProfile
        The target, unscaled.
    seed : int
        Seed of :func:`numpy.random.default_rng` that drew the phases.
    duration_s : float
        Period T of the motion, s; every ``f_i`` is a multiple of 1/T.
    f_hz, amplitude_deg, phase_rad, df_hz : ndarray
        Component frequencies (Hz), amplitudes after scaling (deg), phases (rad) and the
        widths of their frequency cells (Hz).
    scale : float
        Factor applied to the amplitudes to fit the bench limits (1 when none was needed).
    limits : BenchLimits
    peaks : dict
        Upper bounds of ``|angle|`` (deg), ``|rate|`` (deg/s) and ``|accel|`` (deg/s²) of the
        scaled motion (keys ``angle_deg``, ``rate_dps``, ``accel_dps2``), and the sums
        ``Σ A_i``, ``Σ A_i ω_i``, ``Σ A_i ω_i²`` that bound them crudely (``*_sum`` keys).
    notes : tuple of str
        Plain sentences: scaling, frequency grid.

    Notes
    -----
    ``x(t) = Σ A_i cos(2π f_i t + φ_i)`` (deg), ``x'(t) = −Σ A_i ω_i sin(…)``,
    ``x''(t) = −Σ A_i ω_i² cos(…)``, ``ω_i = 2π f_i``; variance ``Σ A_i²/2``.
    """

    program_id: str
    axis: str
    profile: SeaStateProfile
    seed: int
    duration_s: float
    f_hz: np.ndarray
    amplitude_deg: np.ndarray
    phase_rad: np.ndarray
    df_hz: np.ndarray
    scale: float = 1.0
    limits: BenchLimits = field(default_factory=BenchLimits)
    peaks: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def __post_init__(self):
        arrays = {}
        for name in ("f_hz", "amplitude_deg", "phase_rad", "df_hz"):
            a = np.array(getattr(self, name), dtype=float).ravel()
            a.setflags(write=False)
            arrays[name] = a
        n = arrays["f_hz"].size
        if n == 0 or any(a.size != n for a in arrays.values()):
            raise AnalysisError("program needs f_hz, amplitude_deg, phase_rad, df_hz of one length")
        for name, a in arrays.items():
            object.__setattr__(self, name, a)
        object.__setattr__(self, "notes", tuple(self.notes))

    # -- properties -----------------------------------------------------------------------
    @property
    def n_components(self) -> int:
        """Number of harmonic components."""
        return int(self.f_hz.size)

    @property
    def variance(self) -> float:
        """Variance of the motion, deg²: ``Σ A_i²/2``."""
        return float(np.sum(self.amplitude_deg**2) / 2)

    @property
    def sigma(self) -> float:
        """Standard deviation of the motion, deg."""
        return math.sqrt(self.variance)

    @property
    def target_variance(self) -> float:
        """Variance the program is built for: the profile's ``∫ G df`` times ``scale²``, deg²."""
        return self.profile.variance * self.scale**2

    @property
    def harmonics(self) -> np.ndarray:
        """Complex amplitudes ``c_i = A_i e^{jφ_i}``: ``x(t) = Re Σ c_i e^{j2πf_i t}``."""
        return self.amplitude_deg * np.exp(1j * self.phase_rad)

    @property
    def cell_edges_hz(self) -> np.ndarray:
        """Edges of the components' frequency cells, Hz (n + 1 values tiling the band)."""
        lo, hi = self.profile.band
        return np.concatenate(([lo], (self.f_hz[1:] + self.f_hz[:-1]) / 2, [hi]))

    # -- the motion -----------------------------------------------------------------------
    def motion(self, t) -> np.ndarray:
        """Bench angle at times `t` (s), deg."""
        return _harmonic_sum(t, self.f_hz, self.harmonics)

    def rate(self, t) -> np.ndarray:
        """Bench angular rate at times `t` (s), deg/s."""
        return _harmonic_sum(t, self.f_hz, self.harmonics * (2j * np.pi * self.f_hz))

    def accel(self, t) -> np.ndarray:
        """Bench angular acceleration at times `t` (s), deg/s²."""
        return _harmonic_sum(t, self.f_hz, self.harmonics * -((2 * np.pi * self.f_hz) ** 2))

    def sample(self, fs: float, duration_s: float | None = None, *, derivative: int = 0):
        """The motion (or its `derivative`-th derivative) on ``t = n/fs``, ``0 <= t < duration``.

        Returns ``(t, values)``. When ``fs·T`` is an integer the samples come from an inverse
        FFT over one period (exact, O(N log N)); otherwise from the direct sum.
        """
        if not fs > 0:
            raise AnalysisError(f"fs must be > 0 Hz, got {fs!r}")
        duration_s = self.duration_s if duration_s is None else float(duration_s)
        n = round(duration_s * fs)
        c = self.harmonics * (2j * np.pi * self.f_hz) ** derivative
        t = np.arange(n) / fs
        return t, _uniform_sum(self.f_hz, c, self.duration_s, fs, n)

    # -- output ---------------------------------------------------------------------------
    def to_csv(self, fs: float, *, duration_s: float | None = None, path=None) -> str:
        """Time table for the bench controller, as text (and written to `path` if given).

        Header lines start with ``#`` (program id, profile, seed, components, period, scale,
        variance, rate), then the columns ``t_s,angle_deg,rate_dps`` at ``fs`` Hz over
        `duration_s` (default: one period).
        """
        t, angle = self.sample(fs, duration_s)
        _, rate = self.sample(fs, duration_s, derivative=1)
        buf = io.StringIO()
        for line in self._header_lines():
            buf.write(f"# {line}\n")
        buf.write(f"# fs_hz: {fs:g}\n")
        buf.write("t_s,angle_deg,rate_dps\n")
        np.savetxt(buf, np.column_stack([t, angle, rate]), fmt="%.6f", delimiter=",")
        text = buf.getvalue()
        if path is not None:
            with open(path, "w", encoding="utf-8", newline="\n") as fh:
                fh.write(text)
        return text

    def components_csv(self) -> str:
        """The component table: ``index,f_hz,period_s,amplitude_deg,phase_rad,df_hz``."""
        buf = io.StringIO()
        for line in self._header_lines():
            buf.write(f"# {line}\n")
        buf.write("index,f_hz,period_s,amplitude_deg,phase_rad,df_hz\n")
        for i, (f, a, p, d) in enumerate(
            zip(self.f_hz, self.amplitude_deg, self.phase_rad, self.df_hz, strict=True)
        ):
            buf.write(f"{i},{f:.12g},{1 / f:.9g},{a:.12g},{p:.12g},{d:.12g}\n")
        return buf.getvalue()

    def _header_lines(self):
        return [
            f"dynerr bench program {self.program_id}",
            f"profile: {self.profile.name} (axis {self.axis})",
            f"seed: {self.seed}",
            f"components: {self.n_components}",
            f"period_s: {self.duration_s:g}",
            f"scale: {self.scale:.6g}",
            f"variance_deg2: {self.variance:.9g}",
        ]

    def to_dict(self) -> dict:
        """JSON-safe dict of the program (with its profile and limits)."""
        return {
            "program_id": self.program_id,
            "axis": self.axis,
            "profile": self.profile.to_dict(),
            "seed": self.seed,
            "duration_s": self.duration_s,
            "f_hz": self.f_hz.tolist(),
            "amplitude_deg": self.amplitude_deg.tolist(),
            "phase_rad": self.phase_rad.tolist(),
            "df_hz": self.df_hz.tolist(),
            "scale": self.scale,
            "limits": self.limits.to_dict(),
            "peaks": dict(self.peaks),
            "notes": list(self.notes),
            "n_components": self.n_components,
            "variance_deg2": self.variance,
            "sigma_deg": self.sigma,
        }

    @classmethod
    def from_dict(cls, d: dict) -> BenchProgram:
        """Inverse of :meth:`to_dict`."""
        try:
            return cls(
                program_id=str(d["program_id"]),
                axis=str(d["axis"]),
                profile=SeaStateProfile.from_dict(d["profile"]),
                seed=int(d["seed"]),
                duration_s=float(d["duration_s"]),
                f_hz=d["f_hz"],
                amplitude_deg=d["amplitude_deg"],
                phase_rad=d["phase_rad"],
                df_hz=d["df_hz"],
                scale=float(d.get("scale", 1.0)),
                limits=BenchLimits.from_dict(d.get("limits") or {}),
                peaks=dict(d.get("peaks") or {}),
                notes=tuple(d.get("notes") or ()),
            )
        except KeyError as exc:
            raise AnalysisError(f"program dict lacks the key {exc.args[0]!r}") from None


# --------------------------------------------------------------------------------------------
# Synthesis
# --------------------------------------------------------------------------------------------
def synthesize_program(
    profile: SeaStateProfile,
    *,
    limits: BenchLimits,
    seed: int,
    n_components: int | None = None,
    duration_s: float = 900.0,
    on_exceed: str = "error",
) -> BenchProgram:
    """Polyharmonic bench program reproducing `profile` within the bench's `limits`.

    Parameters
    ----------
    profile : SeaStateProfile
        The target PSD of the angle, deg²/Hz.
    limits : BenchLimits
    seed : int
        Seed of :func:`numpy.random.default_rng`; the phases are ``rng.uniform(0, 2π, n)``.
    n_components : int, optional
        About how many components; the spacing becomes the nearest multiple of ``1/T`` to
        ``band width / n_components``. Default: one component per ``1/T`` (every frequency
        the duration resolves).
    duration_s : float
        Period T of the program, s (15 minutes by default, as in the paper).
    on_exceed : {"error", "scale"}
        What to do when the motion exceeds the bench's angle, rate or acceleration: raise
        :class:`BenchLimitError`, or scale all amplitudes down by the smallest ratio
        ``limit/peak`` (recorded as ``scale`` and in ``notes``). A band outside the bench's
        frequency range always raises: scaling cannot fix it.

    Returns
    -------
    BenchProgram

    Notes
    -----
    Frequencies ``f_i = k_i/T`` (k_i integers, equal spacing ``Δf = m/T``) make the motion
    periodic over T, so a record of a whole number of periods has each component exactly on a
    Fourier bin (a leakage-free spectral check). Each component stands for a cell of the band
    ``[f_i − Δf/2, f_i + Δf/2]``; the first and last cells are stretched or shrunk (by less than
    Δf/2) to end at the band edges, so the cells tile the band. The amplitude is

    ``A_i = √(2 Ḡ_i Δf_i)``,  ``Ḡ_i Δf_i = ∫_{cell i} G df``,

    i.e. ``G(f_i)`` is taken as the mean of G over the cell (the same thing for G linear in the
    cell, and exact for a peaked G on a coarse grid); hence ``Σ A_i²/2 = ∫_band G df``
    exactly.

    Peaks: the motion and its two derivatives are sampled over one period by an inverse FFT
    with a step ``h <= 1/(128 f_max)``; the largest sample plus ``M h²/8`` bounds the true peak
    (Taylor's theorem at the extremum, M the bound ``Σ A_i ω_i^(d+2)`` on the next-but-one
    derivative), so a program inside the limits by this bound is inside them everywhere.
    """
    if not isinstance(profile, SeaStateProfile):
        raise AnalysisError("synthesize_program needs a SeaStateProfile")
    if on_exceed not in ("error", "scale"):
        raise AnalysisError(f"on_exceed must be 'error' or 'scale', got {on_exceed!r}")
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise AnalysisError(f"duration_s must be > 0 s, got {duration_s!r}")
    seed = int(seed)
    T = float(duration_s)
    lo, hi = profile.band
    width_bins = (hi - lo) * T
    if width_bins < 1:
        raise RecordTooShortError(
            f"a program of {T:g} s resolves 1/T = {1 / T:.4g} Hz, wider than the band "
            f"({lo:g}, {hi:g}) Hz",
            duration_s=T,
            required_s=1 / (hi - lo),
        )
    if n_components is None:
        m = 1
    else:
        if int(n_components) < 1:
            raise AnalysisError(f"n_components must be >= 1, got {n_components!r}")
        if n_components > width_bins + 1:
            raise AnalysisError(
                f"n_components={n_components} exceeds the {int(width_bins)} frequencies k/T "
                f"in the band ({lo:g}, {hi:g}) Hz for T = {T:g} s"
            )
        m = max(1, round(width_bins / int(n_components)))
    k_first = max(1, math.floor(lo * T + m / 2 + 0.5))
    k_last_max = math.floor(hi * T - m / 2 + 0.5)
    k_last_max = min(k_last_max, math.floor(hi * T + 1e-9))
    if k_first > hi * T + 1e-9:
        raise AnalysisError(
            f"no frequency k/T (T = {T:g} s) with the spacing {m / T:.4g} Hz fits in the band "
            f"({lo:g}, {hi:g}) Hz; ask for more components or a longer duration"
        )
    k_last_max = max(k_last_max, k_first)
    k = np.arange(k_first, k_last_max + 1, m)
    f = k / T
    edges = np.concatenate(([lo], (f[1:] + f[:-1]) / 2, [hi]))
    cell_var = np.array([profile.band_variance(a, b) for a, b in itertools.pairwise(edges)])
    A = np.sqrt(2.0 * cell_var)
    rng = np.random.default_rng(seed)
    phi = rng.uniform(0.0, 2.0 * np.pi, f.size)
    notes = [
        f"{f.size} components {f[0]:.5g}-{f[-1]:.5g} Hz every {m / T:.5g} Hz "
        f"(multiples of 1/T, T = {T:g} s)",
    ]

    _check_band(f, limits)
    peaks = _peaks(f, A * np.exp(1j * phi), T)
    checks = [
        ("max_angle_deg", "peak angle", peaks["angle_deg"], limits.max_angle_deg, "deg"),
        ("max_rate_dps", "peak rate", peaks["rate_dps"], limits.max_rate_dps, "deg/s"),
        (
            "max_accel_dps2",
            "peak acceleration",
            peaks["accel_dps2"],
            limits.max_accel_dps2,
            "deg/s²",
        ),
    ]
    over = [
        (name, what, v, lim, u) for name, what, v, lim, u in checks if lim is not None and v > lim
    ]
    scale = 1.0
    if over:
        if on_exceed == "error":
            name, what, v, lim, u = max(over, key=lambda c: c[2] / c[3])
            raise BenchLimitError(
                f"program exceeds the bench's {name}: {what} {v:.4g} {u} > limit {lim:g} {u} "
                f"(profile {profile.name!r}, σ = {profile.sigma:.4g} deg); use on_exceed='scale' "
                f"to scale it down by {lim / v:.4f}",
                limit=name,
                value=float(v),
                allowed=float(lim),
            )
        name, what, v, lim, u = min(over, key=lambda c: c[3] / c[2])
        scale = lim / v
        A = A * scale
        peaks = {key: val * scale for key, val in peaks.items()}
        notes.append(
            f"amplitudes scaled by {scale:.6f} (variance x{scale**2:.4f}) to keep the {what} "
            f"within the bench's {name} = {lim:g} {u}"
        )
    program_id = _program_id(profile, seed, k, A, T)
    return BenchProgram(
        program_id=program_id,
        axis=profile.axis,
        profile=profile,
        seed=seed,
        duration_s=T,
        f_hz=f,
        amplitude_deg=A,
        phase_rad=phi,
        df_hz=np.diff(edges),
        scale=scale,
        limits=limits,
        peaks=peaks,
        notes=tuple(notes),
    )


def _check_band(f, limits):
    if limits.f_min_hz is not None and f[0] < limits.f_min_hz:
        raise BenchLimitError(
            f"program's lowest frequency {f[0]:.4g} Hz is below the bench's f_min_hz = "
            f"{limits.f_min_hz:g} Hz; restrict the profile's band (SeaStateProfile.resample)",
            limit="f_min_hz",
            value=float(f[0]),
            allowed=float(limits.f_min_hz),
        )
    if limits.f_max_hz is not None and f[-1] > limits.f_max_hz:
        raise BenchLimitError(
            f"program's highest frequency {f[-1]:.4g} Hz is above the bench's f_max_hz = "
            f"{limits.f_max_hz:g} Hz; restrict the profile's band (SeaStateProfile.resample)",
            limit="f_max_hz",
            value=float(f[-1]),
            allowed=float(limits.f_max_hz),
        )


def _peaks(f, c, T):
    """Upper bounds of |x|, |x'|, |x''| over a period (sampled maximum + Taylor term)."""
    w = 2 * np.pi * f
    A = np.abs(c)
    n = sp_fft.next_fast_len(max(1024, math.ceil(_GRID_PER_PERIOD * f[-1] * T)))
    h = T / n
    out = {}
    for d, key in ((0, "angle_deg"), (1, "rate_dps"), (2, "accel_dps2")):
        sampled = np.max(np.abs(_uniform_sum(f, c * (1j * w) ** d, T, n / T, n)))
        curvature = float(np.sum(A * w ** (d + 2)))
        out[key] = float(sampled + curvature * h * h / 8)
        out[key.split("_")[0] + "_sum"] = float(np.sum(A * w**d))
    return out


def _program_id(profile, seed, k, A, T):
    payload = json.dumps(
        {
            "profile": profile.name,
            "axis": profile.axis,
            "seed": seed,
            "T": T,
            "k": [int(v) for v in k],
            "A": [round(float(a), 12) for a in A],
        },
        sort_keys=True,
    )
    return "BP-" + hashlib.sha256(payload.encode()).hexdigest()[:10]


def _harmonic_sum(t, f, c):
    """``Re Σ c_i e^{j2πf_i t}`` at arbitrary times, in blocks to bound memory."""
    t = np.asarray(t, dtype=float)
    flat = t.ravel()
    out = np.empty(flat.size)
    block = max(1, 2**20 // max(f.size, 1))
    w = 2 * np.pi * f
    for i in range(0, flat.size, block):
        tb = flat[i : i + block]
        ph = np.outer(tb, w)
        out[i : i + block] = np.cos(ph) @ c.real - np.sin(ph) @ c.imag
    return out.reshape(t.shape)


def _uniform_sum(f, c, period_s, fs, n):
    """``Re Σ c_i e^{j2πf_i t}`` on ``t = k/fs``, k = 0 … n−1.

    With ``M = fs·T`` an integer and every ``f_i·T`` an integer the signal is periodic in
    M samples: one inverse FFT of length M gives a period (exact; aliased frequencies fold
    onto their true sample values), tiled to n samples. Otherwise the direct sum.
    """
    M = fs * period_s
    k = f * period_s
    if (
        abs(M - round(M)) < 1e-9 * max(M, 1)
        and np.all(np.abs(k - np.round(k)) < 1e-6)
        and round(M) >= 1
    ):
        M = round(M)
        X = np.zeros(M, dtype=complex)
        np.add.at(X, np.round(k).astype(np.int64) % M, c * M)
        period = sp_fft.ifft(X).real
        reps = -(-n // M)
        return np.tile(period, reps)[:n]
    return _harmonic_sum(np.arange(n) / fs, f, c)


# --------------------------------------------------------------------------------------------
# Checking a recorded motion
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class MotionCheck:
    """Verdict on a recorded bench motion against its target.

    Attributes
    ----------
    valid : bool
        False when any band is outside the abort level (the run must not be used).
    status : {"ok", "alarm", "abort"}
        The worst band's status.
    bands : tuple of tuple
        ``(f_lo, f_hi, target_var, achieved_var, level_db, status)`` per band: Hz, Hz, deg²,
        deg², dB = ``10 log10(achieved/target)``, status.
    f : ndarray
        Frequencies of the achieved PSD, Hz.
    psd : ndarray
        Achieved one-sided PSD, deg²/Hz (periodogram of the whole record, Hann window).
    target_psd : ndarray
        Target PSD at `f`, deg²/Hz.
    message : str
        One sentence for the operator.
    total_target_var, total_achieved_var, total_level_db : float
        The same over the whole target band.
    alarm_db, abort_db : float
        The levels used.
    window : str
        Periodogram window used.
    n_used : int
        Samples used (a program target's record is cut to whole periods).
    notes : tuple of str
    sub_bands : tuple of tuple
        The bands' own levels before the weak ones were merged (only bands narrower than
        8 bins merged): ``(f_lo, f_hi, target_var, achieved_var, level_db, status, band,
        fraction)``, ``band`` the index in `bands` it was merged into and ``fraction`` its
        share of the target variance. A weak band (at least a tenth of `min_fraction`)
        beyond the alarm or abort level makes an ``"ok"`` run ``"alarm"`` (never ``"abort"``:
        its level is that of < `min_fraction` of the motion); weaker ones are only listed.
    """

    valid: bool
    status: str
    bands: tuple
    f: np.ndarray
    psd: np.ndarray
    target_psd: np.ndarray
    message: str
    total_target_var: float
    total_achieved_var: float
    total_level_db: float
    alarm_db: float
    abort_db: float
    window: str = "hann"
    n_used: int = 0
    notes: tuple[str, ...] = ()
    sub_bands: tuple = ()

    def to_dict(self, arrays: bool = False) -> dict:
        """JSON-safe dict; with ``arrays=True`` also the curves ``f``, ``psd``, ``target_psd``."""
        out = {
            "valid": self.valid,
            "status": self.status,
            "message": self.message,
            "alarm_db": self.alarm_db,
            "abort_db": self.abort_db,
            "window": self.window,
            "n_used": self.n_used,
            "notes": list(self.notes),
            "total_target_var_deg2": self.total_target_var,
            "total_achieved_var_deg2": self.total_achieved_var,
            "total_level_db": _finite_or_none(self.total_level_db),
            "bands": [
                {
                    "f_lo_hz": b[0],
                    "f_hi_hz": b[1],
                    "target_var_deg2": b[2],
                    "achieved_var_deg2": b[3],
                    "level_db": _finite_or_none(b[4]),
                    "status": b[5],
                }
                for b in self.bands
            ],
            "sub_bands": [
                {
                    "f_lo_hz": b[0],
                    "f_hi_hz": b[1],
                    "target_var_deg2": b[2],
                    "achieved_var_deg2": b[3],
                    "level_db": _finite_or_none(b[4]),
                    "status": b[5],
                    "band": b[6],
                    "fraction": b[7],
                }
                for b in self.sub_bands
            ],
        }
        if arrays:
            out["f"] = self.f.tolist()
            out["psd"] = self.psd.tolist()
            out["target_psd"] = self.target_psd.tolist()
        return out


def check_motion(
    x,
    fs: float,
    target: SeaStateProfile | BenchProgram,
    *,
    alarm_db: float = MOTION_ALARM_DB,
    abort_db: float = MOTION_ABORT_DB,
    n_bands: int | None = None,
    min_fraction: float = 0.01,
    window: str | None = None,
) -> MotionCheck:
    """Compare a recorded bench motion with its target, band by band.

    Parameters
    ----------
    x : array_like
        Recorded bench angle, deg, sampled uniformly at `fs`.
    fs : float
        Sampling rate, Hz; ``fs/2`` must exceed the target band's upper edge.
    target : SeaStateProfile or BenchProgram
        A profile (target ``∫ G df`` per band) or the program the bench ran (target
        ``Σ A_i²/2`` of its components per band: the scaled motion as commanded).
    alarm_db, abort_db : float
        A band whose level ``|10 log10(achieved/target)|`` reaches `alarm_db` raises an alarm
        (the run stays valid); one that reaches `abort_db` aborts: the run is invalid.
    n_bands : int, optional
        Number of bands of equal width in log-frequency the target band is split into
        before merging. Default: third-octave bands, ``ceil(3 log2(f_hi/f_lo))``.
    min_fraction : float
        Bands holding less than this fraction of the target variance are merged into their
        weaker neighbour (repeatedly), so the spectrum's tails are judged together.
    window : {"boxcar", "hann"}, optional
        Periodogram window. Default: for a program target and a record at least one period
        long (with ``fs·T`` whole samples), the record is cut to its whole periods and the
        window is ``"boxcar"``: every component then sits on one Fourier bin and the band
        areas are exact. Otherwise ``"hann"``: a random-phase line spectrum or a random
        motion then scatters by about ``1/√ν`` per band (ν the band's degrees of freedom, two
        per bin), and the first and last bins of a band share power with the neighbours.

    Returns
    -------
    MotionCheck

    Notes
    -----
    Fractional-octave bands with ±`alarm_db`/±`abort_db` tolerances are the usual control
    check of random-vibration testing (alarm and abort lines a few dB either side of the
    reference PSD); here the level is that of the band's variance. A band where the target
    power is negligible gives a meaningless dB level, hence the merging (`min_fraction`); a
    band narrower than eight frequency bins of the record (``8 fs/N``) is merged too, as its
    area would be dominated by the spread of the components at its edges.

    The achieved variance of a band is the area of the periodogram (mean removed, density
    scaling, :func:`scipy.signal.periodogram`) over the band, ``Σ P_k Δf`` for
    ``f_lo <= f_k < f_hi``: by Parseval's theorem the record's variance in that band (up to the
    window's spread of a bin or two at the edges when the record is not whole periods). The
    target variance of a band of a program counts the components in the same half-open band,
    so a program's own motion over whole periods gives 0 dB in every band to rounding.

    Merging must not hide a band: each band's own level is kept in ``sub_bands``, and one
    that is off by the alarm level or more (e.g. −7 dB in a band holding < 1 % of the
    variance) raises an alarm with its own level in the message.
    """
    x = np.asarray(x, dtype=float).ravel()
    if not fs > 0:
        raise AnalysisError(f"fs must be > 0 Hz, got {fs!r}")
    if x.size < 16 or not np.all(np.isfinite(x)):
        raise AnalysisError("the recorded motion must hold at least 16 finite samples")
    if not 0 < alarm_db < abort_db:
        raise AnalysisError(f"need 0 < alarm_db < abort_db, got {alarm_db!r}, {abort_db!r}")
    profile, program = _motion_target(target)
    lo, hi, n_bands = _motion_band(profile, program, fs, n_bands)
    duration = x.size / fs
    df = 1.0 / duration
    min_width = 8 * df
    if hi - lo < min_width:
        raise RecordTooShortError(
            f"a {duration:.4g} s record resolves {df:.3g} Hz: too coarse to check the band "
            f"({lo:g}, {hi:g}) Hz (8 bins at least)",
            duration_s=duration,
            required_s=8 / (hi - lo),
        )
    notes: list[str] = []
    if window is None:
        x, window = _motion_window(x, fs, program, duration, notes)
    if window not in ("boxcar", "hann"):
        raise AnalysisError(f"window must be 'boxcar' or 'hann', got {window!r}")
    duration = x.size / fs
    df = 1.0 / duration
    min_width = 8 * df
    f, psd = signal.periodogram(x, fs=fs, window=window, detrend="constant", scaling="density")
    target_var = _target_variance(profile, program)

    def achieved_var(a, b):
        sel = (f >= a) & (f < b)
        return float(np.sum(psd[sel]) * df)

    top = np.nextafter(hi, np.inf)  # the last band is closed: a component at f_hi counts
    edges = np.geomspace(lo, hi, n_bands + 1)
    edges[0], edges[-1] = lo, top
    # bands wide enough to be judged on their own (8 bins), before the weak ones are merged
    own_edges = _merge_bands(list(edges), target_var, 0.0, min_width)
    edges = _merge_bands(list(own_edges), target_var, min_fraction, min_width)
    total_t = target_var(lo, top)
    if not total_t > 0:
        raise AnalysisError("the target has no power in its band")

    bands = []
    for a, b in itertools.pairwise(edges):
        tv, av = target_var(a, b), achieved_var(a, b)
        lvl = _level_db(av, tv)
        bands.append((float(a), float(min(b, hi)), tv, av, lvl, _status(lvl, alarm_db, abort_db)))
    sub_bands = _sub_bands(
        own_edges, edges, hi, target_var, achieved_var, total_t, min_fraction, alarm_db, abort_db
    )
    tot_a = achieved_var(lo, top)
    tot_lvl = _level_db(tot_a, total_t)
    status, message = _motion_verdict(bands, sub_bands, tot_lvl, alarm_db, abort_db)
    scale2 = 1.0 if program is None else program.scale**2
    return MotionCheck(
        valid=status != "abort",
        status=status,
        bands=tuple(bands),
        f=f,
        psd=psd,
        target_psd=profile.density(f) * scale2,
        message=message,
        total_target_var=total_t,
        total_achieved_var=tot_a,
        total_level_db=tot_lvl,
        alarm_db=float(alarm_db),
        abort_db=float(abort_db),
        window=window,
        n_used=int(x.size),
        notes=tuple(notes),
        sub_bands=tuple(sub_bands),
    )


def _motion_target(target):
    """``(profile, program)`` of a check's target; `program` is None for a profile."""
    if isinstance(target, BenchProgram):
        return target.profile, target
    if isinstance(target, SeaStateProfile):
        return target, None
    raise AnalysisError("target must be a SeaStateProfile or a BenchProgram")


def _motion_band(profile, program, fs, n_bands):
    """The band checked ``(lo, hi)`` and its number of bands before merging."""
    lo, hi = profile.band
    if lo <= 0:
        lo = (program.f_hz[0] / 2) if program is not None else profile.f[profile.f > 0][0]
    if hi >= fs / 2:
        raise AnalysisError(
            f"record at {fs:g} Hz (Nyquist {fs / 2:g} Hz) cannot show the target band up to "
            f"{hi:g} Hz"
        )
    if n_bands is None:
        n_bands = max(1, math.ceil(3 * math.log2(hi / lo) - 1e-9))
    n_bands = int(n_bands)
    if n_bands < 1:
        raise AnalysisError(f"n_bands must be >= 1, got {n_bands!r}")
    return lo, hi, n_bands


def _motion_window(x, fs, program, duration, notes):
    """The default periodogram window: boxcar over whole program periods, else Hann.

    Returns the record (cut to its whole periods for boxcar) and the window.
    """
    if program is None:
        return x, "hann"
    periods = math.floor(duration / program.duration_s + 1e-9)
    n_whole = periods * program.duration_s * fs
    if periods >= 1 and abs(n_whole - round(n_whole)) < 1e-6:
        if round(n_whole) < x.size:
            notes.append(
                f"used the first {periods} whole period(s) of the program "
                f"({round(n_whole)} of {x.size} samples)"
            )
        return x[: round(n_whole)], "boxcar"
    notes.append(
        "the record is not a whole number of program periods: Hann window, "
        "band levels carry some leakage"
    )
    return x, "hann"


def _target_variance(profile, program):
    """The target variance of a band ``[a, b)``: the profile's area or the program's power."""
    if program is None:

        def target_var(a, b):
            return profile.band_variance(a, b)
    else:

        def target_var(a, b):
            sel = (program.f_hz >= a) & (program.f_hz < b)
            return float(np.sum(program.amplitude_deg[sel] ** 2) / 2)

    return target_var


def _sub_bands(
    own_edges, edges, hi, target_var, achieved_var, total_t, min_fraction, alarm_db, abort_db
):
    """Each band's own level before merging, with the merged band it went into."""
    sub_bands = []
    for a, b in itertools.pairwise(own_edges):
        tv, av = target_var(a, b), achieved_var(a, b)
        lvl = _level_db(av, tv)
        k = int(np.searchsorted(edges, a, side="right")) - 1
        sub_bands.append(
            (
                float(a),
                float(min(b, hi)),
                tv,
                av,
                lvl,
                # a weak band alone never invalidates a run: beyond the abort level it alarms;
                # one with next to no target power (< min_fraction/10) is listed, not judged
                "alarm"
                if tv >= 0.1 * min_fraction * total_t and _status(lvl, alarm_db, abort_db) != "ok"
                else "ok",
                k,
                tv / total_t,
            )
        )
    return sub_bands


def _motion_verdict(bands, sub_bands, tot_lvl, alarm_db, abort_db):
    """The check's status (the worst band, or an alarming merged weak band) and message."""
    merged = [sb for sb in sub_bands if sum(1 for x in sub_bands if x[6] == sb[6]) > 1]
    order = {"ok": 0, "alarm": 1, "abort": 2}
    worst: tuple = max(bands, key=lambda b: (order[b[5]], abs(b[4])))
    status = worst[5]
    weak = max(merged, key=lambda b: (order[b[5]], abs(b[4])), default=None)
    if weak is not None and weak[5] == "alarm" and status == "ok":
        status, worst = "alarm", weak
    where = f"{worst[0]:.4g}-{worst[1]:.4g} Hz at {worst[4]:+.2f} dB"
    if weak is not None and worst is weak:
        where += (
            f" (a weak band, {100 * weak[7]:.2g} % of the target variance, "
            f"merged into {bands[weak[6]][0]:.4g}-{bands[weak[6]][1]:.4g} Hz "
            f"at {bands[weak[6]][4]:+.2f} dB)"
        )
    if status == "ok":
        message = (
            f"motion matches the target: worst band {where} (alarm {alarm_db:g} dB, "
            f"abort {abort_db:g} dB); total {tot_lvl:+.2f} dB"
        )
    elif status == "alarm":
        message = (
            f"ALARM: band {where} is beyond the alarm level {alarm_db:g} dB; the run is valid "
            f"but the bench's reproduction should be checked"
        )
    else:
        message = (
            f"ABORT: band {where} is beyond the abort level {abort_db:g} dB; the run is invalid"
        )
    return status, message


def _merge_bands(edges, target_var, min_fraction, min_width):
    """Remove inner edges until every band is wide enough and holds enough target power.

    The weakest offending band is merged with its weaker neighbour, one at a time.
    """
    total = target_var(edges[0], edges[-1])
    while len(edges) > 2:
        var = np.array([target_var(a, b) for a, b in itertools.pairwise(edges)])
        width = np.diff(edges)
        bad = (var < min_fraction * total) | (width < min_width)
        if not bad.any():
            break
        i = int(np.flatnonzero(bad)[np.argmin(var[bad])])
        if i == 0:
            j = 1
        elif i == len(var) - 1:
            j = i - 1
        else:
            j = i - 1 if var[i - 1] <= var[i + 1] else i + 1
        del edges[max(i, j)]  # the edge between bands i and j
    return np.array(edges)


def _level_db(achieved, target):
    """``10 log10(achieved/target)``: −inf for no achieved power, 0 for no target power."""
    if not target > 0:
        return 0.0
    return 10 * math.log10(achieved / target) if achieved > 0 else -math.inf


def _status(level_db, alarm_db, abort_db):
    a = abs(level_db)
    if a >= abort_db:
        return "abort"
    if a >= alarm_db:
        return "alarm"
    return "ok"


def _finite_or_none(v):
    return float(v) if math.isfinite(v) else None
