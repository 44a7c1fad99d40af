"""A sequential decision on σ (and |mean|) against a tolerance: stop a bench run once it is certain.

The fixed-length rules of :mod:`analysis.conformity` decide once, on the whole record. Here the
record is looked at while it grows, at looks ``t_1 < … < t_K = T`` fixed before the run, and the
run stops at the first look where the verdict is already certain at the level the design
allows for that look; a run that reaches ``T`` undecided is decided by the fixed-length rule.

Statistic and information (S1)
    At a look, the record so far is evaluated (:func:`analysis.spectral.evaluate`) and the
    guarded rule's specific risk ``p_k = P(σ > σ_L | σ̂_k, ν_k)`` of
    :func:`analysis.conformity.sigma_posterior` (C1, C1', C2) is computed. For a Gaussian
    error ``ln σ̂²`` is about normal with variance ``2/ν`` ([3] Sect. 8.2), so
    ``Z_k = Φ⁻¹(1 − p_k)`` is the standardised statistic with *information* ``I_k = ν_k/2``:
    the effective degrees of freedom of the error seen so far, not the sample count. A
    narrow-band error holds a few ν per minute however fast it is sampled; a broad-band one
    hundreds. Successive ``σ̂²_k`` are running averages of the same error, so the ``Z_k``
    have the canonical joint distribution of group-sequential tests ([2] §3.1, §11):
    ``corr(Z_j, Z_k) = √(I_j/I_k)``, independent increments of the score ``Z_k√I_k``.
    The mean is treated alike with ``I = 1/u_μ²`` (``u_μ`` from its long-run variance, C3).

α-spending (S2)
    The probability of a false accept at the looks before ``T`` is spent along the
    information fraction ``τ_k = I_k/I_max`` by a Lan–DeMets spending function ([1], [2]
    §7.2): O'Brien–Fleming type ``α(τ) = 2(1 − Φ(z_{1−α/2}/√τ))`` (default: almost nothing
    early, where the record is short and ν itself is estimated worst) or Pocock type
    ``α(τ) = α·ln(1 + (e − 1)τ)``. ``I_max`` is the planned ν (``planned_dof``) when stated,
    otherwise projected from the rate so far, ``I_k·T/t_k`` (then ``τ_k = t_k/T`` while ν
    grows in proportion to time). At look ``k`` the boundary ``c_k`` solves
    ``P₀(Z_1 < c_1, …, Z_{k−1} < c_{k−1}, Z_k ≥ c_k) = α(τ_k) − spent`` under ``σ = σ_L``
    (recursive numerical integration over the score, [2] §19.2); a look where ν did not
    grow spends nothing. The look passes when ``p_k ≤ α'_k = 1 − Φ(c_k)``, its *nominal
    level*, and fails when ``P(σ ≤ σ_L | data) ≤ α'_k`` (the same boundary on the other
    side: non-binding, each side computed as if the other did not exist, which is
    conservative for both). With a |mean| limit it passes when both criteria pass at their
    own boundaries and fails when either fails.

The final look (S3)
    At ``T`` the fixed-length rule (:func:`analysis.conformity.decide_values`, α = 2.5 %)
    decides, so a run never stopped gets exactly the verdict it would have had without
    looks. The overall false-accept probability at ``σ = σ_L`` is then the fixed rule's plus
    ``P(a look passes, the fixed rule at T would not)``; under O'Brien–Fleming spending the
    passing paths stay below the limit and the excess is a few tenths of a point
    (``benchmarks/bench_sequential.py``).

Guards (S4)
    No look before ``min_duration_s`` (by default the longer of a fifth of the run and what
    the program's motion check needs: one period of a bench program and eight frequency
    bins across its band, :func:`analysis.program.check_motion`) and no look with ``ν <
    min_dof``: below, the χ² law of σ̂ and the estimate of ν itself are least reliable.

References
----------
.. [1] K. K. G. Lan, D. L. DeMets, "Discrete sequential boundaries for clinical trials",
   Biometrika 70(3), 1983, pp. 659–663.
.. [2] C. Jennison, B. W. Turnbull, "Group Sequential Methods with Applications to Clinical
   Trials", Chapman & Hall/CRC, 2000, §3.1, §7.2, §11, §19.2.
.. [3] J. S. Bendat, A. G. Piersol, "Random Data", 4th ed., Wiley, 2010, Sect. 8.2.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import scipy.optimize
import scipy.special

from analysis.conformity import (
    ALPHA,
    Decision,
    decide_values,
    mean_posterior_exceeds,
    sigma_limits,
    sigma_posterior,
)
from analysis.errors import AnalysisError, RecordTooShortError

__all__ = [
    "MIN_DOF",
    "SPENDINGS",
    "LookState",
    "SequentialDecision",
    "SequentialDesign",
    "SequentialMonitor",
    "boundary_levels",
    "decide_sequentially",
    "design_sequential",
    "spend",
]

#: Spending functions: Lan–DeMets O'Brien–Fleming and Pocock types.
SPENDINGS = ("obrien-fleming", "pocock")
_NAMES = {
    "obrien-fleming": "O'Brien–Fleming α-spending on ν_eff",
    "pocock": "Pocock α-spending on ν_eff",
}
_REFERENCE = (
    "Lan & DeMets, Biometrika 70(3), 1983, 659–663; Jennison & Turnbull, Group Sequential "
    "Methods with Applications to Clinical Trials, 2000, §7.2, §19.2"
)
#: No look holds fewer effective degrees of freedom of σ̂² (S4).
MIN_DOF = 20.0
#: Without a motion target, no look before this share of the planned run (S4).
MIN_FRACTION = 0.2
#: The looks when none are given, as fractions of the planned run: every tenth from a fifth up
#: to half of it, then the end. The stop-time targets are met by half the run, and a look in
#: the second half mostly adds false accepts (benchmarks/bench_sequential.py, devices at the
#: limit passed by the looks but failed by the fixed rule on the same records: 6 of 400
#: 30-minute narrow-band records with ten equally spaced looks, 3 with these; 2 and 0 of 200
#: 60-minute ones), at the same median stop times on 60-minute records.
DEFAULT_LOOK_FRACTIONS = (0.2, 0.3, 0.4, 0.5, 1.0)
_GRID = 401
_STATES = ("waiting", "too early", "continue", "pass", "fail", "final")
_TEXTS = {
    "before_first_look": "No look yet: the first is at {next_s:.0f} s.",
    "before_min_duration": "Too early: no look before {min_s:.0f} s (motion check, minimum).",
    "record_too_short": "Too early: the record so far is too short for a spectral estimate.",
    "below_min_dof": "Too early: ν = {dof:.1f} of σ̂² is below the minimum {min_dof:.0f}.",
    "no_information": "Continue: ν did not grow since the last look; this look spends nothing.",
    "within_bounds": (
        "Continue: k·σ̂ = {q:.4g}° is between the pass bound {lo:.4g}° and the fail bound "
        "{hi:.4g}° of this look."
    ),
    "mean_undecided": "Continue: σ passes but |mean| = {m:.4g}° is not yet certain.",
    "sigma_below_bound": (
        "Pass: k·σ̂ = {q:.4g}° ≤ {lo:.4g}°, the pass bound of look {look} "
        "(P(k·σ > L) = {p:.2g} ≤ {a:.2g}, the nominal level)."
    ),
    "sigma_above_bound": (
        "Fail: k·σ̂ = {q:.4g}° ≥ {hi:.4g}°, the fail bound of look {look} "
        "(P(k·σ ≤ L) = {p:.2g} ≤ {a:.2g})."
    ),
    "both_below_bound": (
        "Pass: k·σ̂ = {q:.4g}° ≤ {lo:.4g}° and |mean| = {m:.4g}° within {L:.4g}°, both at "
        "the bounds of look {look} (P(k·σ > L) = {p:.2g}, P(|μ| > L_μ) = {pm:.2g}, nominal "
        "level {a:.2g})."
    ),
    "mean_above_bound": "Fail: |mean| = {m:.4g}° is certainly above the limit {L:.4g}°.",
    "error_constant": "The error is constant: σ = 0 exactly; |mean| decides.",
    "fixed_length": (
        "Undecided at the looks: the {rule} rule on the whole record decides at the level "
        "the spending left, α = {level:.3g}: {verdict} (the fixed-length rule alone: {fixed})."
    ),
    "fixed_length_differs": (
        "Undecided at the looks: the {rule} rule on the whole record decides at the level "
        "the spending left, α = {level:.3g}: {verdict}; the fixed-length rule alone, at "
        "α = 2.5 %, would say {fixed} — the looks' price."
    ),
}


# --------------------------------------------------------------------------------------------
# design


def spend(tau: float, alpha: float, spending: str = "obrien-fleming") -> float:
    """Cumulative α spent at information fraction `tau` (Lan & DeMets 1983).

    ``α(τ) = 2(1 − Φ(z_{1−α/2}/√τ))`` (O'Brien–Fleming type) or ``α·ln(1 + (e − 1)τ)``
    (Pocock type), both ``0`` at ``τ = 0`` and ``α`` at ``τ = 1``.
    """
    tau = min(max(float(tau), 0.0), 1.0)
    if tau <= 0.0:
        return 0.0
    if tau >= 1.0 and spending in SPENDINGS:
        return float(alpha)
    if spending == "obrien-fleming":
        z = float(scipy.special.ndtri(1.0 - alpha / 2.0))
        return float(2.0 * scipy.special.ndtr(-z / math.sqrt(tau)))
    if spending == "pocock":
        return float(alpha * math.log1p((math.e - 1.0) * tau))
    raise AnalysisError(f"unknown spending {spending!r} (expected one of {', '.join(SPENDINGS)})")


@dataclass(frozen=True)
class SequentialDesign:
    """The stopping rule, fixed before the run.

    Attributes
    ----------
    name : str
        E.g. ``"O'Brien–Fleming α-spending on ν_eff"``.
    spending : str
        One of :data:`SPENDINGS`.
    reference : str
    alpha : float
        α per side: false accept (pass side) and false reject at the limit (fail side).
    n_looks : int
        Looks, the last at `duration_s`.
    looks_s : tuple of float
        Look times, s into the run.
    min_dof : float
        No look with a smaller ν of σ̂².
    min_duration_s : float
        No look before, s.
    duration_s : float
        The planned run, s: the fixed-length rule decides there.
    planned_dof : float or None
        ν expected at `duration_s` (``I_max``); None: projected look by look.
    rule : str
        ``"guarded"`` or ``"non_binary"`` (of the final look; the looks are guarded).
    k, sigma_limit, mean_limit : float
        The tolerance: ``k·σ ≤ sigma_limit`` and ``|mean| ≤ mean_limit`` (deg, optional).
    final_alpha : str
        ``"spent"``: the last look decides at the level the spending left (the design's
        false-accept probability is α); ``"full"``: at the full α, as the fixed-length rule
        (the looks then add to it, S3).
    """

    name: str
    spending: str
    reference: str
    alpha: float
    n_looks: int
    looks_s: tuple[float, ...]
    min_dof: float
    min_duration_s: float
    duration_s: float
    planned_dof: float | None
    rule: str
    k: float
    sigma_limit: float
    mean_limit: float | None = None
    final_alpha: str = "spent"

    def to_dict(self) -> dict:
        return _clean(asdict(self))

    @property
    def fingerprint(self) -> str:
        """SHA-256 of the design's canonical JSON: stored at the start, it shows the rule
        the run was stopped by is the one fixed before it."""
        text = json.dumps(self.to_dict(), sort_keys=True, ensure_ascii=False)
        return hashlib.sha256(text.encode()).hexdigest()


def _motion_min_s(program) -> float:
    """What :func:`analysis.program.check_motion` needs: 8 bins across the band, one period."""
    if program is None:
        return 0.0
    profile = getattr(program, "profile", program)
    lo, hi = (float(v) for v in profile.band)
    f_hz = getattr(program, "f_hz", None)
    if lo <= 0:
        if f_hz is not None and len(f_hz):
            lo = float(f_hz[0]) / 2.0
        else:
            f = np.asarray(profile.f, dtype=float)
            lo = float(f[f > 0][0])
    need = 8.0 / (hi - lo) if hi > lo else 0.0
    period = getattr(program, "duration_s", None)
    if f_hz is not None and period is not None:
        need = max(need, float(period))
    return need


def design_sequential(
    duration_s: float,
    *,
    k: float,
    sigma_limit: float,
    mean_limit: float | None = None,
    rule: str = "guarded",
    looks=None,
    min_duration_s: float | None = None,
    min_dof: float = MIN_DOF,
    spending: str = "obrien-fleming",
    alpha: float = ALPHA,
    planned_dof: float | None = None,
    program=None,
    final_alpha: str = "spent",
) -> SequentialDesign:
    """The design of a sequential decision, before the run (S2, S4).

    Parameters
    ----------
    duration_s : float
        Planned run, s (> 0).
    k, sigma_limit, mean_limit, rule
        As :func:`analysis.conformity.decide_values`; ``rule`` ``"guarded"`` or
        ``"non_binary"`` (a shared-risk ``"simple"`` rule has no risk to spend).
    looks : int or sequence of float, optional
        Number of equally spaced looks, or the look times, s; the last look is always at
        `duration_s`. Default :data:`DEFAULT_LOOK_FRACTIONS` of it (0.2, 0.3, 0.4, 0.5, 1).
    min_duration_s : float, optional
        No look before, s. Default the longer of ``MIN_FRACTION·duration_s`` and what the
        motion check of `program` needs.
    min_dof : float
        No look with ν of σ̂² below it (default :data:`MIN_DOF`).
    spending : {"obrien-fleming", "pocock"}
    alpha : float
        α per side (default :data:`analysis.conformity.ALPHA`, 2.5 %).
    planned_dof : float, optional
        ν expected at the end; default projected from the rate so far.
    program : BenchProgram or SeaStateProfile, optional
        The motion target: the run is not stopped before its motion check can be judged.
    final_alpha : {"spent", "full"}
        The last look's level (S3): what the spending left (default) or the full α.

    Returns
    -------
    SequentialDesign
    """
    t_end = float(duration_s)
    if not (math.isfinite(t_end) and t_end > 0):
        raise AnalysisError(f"the planned duration must be > 0 s, got {duration_s!r}")
    if rule not in ("guarded", "non_binary"):
        raise AnalysisError(
            f"a sequential decision needs the guarded or non-binary rule, got {rule!r} "
            "(the simple rule states no risk to spend)"
        )
    if spending not in SPENDINGS:
        raise AnalysisError(
            f"unknown spending {spending!r} (expected one of {', '.join(SPENDINGS)})"
        )
    for key, v in (("k", k), ("sigma_limit", sigma_limit), ("mean_limit", mean_limit)):
        if key == "mean_limit" and v is None:
            continue
        if not (v is not None and math.isfinite(v) and v > 0):
            raise AnalysisError(f"{key} must be a positive number, got {v!r}")
    if final_alpha not in ("spent", "full"):
        raise AnalysisError(f"final_alpha must be 'spent' or 'full', got {final_alpha!r}")
    if not 0 < alpha < 0.5:
        raise AnalysisError(f"alpha must be in (0, 0.5), got {alpha!r}")
    if looks is None:
        times = [t_end * f for f in DEFAULT_LOOK_FRACTIONS]
    elif isinstance(looks, (int, np.integer)):
        n = int(looks)
        if n < 1:
            raise AnalysisError(f"looks must be at least 1, got {looks!r}")
        times = [t_end * (i + 1) / n for i in range(n)]
    else:
        times = [*sorted({float(v) for v in looks if 0 < float(v) < t_end}), t_end]
    times = sorted(set(times))
    t_min = MIN_FRACTION * t_end if min_duration_s is None else float(min_duration_s)
    t_min = max(t_min, _motion_min_s(program))
    return SequentialDesign(
        name=_NAMES[spending],
        spending=spending,
        reference=_REFERENCE,
        alpha=float(alpha),
        n_looks=len(times),
        looks_s=tuple(times),
        min_dof=float(min_dof),
        min_duration_s=float(t_min),
        duration_s=t_end,
        planned_dof=None if planned_dof is None else float(planned_dof),
        rule=rule,
        k=float(k),
        sigma_limit=float(sigma_limit),
        mean_limit=None if mean_limit is None else float(mean_limit),
        final_alpha=final_alpha,
    )


# --------------------------------------------------------------------------------------------
# boundaries (S2): recursive integration of the score under the null


class _Boundary:
    """One side's group-sequential boundary, look by look, for the information seen."""

    def __init__(self, alpha: float, spending: str):
        self.alpha = alpha
        self.spending = spending
        self.info = 0.0
        self.spent = 0.0
        self.grid: np.ndarray | None = None  # score s = Z·√I of the paths not yet stopped
        self.dens: np.ndarray | None = None  # their sub-density
        self._last = 0.0  # the latest look's nominal level

    def next(self, info: float, tau: float) -> float:
        """The nominal level ``α'_k`` of a look with information `info` at fraction `tau`."""
        self._last = self._next(info, tau)
        return self._last

    def _next(self, info: float, tau: float) -> float:
        target = spend(tau, self.alpha, self.spending) - self.spent
        delta = info - self.info
        if not (delta > 1e-9 * max(info, 1.0)) or target <= 0:
            return 0.0
        if self.grid is None:
            b = math.sqrt(info) * float(scipy.special.ndtri(1.0 - target))
            self._start(info, b)
            self.spent += target
            return target
        u, f = self.grid, self.dens
        assert f is not None
        sd = math.sqrt(delta)

        def crossed(b):
            return float(np.dot(f, scipy.special.ndtr((u - b) / sd)))

        mass = float(np.sum(f))
        if target >= mass * (1 - 1e-12):
            b, used = -math.inf, mass
        else:
            lo, hi = float(u[0]) - 10 * sd, float(u[-1]) + 10 * sd
            b = float(scipy.optimize.brentq(lambda v: crossed(v) - target, lo, hi, xtol=1e-10))
            used = target
        self._propagate(info, b, sd)
        self.spent += used
        return float(scipy.special.ndtr(-b / math.sqrt(info))) if math.isfinite(b) else 1.0

    def last(self, alpha: float) -> float:
        """The level the last look took (after :meth:`next` at τ = 1); when ν did not grow
        there, ``α − spent`` (Bonferroni: never more than the spending left)."""
        return self._last if self._last > 0 else max(alpha - self.spent, 0.0)

    def _start(self, info, b):
        s = _grid(-8.0 * math.sqrt(info), b)
        dens = np.exp(-0.5 * s * s / info) / math.sqrt(2 * math.pi * info)
        self.grid, self.dens, self.info = s, dens * _weights(s), info

    def _propagate(self, info, b, sd):
        u, f = self.grid, self.dens
        assert u is not None and f is not None
        top = b if math.isfinite(b) else float(u[-1]) + 8 * sd
        s = _grid(min(-8.0 * math.sqrt(info), float(u[0])), top)
        kern = np.exp(-0.5 * ((s[:, None] - u[None, :]) / sd) ** 2) / (sd * math.sqrt(2 * math.pi))
        self.grid, self.dens, self.info = s, (kern @ f) * _weights(s), info


def boundary_levels(
    info, tau, *, alpha: float = ALPHA, spending: str = "obrien-fleming"
) -> tuple[float, ...]:
    """The nominal levels ``α'_k`` of one side's boundary at looks of information `info` (S2).

    Parameters
    ----------
    info : sequence of float
        ``I_k`` (``ν_k/2`` for σ), increasing; a look whose information did not grow gets 0.
    tau : sequence of float
        Information fractions ``τ_k`` in (0, 1].
    alpha, spending
        As :func:`spend`.

    Returns
    -------
    tuple of float
        ``α'_k = 1 − Φ(c_k)``, with ``c_k`` such that, for a standard Brownian motion ``B``
        observed at the ``I_k``, ``P(first Z_k = B(I_k)/√I_k ≥ c_k at look k) =
        α(τ_k) − α(τ_{k−1})`` (Jennison & Turnbull 2000, §19.2).
    """
    b = _Boundary(float(alpha), spending)
    return tuple(b.next(float(i), float(t)) for i, t in zip(info, tau, strict=True))


def _grid(lo: float, hi: float) -> np.ndarray:
    return np.linspace(lo, hi, _GRID)


def _weights(s: np.ndarray) -> np.ndarray:
    """Simpson weights of the grid (odd number of points)."""
    h = (s[-1] - s[0]) / (s.size - 1)
    w = np.full(s.size, 2.0)
    w[1::2] = 4.0
    w[0] = w[-1] = 1.0
    return w * h / 3.0


# --------------------------------------------------------------------------------------------
# states


@dataclass(frozen=True)
class LookState:
    """The state of a sequential decision at one look (or between looks).

    Attributes
    ----------
    t_s : float
        Elapsed time of the look (or of the question, between looks), s.
    look : int
        Look number, 1-based (0 before the first).
    state : str
        ``"waiting"`` (before the first look), ``"too early"`` (S4), ``"continue"``,
        ``"pass"``, ``"fail"`` or ``"final"`` (the fixed-length rule decided).
    reason : str
        Code of why (keys of the English texts; a user interface words it from the values).
    text : str
        The English sentence.
    sigma, dof, mean : float or None
        σ̂ (deg), ν of σ̂² and the mean (deg) of the record so far.
    information_fraction : float or None
        ``τ_k`` of the σ boundary.
    nominal_alpha : float or None
        ``α'_k``: the look passes when ``P(k·σ > L) ≤ α'_k``.
    alpha_spent : float
        Cumulative α spent by the σ boundary up to this look (per side).
    p_exceeds : float or None
        ``P(k·σ > L | data so far)``.
    lower_bound, upper_bound : float or None
        The look's pass and fail bounds on ``k·σ̂``, deg.
    mean_p_exceeds, mean_nominal_alpha : float or None
        The same for ``|mean|``.
    next_look_s : float or None
        The next look, s.
    """

    t_s: float
    look: int
    state: str
    reason: str
    text: str
    sigma: float | None = None
    dof: float | None = None
    mean: float | None = None
    information_fraction: float | None = None
    nominal_alpha: float | None = None
    alpha_spent: float = 0.0
    p_exceeds: float | None = None
    lower_bound: float | None = None
    upper_bound: float | None = None
    mean_p_exceeds: float | None = None
    mean_nominal_alpha: float | None = None
    next_look_s: float | None = None

    def to_dict(self) -> dict:
        return _clean(asdict(self))


@dataclass(frozen=True)
class SequentialDecision:
    """The outcome of a sequential decision.

    Attributes
    ----------
    verdict : str
        ``"pass"`` or ``"fail"`` when a look stopped the run, ``"continue"`` when none did
        (then `final`, the fixed-length rule at full length, decides: :attr:`outcome`).
    stop_s : float or None
        When it stopped, s into the record; None when it ran to the end undecided.
    looks : tuple of float
        The looks taken, s.
    alpha_spent : dict
        ``{"pass": α, "fail": α}``: α spent on each side by the looks up to the stop.
    design : SequentialDesign
    history : tuple of LookState
    final : Decision or None
        The fixed-length decision on the whole record when undecided at the looks.
    reason, text : str
        Why it stopped (or did not): the deciding look's reason and sentence.
    duration_s : float
        The record the deciding look evaluated, s (whatever came after a stop is not used).
    fixed_verdict : str or None
        Undecided at the looks: the fixed-length rule's verdict at the full α on the whole
        record, what the run would have had without looks (`final` is at the level the
        spending left, the same when nothing was spent).
    """

    verdict: str
    stop_s: float | None
    looks: tuple[float, ...]
    alpha_spent: dict
    design: SequentialDesign
    history: tuple[LookState, ...]
    final: Decision | None
    reason: str
    text: str
    duration_s: float
    fixed_verdict: str | None = None

    @property
    def outcome(self) -> str:
        """The verdict of the run: the stopping look's, or the fixed-length rule's."""
        if self.verdict == "continue" and self.final is not None:
            return self.final.verdict
        return self.verdict

    @property
    def stop_fraction(self) -> float:
        """``stop_s`` over the planned duration (1 when it ran to the end)."""
        t = self.design.duration_s if self.stop_s is None else self.stop_s
        return t / self.design.duration_s

    def state_at(self, t_s: float) -> LookState:
        """The state a live page would have shown at `t_s` s into the run."""
        return _state_at(self.history, self.design, t_s)

    def to_dict(self) -> dict:
        """JSON-safe plain Python (no NaN or infinity)."""
        return _clean(
            {
                "verdict": self.verdict,
                "outcome": self.outcome,
                "stop_s": self.stop_s,
                "stop_fraction": self.stop_fraction,
                "looks": list(self.looks),
                "alpha_spent": dict(self.alpha_spent),
                "design": self.design.to_dict(),
                "design_fingerprint": self.design.fingerprint,
                "history": [h.to_dict() for h in self.history],
                "final": None if self.final is None else self.final.to_dict(),
                "reason": self.reason,
                "text": self.text,
                "duration_s": self.duration_s,
                "fixed_verdict": self.fixed_verdict,
            }
        )


def _state_at(history, design, t_s) -> LookState:
    t_s = float(t_s)
    done = [h for h in history if h.t_s <= t_s + 1e-9]
    nxt = next((t for t in design.looks_s if t > t_s + 1e-9), None)
    if not done:
        first = design.looks_s[0]
        return LookState(
            t_s=t_s,
            look=0,
            state="waiting",
            reason="before_first_look",
            text=_TEXTS["before_first_look"].format(next_s=first),
            next_look_s=first,
        )
    last = done[-1]
    if last.state in ("pass", "fail", "final"):
        return last
    return LookState(**{**asdict(last), "t_s": t_s, "next_look_s": nxt})


# --------------------------------------------------------------------------------------------
# the monitor


class SequentialMonitor:
    """A sequential decision fed chunk by chunk (a live run), or at once (a finished log).

    Parameters
    ----------
    fs : float
        Sample rate, Hz.
    design : SequentialDesign
        From :func:`design_sequential`, fixed before the run.
    budget : UncertaintyBudget, dict or callable, optional
        Type B rows of the decision (C2): one budget for every look, or a function of the
        look's :class:`~analysis.spectral.Evaluation` returning one.
    evaluate_options : dict, optional
        Keyword options of :func:`analysis.spectral.evaluate` (method, heading, …).

    Notes
    -----
    A look at ``t_k`` evaluates the first ``round(t_k·fs)`` samples, whatever the chunks
    were: the same samples give the same states and verdict as :func:`decide_sequentially`.
    """

    def __init__(self, fs: float, design: SequentialDesign, *, budget=None, evaluate_options=None):
        if not (math.isfinite(fs) and fs > 0):
            raise AnalysisError(f"fs must be > 0 Hz, got {fs!r}")
        self.fs = float(fs)
        self.design = design
        self.budget = budget
        self.evaluate_options = dict(evaluate_options or {})
        self._x: list[np.ndarray] = []
        self._y: list[np.ndarray] = []
        self._n = 0
        self._next = 0  # index of the next look
        self._sigma_b = _Boundary(design.alpha, design.spending)
        self._mean_b = _Boundary(design.alpha, design.spending)
        self.history: list[LookState] = []
        self._result: SequentialDecision | None = None
        self._final_bounds: list[_Boundary] = []

    # -- feeding

    @property
    def elapsed_s(self) -> float:
        return self._n / self.fs

    @property
    def decided(self) -> bool:
        return self._result is not None

    @property
    def state(self) -> LookState:
        """The state now (after the samples received)."""
        if self._result is not None and self.history:
            return self.history[-1]
        return _state_at(self.history, self.design, self.elapsed_s)

    def state_at(self, t_s: float) -> LookState:
        return _state_at(self.history, self.design, t_s)

    def update(self, x_chunk, y_chunk) -> LookState:
        """Append synchronous samples of the reference and the device; take the looks they
        complete. Returns :attr:`state`."""
        x = np.asarray(x_chunk, dtype=float).ravel()
        y = np.asarray(y_chunk, dtype=float).ravel()
        if x.shape != y.shape:
            raise AnalysisError(f"x and y chunks differ in length: {x.size} and {y.size}")
        if self._result is not None:
            return self.state
        self._x.append(x)
        self._y.append(y)
        self._n += x.size
        looks = self.design.looks_s
        while self._result is None and self._next < len(looks):
            m = _samples(looks[self._next], self.fs)
            if m > self._n:
                break
            self._take(looks[self._next], m)
        return self.state

    def finish(self) -> SequentialDecision:
        """The decision: the stopping look's, or the fixed-length rule on all samples."""
        if self._result is None:
            if self._n == 0:
                raise AnalysisError("no samples: nothing to decide")
            self._take(self._n / self.fs, self._n, final=True)
        assert self._result is not None
        return self._result

    # -- looks

    def _take(self, t_s: float, m: int, final: bool = False) -> None:
        from analysis.spectral import evaluate

        self._x = [np.concatenate(self._x)] if len(self._x) > 1 else self._x
        self._y = [np.concatenate(self._y)] if len(self._y) > 1 else self._y
        x, y = self._x[0][:m], self._y[0][:m]
        final = final or self._next == len(self.design.looks_s) - 1
        try:
            ev = evaluate(x, y, self.fs, **self.evaluate_options)
        except RecordTooShortError:
            if final:
                raise
            self._next += 1
            self._record(_early(t_s, self._next, "record_too_short", {}, self._next_s()))
            return
        self.look(t_s, ev, final=final)

    def _next_s(self) -> float | None:
        looks = self.design.looks_s
        return looks[self._next] if self._next < len(looks) else None

    def look(self, t_s: float, evaluation, *, final: bool = False) -> LookState:
        """Take a look on the evaluation of the record up to `t_s` (what :meth:`update` does
        at each look time; public for a caller that evaluates itself). `final`: the
        fixed-length rule decides."""
        if self._result is not None:
            return self.history[-1]
        d = self.design
        while self._next < len(d.looks_s) and t_s >= d.looks_s[self._next] - 1e-9:
            self._next += 1
        final = final or t_s >= d.duration_s - 1e-9
        ev = evaluation
        sigma, dof = float(ev.sigma), float(ev.dof_sigma)
        mean = float(ev.mean)
        common: dict[str, Any] = {"sigma": sigma, "dof": _fin(dof), "mean": mean}
        constant = sigma == 0.0
        if not final and not constant:
            if t_s < d.min_duration_s - 1e-9:
                st = _early(t_s, self._next, "before_min_duration", common, self._next_s(), d)
                return self._record(st)
            if not dof >= d.min_dof:
                st = _early(t_s, self._next, "below_min_dof", common, self._next_s(), d)
                return self._record(st)
        elif constant and not final and t_s < d.min_duration_s - 1e-9:
            st = _early(t_s, self._next, "before_min_duration", common, self._next_s(), d)
            return self._record(st)
        if constant:
            return self._constant(t_s, ev, common)
        if final:
            return self._fixed(t_s, ev, common)
        return self._interim(t_s, ev, common)

    def _record(self, st: LookState) -> LookState:
        self.history.append(st)
        return st

    def _budget(self, ev):
        return self.budget(ev) if callable(self.budget) else self.budget

    def _tau(self, info: float, t_s: float, planned: float | None) -> float:
        if planned is not None and planned > 0:
            return min(1.0, info / planned)
        return min(1.0, t_s / self.design.duration_s)

    def _interim(self, t_s, ev, common) -> LookState:
        d = self.design
        sigma_l = d.sigma_limit / d.k
        info = float(ev.dof_sigma) / 2.0
        planned = None if d.planned_dof is None else d.planned_dof / 2.0
        tau = self._tau(info, t_s, planned)
        a = self._sigma_b.next(info, tau)
        spent = self._sigma_b.spent
        base = {**common, "information_fraction": tau, "alpha_spent": spent}
        if a <= 0.0:
            return self._record(
                _state(t_s, self._next, "continue", "no_information", {}, base, self._next_s())
            )
        ci = tuple(ev.sigma_ci95) if ev.sigma_ci95 else None
        post = sigma_posterior(
            sigma=float(ev.sigma), dof=float(ev.dof_sigma), ci=ci, budget=self._budget(ev)
        )
        p, acc, rej = sigma_limits(post, sigma_l, a)
        q = d.k * float(ev.sigma)
        lo, hi = d.k * acc, d.k * rej
        base.update(nominal_alpha=a, p_exceeds=p, lower_bound=lo, upper_bound=hi)
        values: dict[str, Any] = {"q": q, "lo": lo, "hi": hi, "p": p, "a": a, "look": self._next}
        m_state, m_p, m_a = self._mean_look(ev, t_s)
        base.update(mean_p_exceeds=m_p, mean_nominal_alpha=m_a)
        if 1.0 - p <= a:
            values["p"] = 1.0 - p
            st = _state(t_s, self._next, "fail", "sigma_above_bound", values, base, None)
        elif m_state == "fail":
            values.update(m=abs(float(ev.mean)), L=d.mean_limit)
            st = _state(t_s, self._next, "fail", "mean_above_bound", values, base, None)
        elif p <= a and m_state == "pass" and d.mean_limit is not None:
            values.update(m=abs(float(ev.mean)), L=d.mean_limit, pm=m_p)
            st = _state(t_s, self._next, "pass", "both_below_bound", values, base, None)
        elif p <= a and m_state == "pass":
            st = _state(t_s, self._next, "pass", "sigma_below_bound", values, base, None)
        elif p <= a:
            values.update(m=abs(float(ev.mean)))
            st = _state(t_s, self._next, "continue", "mean_undecided", values, base, self._next_s())
        else:
            st = _state(t_s, self._next, "continue", "within_bounds", values, base, self._next_s())
        self._record(st)
        if st.state in ("pass", "fail"):
            self._conclude(st, final=None)
        return st

    def _mean_look(self, ev, t_s) -> tuple[str, float | None, float | None]:
        """``(state, p, α')`` of the |mean| criterion at an interim look."""
        d = self.design
        if d.mean_limit is None:
            return "pass", None, None
        u = float(ev.mean_u)
        if not (math.isfinite(u) and u > 0):
            return "continue", None, None
        info = 1.0 / (u * u)
        a = self._mean_b.next(info, self._tau(info, t_s, None))
        dof = float(ev.mean_dof) if math.isfinite(float(ev.mean_dof)) else None
        p = mean_posterior_exceeds(float(ev.mean), u, dof, d.mean_limit)
        if a <= 0.0:
            return "continue", p, a
        if 1.0 - p <= a:
            return "fail", p, a
        return ("pass" if p <= a else "continue"), p, a

    def _final_level(self) -> float:
        """``α'_K`` of the last look (S3): what the spending left, or the full α."""
        d = self.design
        if d.final_alpha == "full":
            return d.alpha
        return min(b.last(d.alpha) for b in self._final_bounds)

    def _fixed(self, t_s, ev, common) -> LookState:
        d = self.design
        interim = self._sigma_b.spent
        self._final_bounds = [self._sigma_b]
        self._sigma_b.next(float(ev.dof_sigma) / 2.0, 1.0)
        u = float(ev.mean_u)
        if d.mean_limit is not None and math.isfinite(u) and u > 0:
            self._mean_b.next(1.0 / (u * u), 1.0)
            self._final_bounds.append(self._mean_b)
        level = self._final_level()
        kw: dict[str, Any] = {
            "rule": d.rule,
            "k": d.k,
            "sigma": float(ev.sigma),
            "dof": float(ev.dof_sigma),
            "sigma_ci": tuple(ev.sigma_ci95) if ev.sigma_ci95 else None,
            "sigma_limit": d.sigma_limit,
            "budget": self._budget(ev),
            "mean": float(ev.mean),
            "mean_u": _fin(u),
            "mean_dof": _fin(float(ev.mean_dof)),
            "mean_limit": d.mean_limit,
        }
        dec = decide_values(**kw, alpha=level)
        fixed = dec if level == d.alpha else decide_values(**kw)
        c = dec.criteria[0]
        base = {
            **common,
            "information_fraction": 1.0,
            # every look's: α by construction, or (the full α at T) a Bonferroni bound
            "alpha_spent": d.alpha if d.final_alpha == "spent" else interim + d.alpha,
            "nominal_alpha": level,
            "p_exceeds": c.p_exceeds,
            "lower_bound": c.acceptance_limit,
            "upper_bound": c.rejection_limit,
        }
        values = {
            "rule": d.rule.replace("_", "-"),
            "verdict": dec.verdict,
            "level": level,
            "fixed": fixed.verdict,
        }
        reason = "fixed_length" if dec.verdict == fixed.verdict else "fixed_length_differs"
        st = _state(t_s, self._next, "final", reason, values, base, None)
        self._record(st)
        self._conclude(st, final=dec, fixed=fixed)
        return st

    def _constant(self, t_s, ev, common) -> LookState:
        """σ̂ = 0 exactly (``error_constant``): σ passes with certainty; the mean is exact."""
        d = self.design
        verdict = "pass"
        if d.mean_limit is not None and abs(float(ev.mean)) > d.mean_limit:
            verdict = "fail"
        base = {**common, "p_exceeds": 0.0, "alpha_spent": self._sigma_b.spent}
        st = _state(t_s, self._next, verdict, "error_constant", {}, base, None)
        self._record(st)
        self._conclude(st, final=None)
        return st

    def _conclude(
        self, st: LookState, final: Decision | None, fixed: Decision | None = None
    ) -> None:
        stopped = st.state in ("pass", "fail")
        spent = st.alpha_spent
        self._result = SequentialDecision(
            verdict=st.state if stopped else "continue",
            stop_s=st.t_s if stopped else None,
            looks=tuple(h.t_s for h in self.history),
            alpha_spent={"pass": spent, "fail": spent},
            design=self.design,
            history=tuple(self.history),
            final=final,
            reason=st.reason,
            text=st.text,
            duration_s=st.t_s,
            fixed_verdict=None if fixed is None else fixed.verdict,
        )


def _samples(t_s: float, fs: float) -> int:
    return round(t_s * fs)


def _state(t_s, look, state, reason, values, base, next_s) -> LookState:
    return LookState(
        t_s=float(t_s),
        look=int(look),
        state=state,
        reason=reason,
        text=_TEXTS[reason].format(**values),
        next_look_s=next_s,
        **base,
    )


def _early(t_s, look, reason, common, next_s, design=None) -> LookState:
    values: dict[str, Any] = {}
    if design is not None:
        values = {
            "min_s": design.min_duration_s,
            "min_dof": design.min_dof,
            "dof": common.get("dof") or 0.0,
        }
    return _state(t_s, look, "too early", reason, values, dict(common), next_s)


def _fin(v):
    return None if v is None or not math.isfinite(v) else float(v)


def _clean(v):
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if isinstance(v, (float, np.floating)):
        v = float(v)
        return v if math.isfinite(v) else None
    if isinstance(v, np.integer):
        return int(v)
    return v


# --------------------------------------------------------------------------------------------
# offline


def decide_sequentially(
    x,
    y,
    fs: float,
    *,
    k: float,
    sigma_limit: float,
    mean_limit: float | None = None,
    rule: str = "guarded",
    looks=None,
    min_duration_s: float | None = None,
    min_dof: float = MIN_DOF,
    budget=None,
    spending: str = "obrien-fleming",
    alpha: float = ALPHA,
    planned_dof: float | None = None,
    duration_s: float | None = None,
    program=None,
    final_alpha: str = "spent",
    evaluate_options: dict | None = None,
) -> SequentialDecision:
    """Decide ``k·σ ≤ L`` (and ``|mean| ≤ L_μ``) sequentially on a record, as if it were live.

    Parameters
    ----------
    x, y : array_like
        Reference and device angles, deg, synchronous at `fs`.
    fs : float
        Sample rate, Hz.
    k, sigma_limit, mean_limit, rule
        The tolerance and the final look's rule (:func:`analysis.conformity.decide_values`).
    looks, min_duration_s, min_dof, spending, alpha, planned_dof, program, final_alpha
        The design (:func:`design_sequential`).
    budget : UncertaintyBudget, dict or callable, optional
        Type B rows (C2), or a function of each look's evaluation returning them.
    duration_s : float, optional
        The planned run, s (default the record's length ``N/fs``).
    evaluate_options : dict, optional
        Options of :func:`analysis.spectral.evaluate`.

    Returns
    -------
    SequentialDecision
        ``verdict`` ``"pass"``/``"fail"`` with ``stop_s`` when a look decided, else
        ``"continue"`` with ``final`` the fixed-length decision on the whole record.

    Notes
    -----
    At a look ``k`` the guarded specific risk ``p_k = P(k·σ > L | σ̂_k, ν_k)`` is compared with
    the nominal level ``α'_k`` of a Lan–DeMets spending boundary on the information
    ``I_k = ν_k/2`` (module notes S1–S4); the last look is the fixed-length rule.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(3)
    >>> t = np.arange(9000) / 10.0
    >>> x = 5 * np.sin(2 * np.pi * 0.1 * t)
    >>> r = decide_sequentially(x, x + 0.2 * rng.standard_normal(t.size), 10.0, k=1,
    ...                         sigma_limit=0.5)
    >>> r.verdict, r.stop_s
    ('pass', 180.0)
    """
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if x.shape != y.shape:
        raise AnalysisError(f"x and y differ in length: {x.size} and {y.size}")
    if x.size == 0:
        raise AnalysisError("no samples: nothing to decide")
    if not (fs is not None and math.isfinite(fs) and fs > 0):
        raise AnalysisError(f"fs must be > 0 Hz, got {fs!r}")
    design = design_sequential(
        x.size / fs if duration_s is None else duration_s,
        k=k,
        sigma_limit=sigma_limit,
        mean_limit=mean_limit,
        rule=rule,
        looks=looks,
        min_duration_s=min_duration_s,
        min_dof=min_dof,
        spending=spending,
        alpha=alpha,
        planned_dof=planned_dof,
        program=program,
        final_alpha=final_alpha,
    )
    mon = SequentialMonitor(fs, design, budget=budget, evaluate_options=evaluate_options)
    mon.update(x, y)
    return mon.finish()
