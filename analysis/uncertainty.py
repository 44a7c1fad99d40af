"""Uncertainty budget of the dynamic-mode σ (GUM, JCGM 100:2008; EA-4/02 M:2022).

The spectral method (:mod:`analysis.spectral`) estimates the standard deviation σ of a
device's error ``ε = y − θ`` from a bench run, with ``θ`` the true motion. What is measured
is ``ε_m = y − x``, with ``x`` the bench's reference angle, which is not exactly ``θ``. The
reference's calibration certificate states how far from ``θ`` it may be: a random (reading)
error, a scale error and a time-stamping (synchronisation) error. This module propagates
those, the sampling of σ̂ itself and the device's resolution to a combined standard
uncertainty ``u_c(σ)``, its effective degrees of freedom and an expanded uncertainty ``U``.

Measurement model
-----------------
The reference reads ``x(t) = θ(t) + κ·θ(t) + δ·θ̇(t) + r(t)``: ``κ`` its relative scale
error, ``δ`` its time offset against the device (s, first order in δ), ``r`` its random
error, of variance ``v_r``, independent of everything else. Then ``ε_m = ε − κθ − δθ̇ − r``
and, ``θ`` and ``θ̇`` being uncorrelated for a stationary motion,

    σ̂² = σ² − 2κ·C − 2δ·D + κ²·S + δ²·R + v_r,

with ``C = cov(ε, θ)``, ``D = cov(ε, θ̇)``, ``S = σ_θ²``, ``R = σ_θ̇²``. ``C`` and ``D`` are
not observable; what the run shows is ``C' = cov(ε_m, x) = C − κS`` and ``D' = D − δR`` (the
scale error hides a gain error of the device, the time offset a lag). In the observed
quantities the model of the measurand is therefore

    σ² = σ̂² + 2κ·C' + κ²·S + 2δ·D' + δ²·R − v_r                                  (U1)

The measurand σ is the standard deviation of the device's error *as read*: its readings are
quantised to its resolution q, and the quantisation error (variance ``q²/12`` when the
motion sweeps the steps) is part of the error a user of the device sees, of σ̂ and of the
benchmarks' Monte Carlo truth (``σ² = σ_noise² + q²/12``); it is not subtracted. κ and δ have
zero expectation, ``v_r`` does not. One input at a time the correction ``Δ_i = σ − σ̂`` is

    Δ_κ = √(σ̂² + 2κC' + κ²S) − σ̂ ≈ c_κ·κ + ½c_κκ·κ²,
          c_κ = C'/σ̂,  c_κκ = S/σ̂ − C'²/σ̂³ ≥ 0                                      (U2)
    Δ_δ likewise with c_δ = D'/σ̂, c_δδ = R/σ̂ − D'²/σ̂³
    Δ_r = √(σ̂² − v_r) − σ̂ ≈ −v_r/(2σ̂),  v_r rectangular on [0, u_ref²]            (U3)
    Δ_q = 0: the resolution is part of the measurand (the row states q, c = 0)       (U4)

``c_κ``, ``c_δ`` are the GUM sensitivity coefficients (JCGM 100, 5.1.3). When the measured
error does not follow the motion (``C' = 0``) only the second-order term is left (JCGM 100,
5.1.2 note) and it is kept; for a small ``u`` the standard uncertainty and the mean of a row
are

    u_i(σ) ≈ √(c_i²·u²(x_i) + ¼·c_ii²·var(x_i²)),    s_i = E[Δ_i] ≈ ½·c_ii·u²(x_i)      (U5)

with ``var(x²) = 2u⁴`` (normal), ``0.8u⁴`` (rectangular), ``1.4u⁴`` (triangular). The budget
evaluates U2–U4 exactly on an equal-probability grid of each input's distribution and takes
``u_i`` and ``s_i`` as the grid's standard deviation and mean (U5 is what they reduce to).
The moments come from the evaluation's spectra with ``R_xy(τ) = E[x(t)·y(t+τ)]``:
``S = ∫G_xx``, ``R = ∫(2πf)²G_xx``, ``C' = ∫Re G_xy − ∫G_xx``, ``D' = ∫2πf·Im G_xy``
(:func:`motion_statistics` computes them from the series instead).

Type A: σ̂² of a Gaussian process is ``σ²·χ²_ν/ν`` with ``ν = Evaluation.dof_sigma``, so
``u_A = σ̂/√(2ν)`` with ``ν`` degrees of freedom ([4]).

Why nothing is corrected: the shifts ``s_i`` go both ways (the reference's noise makes σ̂
too large; a scale or time error of the reference can hide part of the device's error and
make it too small), each rests on an assumed distribution, and they are small on a bench
whose reference is better than the device. The certificate's
``u_ref`` bounds the reading's error but does not say which part of it changes within a run
(a constant offset goes into the mean error, not σ), hence ``v_r`` rectangular on
``[0, u_ref²]``. So σ̂ is reported as measured, the summed shift ``s = Σ s_i`` is
reported (``shift_deg``) and moves the coverage interval ``σ̂ + [q_lo, q_hi]`` (below), and a
finding names it when it is not small against U.

Combination: ``u_c = √Σu_i²`` (independent inputs, JCGM 100, 5.1.2), Welch–Satterthwaite
``ν_eff = u_c⁴/Σ(u_i⁴/ν_i)`` (G.4.1; ``ν_i = ∞`` for a stated limit), ``k = t_{(1+p)/2}(ν_eff)``
(G.3; EA-4/02, Annex E) and ``U = k·u_c``; the coverage interval is ``σ̂ + s ± U``. When one
contribution that is not normal dominates (a rectangular scale error, a one-sided term),
Student's k misstates the coverage (JCGM 100, G.6.5; EA-4/02 M:2022, 5.x: k = 1.65 for a
dominant rectangular): the distributions of the ``Δ_i`` are then convolved numerically (a
deterministic propagation of distributions, JCGM 101, 5.1), the interval is that
distribution's probabilistically symmetric ``p`` interval ``σ̂ + [q_lo, q_hi]``, ``k`` its
half-width over ``u_c``, and a finding says so. This is done when the two k differ by more
than 5 %.

Other corrections reported by the evaluation (resampling, interpolation, gap filling) enter
as rectangular rows of half-width ``sigma_change_deg`` when a finding carries that key.

Limits of the model: the covariances are those of one run; when the measured error does
not follow the motion and the scale error dominates, a run whose own κ is large shows a
``C'`` that makes its first-order row large, and U is then conservative (``benchmarks/
bench_uncertainty.py`` prints the case).

References
----------
.. [1] JCGM 100:2008, "Evaluation of measurement data — Guide to the expression of uncertainty
   in measurement" (GUM), 5.1.2–5.1.3 (law of propagation, second-order terms), 4.3.7
   (rectangular distribution), G.3–G.4 (t-factor, Welch–Satterthwaite), G.6.5 (dominant
   non-normal contribution).
.. [2] JCGM 101:2008, "Propagation of distributions using a Monte Carlo method", 5.1, 7.7
   (the check in :func:`monte_carlo_sigma`, ``tests/analysis/test_uncertainty.py`` and
   ``benchmarks/bench_uncertainty.py``).
.. [3] EA-4/02 M:2022, "Evaluation of the Uncertainty of Measurement in Calibration", Sect. 5
   and Annex E (budget table, coverage factor from ν_eff).
.. [4] J. S. Bendat, A. G. Piersol, "Random Data", 4th ed., Wiley, 2010, Sect. 8.2 (random
   error of a mean-square estimate: ``var(σ̂²) = 2σ⁴/ν``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import scipy.signal
import scipy.stats

from analysis.angles import wrap_deg
from analysis.errors import AnalysisError
from analysis.estimators import DEFAULT_ESTIMATOR

__all__ = [
    "DISTRIBUTIONS",
    "BudgetRow",
    "MonteCarloResult",
    "MotionStatistics",
    "ReferenceData",
    "UncertaintyBudget",
    "budget_from_values",
    "monte_carlo_sigma",
    "motion_statistics",
    "uncertainty_budget",
]

#: Distributions a type B limit may be stated with: divisor from the limit's half-width to
#: a standard uncertainty, and ``var(x²)/u⁴`` (kurtosis − 1) of the second-order term (U5).
DISTRIBUTIONS = {
    "rectangular": (math.sqrt(3.0), 0.8),
    "normal": (1.0, 2.0),
    "triangular": (math.sqrt(6.0), 1.4),
}

#: The convolved output's k replaces Student's when they differ by more than this share.
NON_NORMAL_K = 0.05

#: Points of the equal-probability grid each contribution's distribution is sampled on.
_GRID = 4001

#: A contribution under this share of u_c is marked negligible.
NEGLIGIBLE_SHARE = 0.1

_SQRT12 = math.sqrt(12.0)


@dataclass(frozen=True)
class ReferenceData:
    """The bench reference's figures from its calibration certificate, and the device's resolution.

    Attributes
    ----------
    ref_uncertainty_deg : float
        Uncertainty of one reference reading, deg, as the certificate states it: an expanded
        uncertainty with coverage factor `ref_k` (``ref_k = 1``: a standard uncertainty).
    ref_k : float
        Coverage factor of `ref_uncertainty_deg`; the standard uncertainty is
        ``u_ref = ref_uncertainty_deg / ref_k``.
    ref_dof : float
        Degrees of freedom of ``u_ref`` (certificate's ν_eff; ``inf`` when not stated).
    scale_error : float
        Relative scale error of the reference (dimensionless, 0.002 = 0.2 %): the half-width
        of a `scale_distribution` limit (rectangular, triangular) or a standard uncertainty
        (normal).
    scale_distribution : str
        ``"rectangular"`` (default), ``"triangular"`` or ``"normal"``.
    timing_s : float
        Synchronisation (time-stamping, latency) uncertainty between reference and device,
        s: half-width of a `timing_distribution` limit or a standard uncertainty (normal).
    timing_distribution : str
        As `scale_distribution`.
    resolution_deg : float
        Device resolution (quantisation step) q, deg; 0 when finer than the log's digits.
    source : str
        Where the figures come from (certificate number), for the report.
    ref_noise_deg : float or None
        The reference's white reading noise, std ``s`` in deg, when it is known (a static run,
        the reference's certificate, a three-cornered hat of three simultaneous sensors): σ is
        then corrected for it, ``σ² = σ̂² − s²`` (U3'), and the rectangular ``[0, u_ref²]``
        row is not used. None (default): unknown, the rectangular row stays.
    ref_noise_dof : float
        Degrees of freedom of ``s²`` (``inf`` when stated exactly; ``N − 1`` for a static run
        of N independent readings).
    """

    ref_uncertainty_deg: float = 0.0
    ref_k: float = 1.0
    ref_dof: float = math.inf
    scale_error: float = 0.0
    scale_distribution: str = "rectangular"
    timing_s: float = 0.0
    timing_distribution: str = "rectangular"
    resolution_deg: float = 0.0
    source: str = ""
    ref_noise_deg: float | None = None
    ref_noise_dof: float = math.inf

    def __post_init__(self):
        if self.ref_noise_deg is not None and not (
            math.isfinite(self.ref_noise_deg) and self.ref_noise_deg >= 0
        ):
            raise AnalysisError(
                "ReferenceData.ref_noise_deg must be a finite number ≥ 0, "
                f"got {self.ref_noise_deg!r}"
            )
        if not self.ref_noise_dof > 0:
            raise AnalysisError(
                f"ReferenceData.ref_noise_dof must be > 0, got {self.ref_noise_dof!r}"
            )
        for name in ("ref_uncertainty_deg", "scale_error", "timing_s", "resolution_deg"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise AnalysisError(f"ReferenceData.{name} must be a finite number ≥ 0, got {v!r}")
        if not (math.isfinite(self.ref_k) and self.ref_k > 0):
            raise AnalysisError(f"ReferenceData.ref_k must be > 0, got {self.ref_k!r}")
        if not self.ref_dof > 0:
            raise AnalysisError(f"ReferenceData.ref_dof must be > 0, got {self.ref_dof!r}")
        for name in ("scale_distribution", "timing_distribution"):
            if getattr(self, name) not in DISTRIBUTIONS:
                raise AnalysisError(
                    f"ReferenceData.{name} {getattr(self, name)!r} is unknown "
                    f"(expected one of {', '.join(sorted(DISTRIBUTIONS))})"
                )

    @property
    def u_ref_deg(self) -> float:
        """Standard uncertainty of a reference reading, deg."""
        return self.ref_uncertainty_deg / self.ref_k

    @property
    def u_scale(self) -> float:
        """Standard uncertainty of the scale error (relative)."""
        return self.scale_error / DISTRIBUTIONS[self.scale_distribution][0]

    @property
    def u_timing_s(self) -> float:
        """Standard uncertainty of the time offset, s."""
        return self.timing_s / DISTRIBUTIONS[self.timing_distribution][0]

    def to_dict(self) -> dict:
        """JSON-safe plain Python."""
        return {
            "ref_uncertainty_deg": float(self.ref_uncertainty_deg),
            "ref_k": float(self.ref_k),
            "ref_dof": _num(self.ref_dof),
            "u_ref_deg": float(self.u_ref_deg),
            "scale_error": float(self.scale_error),
            "scale_distribution": self.scale_distribution,
            "timing_s": float(self.timing_s),
            "timing_distribution": self.timing_distribution,
            "resolution_deg": float(self.resolution_deg),
            "source": self.source,
            "ref_noise_deg": None if self.ref_noise_deg is None else float(self.ref_noise_deg),
            "ref_noise_dof": _num(self.ref_noise_dof),
            "ref_noise": self.noise_treatment,
        }

    @property
    def noise_treatment(self) -> str:
        """``"stated"`` (σ corrected for a known noise), ``"unknown"`` (rectangular
        ``[0, u_ref²]``) or ``"none"`` (no reference reading uncertainty)."""
        if self.ref_noise_deg is not None:
            return "stated"
        return "unknown" if self.u_ref_deg > 0 else "none"


@dataclass(frozen=True)
class MotionStatistics:
    """Second moments of the motion and of its coupling to the error (equation U1).

    Attributes
    ----------
    motion_sigma_deg : float
        ``σ_θ``, standard deviation of the motion angle, deg.
    motion_rate_sigma_dps : float
        ``σ_θ̇``, standard deviation of the motion's rate, deg/s.
    cov_error_motion : float
        ``C' = cov(ε_m, x)``, deg²: the *measured* error against the reference's angle.
    cov_error_rate : float
        ``D' = cov(ε_m, ẋ)``, deg²/s: the measured error against the reference's rate.
    source : str
        ``"response"`` (from the evaluation's spectra), ``"series"`` or ``"given"``.
    """

    motion_sigma_deg: float
    motion_rate_sigma_dps: float
    cov_error_motion: float = 0.0
    cov_error_rate: float = 0.0
    source: str = "given"

    def to_dict(self) -> dict:
        """JSON-safe plain Python."""
        return {
            "motion_sigma_deg": float(self.motion_sigma_deg),
            "motion_rate_sigma_dps": float(self.motion_rate_sigma_dps),
            "cov_error_motion_deg2": float(self.cov_error_motion),
            "cov_error_rate_deg2_per_s": float(self.cov_error_rate),
            "source": self.source,
        }


@dataclass(frozen=True)
class BudgetRow:
    """One contribution of the budget (one line of the EA-4/02 table).

    Attributes
    ----------
    key : str
        Stable identifier: ``sampling``, ``reference``, ``scale``, ``timing``,
        ``resolution`` or a finding's code.
    name : str
        English name of the input quantity.
    source : str
        ``"A"`` or ``"B"``: the GUM evaluation type.
    distribution : str
        ``"t"`` (type A), ``"rectangular"``, ``"normal"``, ``"triangular"`` or
        ``"one-sided rectangular"``.
    unit : str
        Unit of the input quantity (``"deg"``, ``"1"``, ``"s"``, ``"deg²"``).
    u_x : float
        Standard uncertainty of the input quantity, in `unit`.
    c : float
        Sensitivity coefficient ``∂σ/∂x_i``, deg per `unit` (first order).
    c2 : float
        Second-order coefficient ``∂²σ/∂x_i²`` (equation U2), 0 when not used.
    u_sigma : float
        ``u_i(σ)``, deg: ``|c|·u_x`` for a linear row; with the second-order term (U5) for
        the scale and timing rows; exact on the input's grid for all type B rows.
    shift : float
        ``s_i = E[σ − σ̂]`` this input implies, deg (U5; not corrected).
    dof : float
        ``ν_i`` (``inf`` for a stated limit).
    negligible : bool
        ``u_i < u_c/10``.
    x : float
        Estimate of the input quantity where it is not zero (the stated noise variance ``s²``
        of the ``reference_noise`` row), in `unit`; NaN otherwise.
    """

    key: str
    name: str
    source: str
    distribution: str
    unit: str
    u_x: float
    c: float
    c2: float
    u_sigma: float
    shift: float
    dof: float
    negligible: bool = False
    x: float = math.nan

    def to_dict(self) -> dict:
        """JSON-safe plain Python (``dof`` None for infinity)."""
        return {
            "key": self.key,
            "name": self.name,
            "source": self.source,
            "distribution": self.distribution,
            "unit": self.unit,
            "u_x": float(self.u_x),
            "c": float(self.c),
            "c2": float(self.c2),
            "u_sigma_deg": float(self.u_sigma),
            "shift_deg": float(self.shift),
            "dof": _num(self.dof),
            "negligible": bool(self.negligible),
            "x": _num(self.x),
        }


@dataclass(frozen=True)
class UncertaintyBudget:
    """Uncertainty budget of σ̂.

    Attributes
    ----------
    sigma : float
        σ̂, deg: the evaluation's σ, not corrected.
    rows : tuple of BudgetRow
        The contributions, the type A row first.
    u_c : float
        Combined standard uncertainty ``√Σ u_i²``, deg.
    dof_eff : float
        Welch–Satterthwaite ``ν_eff`` (``inf`` when no row has finite ν).
    coverage : float
        Coverage probability p.
    k : float
        Coverage factor used: ``k_t``, or the convolved distribution's when `k_method` is
        ``"convolution"``.
    k_t : float
        ``t_{(1+p)/2}(ν_eff)`` (Student).
    k_method : str
        ``"student-t"`` or ``"convolution"``.
    U : float
        Expanded uncertainty ``k·u_c``, deg.
    shift : float
        ``s = Σ s_i``, deg: the mean of ``σ − σ̂`` the one-sided and second-order terms imply.
    interval : tuple of float
        Coverage interval of σ with probability p, deg (lower end ≥ 0); it contains
        ``σ̂ + s`` and has half-width U.
    u_type_a : float
        The sampling row alone, deg.
    reference : ReferenceData
    motion : MotionStatistics or None
    findings : tuple of dict
        ``{"code", "text", ...}``: ``budget_shift``, ``budget_non_normal``,
        ``resolution_coarse``, ``budget_type_b_dominates``.
    """

    sigma: float
    rows: tuple[BudgetRow, ...]
    u_c: float
    dof_eff: float
    coverage: float
    k: float
    k_t: float
    k_method: str
    U: float
    shift: float
    interval: tuple[float, float]
    u_type_a: float
    reference: ReferenceData
    motion: MotionStatistics | None = None
    findings: tuple[dict, ...] = ()

    @property
    def sigma_corrected(self) -> float:
        """σ corrected for a stated reference noise s, ``√(σ̂² − s²)`` (U3'), deg; σ̂ otherwise."""
        s = self.reference.ref_noise_deg
        if s is None:
            return self.sigma
        return math.sqrt(max(self.sigma**2 - s * s, 0.0))

    @property
    def u_plus(self) -> float:
        """``interval[1] − σ̂``, deg: the guard band of an upper limit."""
        return max(self.interval[1] - self.sigma, 0.0)

    @property
    def u_minus(self) -> float:
        """``σ̂ − interval[0]``, deg."""
        return max(self.sigma - self.interval[0], 0.0)

    def row(self, key: str) -> BudgetRow:
        """The row named `key`."""
        for r in self.rows:
            if r.key == key:
                return r
        raise KeyError(key)

    def to_dict(self) -> dict:
        """JSON-safe plain Python: what the CLI prints under ``"budget"`` and the web app stores."""
        return {
            "sigma_deg": float(self.sigma),
            "sigma_corrected_deg": float(self.sigma_corrected),
            "reference_noise": self.reference.noise_treatment,
            "rows": [r.to_dict() for r in self.rows],
            "u_c_deg": float(self.u_c),
            "dof_eff": _num(self.dof_eff),
            "coverage": float(self.coverage),
            "k": float(self.k),
            "k_t": float(self.k_t),
            "k_method": self.k_method,
            "U_deg": float(self.U),
            "shift_deg": float(self.shift),
            "interval_deg": [float(self.interval[0]), float(self.interval[1])],
            "u_plus_deg": float(self.u_plus),
            "u_minus_deg": float(self.u_minus),
            "u_type_a_deg": float(self.u_type_a),
            "reference": self.reference.to_dict(),
            "motion": None if self.motion is None else self.motion.to_dict(),
            "findings": [dict(x) for x in self.findings],
            "method": "GUM (JCGM 100:2008): law of propagation with second-order terms, "
            "Welch–Satterthwaite ν_eff, k from Student's t (or from the convolved "
            "distributions when a non-normal contribution dominates)",
        }


# --------------------------------------------------------------------------------------------
# motion statistics


def motion_statistics(x, y, fs: float, *, heading: bool = False) -> MotionStatistics:
    """``σ_x``, ``σ_ẋ``, ``C' = cov(ε_m, x)`` and ``D' = cov(ε_m, ẋ)`` from the series (U1).

    Parameters
    ----------
    x, y : array_like
        Reference and device angles, deg, sampled at `fs`.
    fs : float
        Sample rate, Hz.
    heading : bool
        The error ``y − x`` is wrapped into (−180°, 180°].

    Returns
    -------
    MotionStatistics
        ``source="series"``; the rate by central differences (``numpy.gradient``).
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.shape != y.shape or x.ndim != 1 or x.size < 3:
        raise AnalysisError("x and y must be 1-D arrays of the same length, at least 3 samples")
    if not (math.isfinite(fs) and fs > 0):
        raise AnalysisError(f"fs must be a positive number of Hz, got {fs!r}")
    e = y - x
    if heading:
        e = wrap_deg(e)
    xd = np.gradient(x, 1.0 / fs)
    xc, ec, xdc = x - x.mean(), e - e.mean(), xd - xd.mean()
    return MotionStatistics(
        motion_sigma_deg=float(np.std(xc)),
        motion_rate_sigma_dps=float(np.std(xdc)),
        cov_error_motion=float(np.mean(ec * xc)),
        cov_error_rate=float(np.mean(ec * xdc)),
        source="series",
    )


def _motion_from_response(response) -> MotionStatistics:
    """Equation U1's moments from the evaluation's spectra (Parseval on the one-sided PSDs).

    ``S = ∫G_xx``, ``R = ∫(2πf)²G_xx``, ``C' = ∫Re G_xy − ∫G_xx`` and, with
    ``R_xy(τ) = E[x(t)·y(t+τ)]`` (so ``G_xy = conj(X)·Y``), ``D' = ∫2πf·Im G_xy``.
    """
    f = np.asarray(response.f, dtype=float)
    gxx = np.clip(np.asarray(response.G_xx, dtype=float), 0.0, None)
    gxy = np.asarray(response.G_xy, dtype=complex)
    w = 2.0 * np.pi * f
    var_x = float(np.trapezoid(gxx, f))
    var_xd = float(np.trapezoid(w * w * gxx, f))
    c_ex = float(np.trapezoid(gxy.real, f)) - var_x
    c_exd = float(np.trapezoid(w * gxy.imag, f))
    return MotionStatistics(
        motion_sigma_deg=math.sqrt(max(var_x, 0.0)),
        motion_rate_sigma_dps=math.sqrt(max(var_xd, 0.0)),
        cov_error_motion=c_ex,
        cov_error_rate=c_exd,
        source="response",
    )


# --------------------------------------------------------------------------------------------
# the budget


def uncertainty_budget(
    evaluation,
    *,
    reference: ReferenceData,
    motion: MotionStatistics | None = None,
    motion_sigma_deg: float | None = None,
    motion_rate_sigma_dps: float | None = None,
    coverage: float = 0.95,
) -> UncertaintyBudget:
    """Uncertainty budget of an evaluation's σ (GUM; EA-4/02).

    Parameters
    ----------
    evaluation : Evaluation
        From :func:`analysis.spectral.evaluate` or :func:`~analysis.spectral.evaluate_pair`;
        its ``sigma``, ``dof_sigma``, ``response`` (for the motion's moments) and
        ``finding_details`` (corrections carrying ``sigma_change_deg``) are used.
    reference : ReferenceData
        The bench reference's certificate figures and the device's resolution.
    motion : MotionStatistics, optional
        The motion's moments (e.g. :func:`motion_statistics` on the pair). Default: from
        ``evaluation.response``.
    motion_sigma_deg, motion_rate_sigma_dps : float, optional
        Override ``σ_θ`` (deg) and ``σ_θ̇`` (deg/s), e.g. from the bench program; the
        covariances then still come from `motion` or the response.
    coverage : float
        Coverage probability p of the expanded uncertainty, 0 < p < 1.

    Returns
    -------
    UncertaintyBudget

    Notes
    -----
    The model and every coefficient are in the module docstring (equations U1–U5). Briefly:
    ``u_A = σ̂/√(2ν)``; ``c_κ = C'/σ̂``, ``c_δ = D'/σ̂`` with second-order terms
    ``c_κκ = S/σ̂ − C'²/σ̂³`` and ``c_δδ = R/σ̂ − D'²/σ̂³``; the reference's random error is a
    one-sided rectangular variance on ``[0, u_ref²]`` (a shift of ``≈ −u_ref²/(4σ̂)``); the
    device's resolution is part of σ as read (U4: stated, ``c = 0``); ``u_c = √Σu_i²``,
    ``ν_eff = u_c⁴/Σ(u_i⁴/ν_i)``, ``k = t_{(1+p)/2}(ν_eff)`` (or from the convolved
    distributions when a non-normal row dominates), ``U = k·u_c``. A row is marked negligible
    when ``u_i < u_c/10`` (it changes ``u_c`` by under 0.5 %), and ``resolution_coarse`` is
    reported when ``q²/12 > σ̂²/4``.

    Examples
    --------
    >>> import numpy as np
    >>> from analysis.spectral import evaluate
    >>> from analysis.uncertainty import ReferenceData, uncertainty_budget
    >>> rng = np.random.default_rng(1)
    >>> t = np.arange(6000) / 10.0
    >>> x = 5 * np.sin(2 * np.pi * 0.1 * t)
    >>> ev = evaluate(x, x + 0.1 * rng.standard_normal(t.size), 10.0)
    >>> b = uncertainty_budget(ev, reference=ReferenceData(scale_error=0.002, timing_s=0.01))
    >>> b.U > b.u_type_a
    True
    """
    if motion is None:
        resp = getattr(evaluation, "response", None)
        motion = _motion_from_response(resp) if resp is not None else None
    if motion is None and (motion_sigma_deg is not None or motion_rate_sigma_dps is not None):
        motion = MotionStatistics(0.0, 0.0, source="given")
    if motion is not None and (motion_sigma_deg is not None or motion_rate_sigma_dps is not None):
        motion = MotionStatistics(
            motion_sigma_deg=motion.motion_sigma_deg
            if motion_sigma_deg is None
            else float(motion_sigma_deg),
            motion_rate_sigma_dps=motion.motion_rate_sigma_dps
            if motion_rate_sigma_dps is None
            else float(motion_rate_sigma_dps),
            cov_error_motion=motion.cov_error_motion,
            cov_error_rate=motion.cov_error_rate,
            source=motion.source if motion.source == "given" else f"{motion.source}+given",
        )
    corrections = []
    for d in getattr(evaluation, "finding_details", ()) or ():
        change = d.get("sigma_change_deg") if isinstance(d, dict) else None
        if change is not None and math.isfinite(float(change)) and float(change) != 0:
            corrections.append((str(d.get("code", "correction")), abs(float(change))))
    return budget_from_values(
        sigma=float(evaluation.sigma),
        dof_sigma=float(evaluation.dof_sigma),
        reference=reference,
        motion=motion,
        corrections=tuple(corrections),
        coverage=coverage,
    )


def _check_budget_inputs(sigma, dof_sigma, coverage, reference, motion) -> None:
    """Refuse σ ≤ 0, ν ≤ 0, a coverage outside (0, 1), or scale/timing without the motion."""
    if not (math.isfinite(sigma) and sigma > 0):
        raise AnalysisError(f"the budget needs σ > 0, got {sigma!r}")
    if not (dof_sigma > 0):
        raise AnalysisError(f"the budget needs the degrees of freedom of σ > 0, got {dof_sigma!r}")
    if not (0.0 < coverage < 1.0):
        raise AnalysisError(f"coverage must be a probability in (0, 1), got {coverage!r}")
    if (reference.scale_error > 0 or reference.timing_s > 0) and motion is None:
        raise AnalysisError(
            "the scale and timing contributions need the motion's σ and rate σ "
            "(an evaluation with a response, or motion_sigma_deg and motion_rate_sigma_dps)"
        )


def budget_from_values(
    *,
    sigma: float,
    dof_sigma: float,
    reference: ReferenceData,
    motion: MotionStatistics | None = None,
    corrections: tuple[tuple[str, float], ...] = (),
    coverage: float = 0.95,
) -> UncertaintyBudget:
    """:func:`uncertainty_budget` on plain numbers.

    Parameters
    ----------
    sigma : float
        σ̂, deg (> 0).
    dof_sigma : float
        ν of σ̂² (type A), > 0.
    reference : ReferenceData
    motion : MotionStatistics, optional
        Needed when the reference has a scale or timing uncertainty.
    corrections : tuple of (str, float)
        ``(code, half-width in deg)`` of corrections the evaluation made (resampling…),
        each a rectangular type B row with ``c = 1``.
    coverage : float
        Coverage probability, 0 < p < 1.

    Returns
    -------
    UncertaintyBudget

    Raises
    ------
    AnalysisError
        σ ≤ 0, ν ≤ 0, a coverage outside (0, 1), or a scale/timing uncertainty without the
        motion's moments.
    """
    _check_budget_inputs(sigma, dof_sigma, coverage, reference, motion)
    s = float(sigma)
    u_a = s / math.sqrt(2.0 * dof_sigma)
    # with a stated reference noise σ = √(σ̂² − s²): ∂σ/∂σ̂ = σ̂/σ (U3')
    c_a = s / max(math.sqrt(max(s * s - (reference.ref_noise_deg or 0.0) ** 2, 0.0)), 1e-3 * s)
    p = (np.arange(_GRID) + 0.5) / _GRID  # equal-probability grid of every input
    z = scipy.stats.norm.ppf(p) if dof_sigma > 1e4 else scipy.stats.t.ppf(p, dof_sigma)
    rows = [
        BudgetRow(
            key="sampling",
            name="sampling of σ (finite record)",
            source="A",
            distribution="t",
            unit="deg",
            u_x=u_a,
            c=c_a,
            c2=0.0,
            u_sigma=c_a * u_a,
            shift=0.0,
            dof=float(dof_sigma),
        )
    ]
    deltas = [c_a * u_a * z]

    def add(row_kw, delta):
        rows.append(BudgetRow(**row_kw, u_sigma=float(np.std(delta)), shift=float(np.mean(delta))))
        deltas.append(delta)

    u_ref = reference.u_ref_deg
    if reference.ref_noise_deg is not None and reference.ref_noise_deg > 0:  # U3'
        row, delta = _noise_row(reference, p, s)
        rows.append(row)
        deltas.append(delta)
    elif u_ref > 0:  # U3
        v = u_ref * u_ref * p
        add(
            {
                "key": "reference",
                "name": "reference's random error (variance in [0, u_ref²])",
                "source": "B",
                "distribution": "one-sided rectangular",
                "unit": "deg²",
                "u_x": u_ref * u_ref / _SQRT12,
                "c": -1.0 / (2.0 * s),
                "c2": 0.0,
                "dof": _dof_from_relative(reference.ref_dof),
            },
            np.sqrt(np.clip(s * s - v, 0.0, None)) - s,
        )
    if reference.scale_error > 0:  # U2
        assert motion is not None  # refused above without it
        S, C = motion.motion_sigma_deg**2, motion.cov_error_motion
        kappa = _input_grid(p, reference.scale_distribution, reference.u_scale)
        add(
            {
                "key": "scale",
                "name": "reference's scale error κ",
                "source": "B",
                "distribution": reference.scale_distribution,
                "unit": "1",
                "u_x": reference.u_scale,
                "c": C / s,
                "c2": S / s - C * C / s**3,
                "dof": math.inf,
            },
            np.sqrt(np.clip(s * s + 2.0 * kappa * C + kappa * kappa * S, 0.0, None)) - s,
        )
    if reference.timing_s > 0:  # U2 for δ
        assert motion is not None  # refused above without it
        R, D = motion.motion_rate_sigma_dps**2, motion.cov_error_rate
        delta_t = _input_grid(p, reference.timing_distribution, reference.u_timing_s)
        add(
            {
                "key": "timing",
                "name": "time offset δ between reference and device",
                "source": "B",
                "distribution": reference.timing_distribution,
                "unit": "s",
                "u_x": reference.u_timing_s,
                "c": D / s,
                "c2": R / s - D * D / s**3,
                "dof": math.inf,
            },
            np.sqrt(np.clip(s * s + 2.0 * delta_t * D + delta_t * delta_t * R, 0.0, None)) - s,
        )
    q = reference.resolution_deg
    if q > 0:  # U4: part of the measurand (σ as read), stated, no correction
        add(
            {
                "key": "resolution",
                "name": "device resolution q (in σ as read: q²/12 is part of σ, no correction)",
                "source": "B",
                "distribution": "in σ as read",
                "unit": "deg²",
                "u_x": q * q / 12.0 / _SQRT12,
                "c": 0.0,
                "c2": 0.0,
                "dof": math.inf,
            },
            np.zeros_like(p),
        )
    for code, half in corrections:
        add(
            {
                "key": str(code),
                "name": f"correction reported by the evaluation ({code})",
                "source": "B",
                "distribution": "rectangular",
                "unit": "deg",
                "u_x": half / math.sqrt(3.0),
                "c": 1.0,
                "c2": 0.0,
                "dof": math.inf,
            },
            half * (2.0 * p - 1.0),
        )

    u_c = math.sqrt(sum(r.u_sigma**2 for r in rows))
    denom = sum(r.u_sigma**4 / r.dof for r in rows if math.isfinite(r.dof) and r.u_sigma > 0)
    dof_eff = u_c**4 / denom if denom > 0 else math.inf
    k_t = _coverage_factor(coverage, dof_eff)
    shift = float(sum(r.shift for r in rows))
    q_lo, q_hi = _convolved_quantiles(deltas, coverage)
    k_conv = (q_hi - q_lo) / (2.0 * u_c)
    if abs(k_conv - k_t) > NON_NORMAL_K * k_t:
        k, k_method = k_conv, "convolution"
    else:
        k, k_method = k_t, "student-t"
        q_lo, q_hi = shift - k * u_c, shift + k * u_c
    U = k * u_c
    rows = [replace(r, negligible=r.u_sigma < NEGLIGIBLE_SHARE * u_c) for r in rows]
    findings = _findings(
        sigma=s,
        U=U,
        u_c=u_c,
        u_a=c_a * u_a,
        shift=shift,
        q=q,
        coverage=coverage,
        k=k,
        k_t=k_t,
        k_method=k_method,
        noise=reference.ref_noise_deg,
    )
    return UncertaintyBudget(
        sigma=s,
        rows=tuple(rows),
        u_c=u_c,
        dof_eff=dof_eff,
        coverage=float(coverage),
        k=k,
        k_t=k_t,
        k_method=k_method,
        U=U,
        shift=shift,
        interval=(max(s + q_lo, 0.0), s + q_hi),
        u_type_a=c_a * u_a,
        reference=reference,
        motion=motion,
        findings=tuple(findings),
    )


# --------------------------------------------------------------------------------------------
# Monte Carlo propagation (JCGM 101), the independent check of the budget


@dataclass(frozen=True)
class MonteCarloResult:
    """Distribution of σ̂ over simulated bench runs (JCGM 101, 7.7).

    Attributes
    ----------
    sigmas : ndarray
        σ̂ of each run, deg.
    coverage : float
        Probability of the coverage interval.
    interval : tuple of float
        Probabilistically symmetric coverage interval of σ̂ (quantiles (1 ∓ p)/2), deg.
    half_width : float
        Half its width, deg: what the budget's U must match.
    process_sigma : float
        σ of the device's error process (the truth the runs are drawn around), deg.
    budgets_U : ndarray
        U of the budget evaluated on each run, deg.
    covered : float
        Share of the runs whose budget interval contains `process_sigma`.
    budgets_k : ndarray
        The budget's coverage factor on each run.
    """

    sigmas: np.ndarray
    coverage: float
    interval: tuple[float, float]
    half_width: float
    process_sigma: float
    budgets_U: np.ndarray
    covered: float = math.nan
    budgets_k: np.ndarray | None = None

    def to_dict(self) -> dict:
        """JSON-safe summary (no per-run arrays)."""
        return {
            "runs": int(self.sigmas.size),
            "coverage": float(self.coverage),
            "interval_deg": [float(self.interval[0]), float(self.interval[1])],
            "half_width_deg": float(self.half_width),
            "process_sigma_deg": float(self.process_sigma),
            "median_U_deg": float(np.median(self.budgets_U)),
            "covered": _num(self.covered),
        }


def monte_carlo_sigma(
    *,
    reference: ReferenceData,
    fs: float,
    duration_s: float,
    motion_sigma_deg: float,
    motion_band_hz: tuple[float, float] = (0.05, 0.5),
    gain_error: float = 0.0,
    lag_s: float = 0.0,
    noise_deg: float = 0.0,
    runs: int = 300,
    seed: int = 0,
    coverage: float = 0.95,
    method: str = DEFAULT_ESTIMATOR,
) -> MonteCarloResult:
    """Propagate the reference's errors through simulated bench runs (JCGM 101).

    Each run draws a Gaussian motion ``θ`` (flat spectrum over `motion_band_hz`, on the
    record's own frequency grid ``k/T`` so that ``θ`` and ``θ̇`` are exact), a device
    ``y = (1 + g)·θ(t − τ) + n`` (gain error `gain_error`, lag `lag_s`, white noise
    `noise_deg`) and the reference's errors from their stated distributions: scale error κ and
    time offset δ (``reference.scale_distribution``, ``timing_distribution``), a random error
    ``r``, white, of variance drawn rectangular on ``[0, u_ref²]``, and rounds the device to
    ``reference.resolution_deg``; the reference reads ``x = (1 + κ)·θ(t + δ) + r``. Each
    ``(x, y)`` is evaluated with :func:`analysis.spectral.evaluate` and budgeted with
    :func:`uncertainty_budget`.

    Parameters
    ----------
    reference : ReferenceData
    fs, duration_s : float
        Sample rate (Hz) and record length (s).
    motion_sigma_deg : float
        σ of the motion angle, deg.
    motion_band_hz : (float, float)
        Band of the motion's flat spectrum, Hz.
    gain_error, lag_s, noise_deg : float
        The simulated device (dimensionless, s, deg).
    runs, seed : int
        Number of runs and the seed of :func:`numpy.random.default_rng`.
    coverage : float
        Probability of the coverage interval.
    method : str
        Estimator passed to :func:`~analysis.spectral.evaluate`.

    Returns
    -------
    MonteCarloResult
        With ``process_sigma`` the σ of the device's error process ``y − θ``:
        ``σ² = Σ_k P_k·|(1 + g)·e^{−j2πf_kτ} − 1|² + σ_n²`` (``P_k`` the motion's variance per
        component), plus ``q²/12`` when the device is quantised.
    """
    from analysis.spectral import evaluate

    rng = np.random.default_rng(seed)
    n = round(fs * duration_s)
    t = np.arange(n) / fs
    T = n / fs
    k = np.arange(math.ceil(motion_band_hz[0] * T), math.floor(motion_band_hz[1] * T) + 1)
    if k.size < 2:
        raise AnalysisError("the motion band holds fewer than two frequencies of the record")
    f = k / T
    p_k = motion_sigma_deg**2 / k.size  # variance per component (E|c|²/2)
    resp = (1.0 + gain_error) * np.exp(-2j * np.pi * f * lag_s) - 1.0
    process_var = float(np.sum(p_k * np.abs(resp) ** 2)) + noise_deg**2
    q = reference.resolution_deg
    if q > 0:
        process_var += q * q / 12.0
    phase_t = np.exp(2j * np.pi * np.outer(t, f))  # (n, K)

    sigmas = np.empty(runs)
    Us = np.empty(runs)
    ks = np.empty(runs)
    hits = 0
    for i in range(runs):
        c = math.sqrt(p_k) * (rng.standard_normal(k.size) + 1j * rng.standard_normal(k.size))
        kappa = _draw(rng, reference.scale_distribution, reference.scale_error)
        delta = _draw(rng, reference.timing_distribution, reference.timing_s)
        sr = reference.u_ref_deg * math.sqrt(rng.uniform(0.0, 1.0))
        shift_ref = np.exp(2j * np.pi * f * delta)
        shift_dev = np.exp(-2j * np.pi * f * lag_s)
        theta_ref = (phase_t @ (c * shift_ref)).real
        theta_dev = (phase_t @ (c * shift_dev)).real
        x = (1.0 + kappa) * theta_ref + sr * rng.standard_normal(n)
        y = (1.0 + gain_error) * theta_dev + noise_deg * rng.standard_normal(n)
        if q > 0:
            y = q * np.round(y / q)
        ev = evaluate(x, y, fs, method=method, motion_band=motion_band_hz)
        sigmas[i] = ev.sigma
        b = uncertainty_budget(ev, reference=reference, coverage=coverage)
        Us[i] = b.U
        ks[i] = b.k
        hits += b.interval[0] <= math.sqrt(process_var) <= b.interval[1]

    lo, hi = np.quantile(sigmas, [(1.0 - coverage) / 2.0, (1.0 + coverage) / 2.0])
    return MonteCarloResult(
        sigmas=sigmas,
        coverage=float(coverage),
        interval=(float(lo), float(hi)),
        half_width=float((hi - lo) / 2.0),
        process_sigma=math.sqrt(process_var),
        budgets_U=Us,
        covered=hits / runs,
        budgets_k=ks,
    )


def _draw(rng, distribution, limit) -> float:
    """One value of a zero-mean input stated as `limit` with `distribution` (see ReferenceData)."""
    if limit == 0:
        return 0.0
    if distribution == "rectangular":
        return float(rng.uniform(-limit, limit))
    if distribution == "triangular":
        return float(rng.triangular(-limit, 0.0, limit))
    return float(limit * rng.standard_normal())


# --------------------------------------------------------------------------------------------
# helpers


def _noise_row(reference: ReferenceData, p, s) -> tuple[BudgetRow, np.ndarray]:
    """The stated reference noise (U3'): ``Δ = √(σ̂² − s²) − σ̂``, ``s²`` with its own ν.

    ``s²·χ²_ν/ν`` on the equal-probability grid `p` (constant for ν = ∞), so the row's mean
    is the correction and its spread the uncertainty of ``s``.
    """
    s2 = float(reference.ref_noise_deg or 0.0) ** 2
    nu_s = reference.ref_noise_dof
    v = s2 * (scipy.stats.chi2.ppf(p, nu_s) / nu_s if math.isfinite(nu_s) else np.ones_like(p))
    delta = np.sqrt(np.clip(s * s - v, 0.0, None)) - s
    row = BudgetRow(
        key="reference_noise",
        name="reference's white reading noise s (stated; σ² = σ̂² − s²)",
        source="B",
        distribution="stated",
        unit="deg²",
        u_x=s2 * math.sqrt(2.0 / nu_s) if math.isfinite(nu_s) else 0.0,
        c=-1.0 / (2.0 * s),
        c2=0.0,
        u_sigma=float(np.std(delta)),
        shift=float(np.mean(delta)),
        dof=float(nu_s),
        x=s2,
    )
    return row, delta


def _input_grid(p, distribution, u) -> np.ndarray:
    """Quantiles `p` of a zero-mean input of standard uncertainty `u`."""
    if distribution == "rectangular":
        return math.sqrt(3.0) * u * (2.0 * p - 1.0)
    if distribution == "triangular":
        return math.sqrt(6.0) * u * scipy.stats.triang.ppf(p, 0.5, loc=-1.0, scale=2.0)
    return u * scipy.stats.norm.ppf(p)


def _convolved_quantiles(deltas, coverage) -> tuple[float, float]:
    """Quantiles ``(1 ∓ p)/2`` of ``Σ Δ_i`` by numerical convolution of the rows' distributions.

    Each ``Δ_i`` is given on an equal-probability grid of its input; the values are binned on
    a common step and the probability masses convolved (the inputs are independent): the
    propagation of distributions of JCGM 101 done deterministically (its 5.1).
    """
    const = sum(float(d[0]) for d in deltas if d.size and d.max() <= d.min())
    deltas = [d for d in deltas if d.max() > d.min()]
    if not deltas:
        return (const, const)
    span = sum(float(d.max() - d.min()) for d in deltas)
    h = span / 8192.0
    total = np.array([1.0])
    start = 0.0
    for d in deltas:
        lo = float(d.min())
        nb = math.floor((float(d.max()) - lo) / h) + 1
        mass = np.bincount(np.minimum(((d - lo) / h).astype(int), nb - 1), minlength=nb)
        total = scipy.signal.fftconvolve(total, mass / d.size)
        start += lo
    total = np.clip(total, 0.0, None)
    cdf = np.cumsum(total) / total.sum()
    x = start + h * (np.arange(total.size) + 1.0)  # right edge of each bin
    a = (1.0 - coverage) / 2.0
    return (const + float(np.interp(a, cdf, x)), const + float(np.interp(1.0 - a, cdf, x)))


def _dof_from_relative(dof) -> float:
    """ν of a variance row from the ν of the standard uncertainty it is built on.

    The row goes with ``u_ref²``: its relative uncertainty is twice that of ``u_ref``, and
    ``ν ≈ ½·(Δu/u)⁻²`` (JCGM 100, G.4.2) gives ``ν_row = ν_ref/4``.
    """
    return math.inf if not math.isfinite(dof) else float(dof) / 4.0


def _coverage_factor(coverage, dof_eff) -> float:
    """``k = t_{(1+p)/2}(ν_eff)``, the normal quantile for ν = ∞ (JCGM 100, G.3.4)."""
    q = 0.5 * (1.0 + coverage)
    if not math.isfinite(dof_eff):
        return float(scipy.stats.norm.ppf(q))
    return float(scipy.stats.t.ppf(q, dof_eff))


def _findings(
    *, sigma, U, u_c, u_a, shift, q, coverage, k, k_t, k_method, noise=None
) -> list[dict]:
    out = []
    if noise is not None and noise > 0:
        out.append(
            {
                "code": "reference_noise_corrected",
                "text": (
                    f"The reference's stated white reading noise s = {noise:.3g}° is removed "
                    f"from σ: σ = √(σ̂² − s²) = {math.sqrt(max(sigma**2 - noise**2, 0.0)):.4g}° "
                    f"(σ̂ = {sigma:.4g}°), with the uncertainty of s in the budget."
                ),
                "ref_noise_deg": float(noise),
                "sigma_corrected_deg": math.sqrt(max(sigma**2 - noise**2, 0.0)),
            }
        )
    if abs(shift) > 0.1 * U:
        why = (
            "the reference's random error and the device's resolution make σ̂ too large"
            if shift < 0
            else "the reference's scale or time error can hide part of the device's error"
        )
        out.append(
            {
                "code": "budget_shift",
                "text": (
                    f"σ is reported as measured, but {why}: the budget puts the true σ "
                    f"{abs(shift):.3g}° {'below' if shift < 0 else 'above'} it on average, "
                    f"and its {coverage:.0%} interval is moved by that much."
                ),
                "shift_deg": float(shift),
                "U_deg": float(U),
            }
        )
    if k_method == "convolution":
        out.append(
            {
                "code": "budget_non_normal",
                "text": (
                    f"A contribution that is not normal dominates the budget: the coverage "
                    f"factor k = {k:.3g} comes from the convolved distributions of the "
                    f"contributions, not from Student's t ({k_t:.3g})."
                ),
                "k": float(k),
                "k_t": float(k_t),
            }
        )
    if q > 0 and q * q / 12.0 > sigma * sigma / 4.0:
        out.append(
            {
                "code": "resolution_coarse",
                "text": (
                    f"The device's resolution {q:.3g}° is not small against σ = {sigma:.3g}°: "
                    f"σ is the error as read and holds its quantisation error (q²/12 where the "
                    f"motion sweeps the steps); where the motion dwells within a step that "
                    f"error follows the motion and the interval of σ may be too narrow."
                ),
                "resolution_deg": float(q),
                "sigma_deg": float(sigma),
            }
        )
    if u_c > math.sqrt(2.0) * u_a:
        out.append(
            {
                "code": "budget_type_b_dominates",
                "text": (
                    f"The bench reference's contributions outweigh the sampling of σ: "
                    f"u_c = {u_c:.3g}° against {u_a:.3g}° from the record alone, so a longer "
                    f"record will not make U = {U:.3g}° ({coverage:.0%}) much smaller."
                ),
                "u_c_deg": float(u_c),
                "u_type_a_deg": float(u_a),
                "U_deg": float(U),
            }
        )
    return out


def _num(v):
    v = float(v)
    return v if math.isfinite(v) else None
