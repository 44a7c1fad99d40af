"""Decision rules for statements of conformity (ILAC-G8:09/2019; JCGM 106:2012), pure functions.

A tolerance states an upper limit ``L`` (deg) on ``k·σ`` (``k = 1`` for a limit on σ itself,
``k = 2`` where a standard states an amplitude) and optionally an upper limit ``L_μ`` on the
mean error ``|μ|``. :func:`decide` compares an evaluation (:func:`analysis.spectral.evaluate`)
and, when there is one, its uncertainty budget (:func:`analysis.uncertainty.uncertainty_budget`)
with them and returns the verdict, the acceptance limits and the false-accept risk of every
criterion.

State of knowledge of σ (C1)
    The variance estimate of a Gaussian error is ``σ̂² = σ_p²·χ²_ν/ν`` ([3] Sect. 8.2), ``σ_p``
    the process σ, ``ν`` the evaluation's ``dof_sigma``. The sampling part of σ is therefore

        σ_A = c·√(ν'/χ²_ν'),                                                          (C1)

    with ``c = σ̂`` and ``ν' = ν`` for the plain chi-square interval, ``c = σ̂/√(1 − ℓ)`` when
    the evaluation shifted it for the variance its centring removes (``ℓ``, the record's mean
    or each Welch segment's); when it widened its interval beyond it (Welch's time-domain
    extension, an unresolved drift) ``c`` and
    ``ν'`` are the pair that reproduces the stated 95 % interval ``[σ_lo, σ_hi]`` exactly
    (``σ_lo = c·√(ν'/χ²_{0.975,ν'})``, ``σ_hi = c·√(ν'/χ²_{0.025,ν'})``). χ is skewed: at
    ν = 20 the 97.5 % end is 1.44·σ̂, where a symmetric ``σ̂ + t·σ̂/√(2ν)`` gives 1.33·σ̂ — the
    reason a guard band from the budget's symmetric U passed 10 % of devices at the limit.

The estimated ν (C1')
    ``ν`` is itself estimated from the record's correlation function, and on a record a few
    correlation windows long a σ̂ that came out low often comes with a ν that came out high;
    (C1) is therefore averaged over ``ν' = ν̂'·e^{r_ν·z}``, ``z`` standard normal,
    ``r_ν² = NU_REL_VAR/ν̂'`` (Gauss–Hermite quadrature, or one ν per Monte Carlo draw).

Type B rows (C2)
    The budget's type B rows enter in the variance, as in its measurement model
    (:mod:`analysis.uncertainty`, U1): ``σ² = σ_A² + Σ_i d_i`` with, for each row drawn from
    its stated distribution, ``d = 2x·c·σ̂ + x²·(c₂·σ̂ + c²)`` for the scale and timing rows
    (``= 2κC' + κ²S``, exactly), ``d = −s²`` for a stated reference noise ``s`` (with its own
    ν) and,
    for a correction on σ itself (rectangular ``±√3·u_x``), ``σ → σ + Δ``. The distribution
    of the true σ is the Monte Carlo of (C1) and (C2) (JCGM 101, 5.9: ``DRAWS`` draws, fixed
    seed, so a decision is reproducible).

An unknown reference noise (C2')
    A one-sided variance row (the reference's reading noise known only as ``v`` somewhere in
    ``[0, √12·u_x]``, :mod:`analysis.uncertainty`) widens the budget's interval but is not
    subtracted in a decision: the noise may be absent, and a device is credited only with
    what was shown (a stated noise, ``ReferenceData(ref_noise_deg=…)``, is). Crediting its
    expected share passed 3.0–3.7 % of devices exactly at the limit on 15-minute records.

State of knowledge of the mean (C3)
    ``μ ~ μ̂ + u_μ·t_ν_μ``, ``u_μ`` and ``ν_μ`` from the long-run variance of the error
    (``Evaluation.mean_u``, ``mean_dof``).

Specific risk (C4)
    ``P_FA = P(true value > limit | data)`` under (C1)–(C3) (JCGM 106:2012 §9.5.2, the
    specific risk of an accepted item); for the mean ``P(|μ| > L_μ)``.

Rules (ILAC-G8:09/2019 §4.2; ``q`` = k·σ̂ or |μ̂|)
    * ``simple`` (§4.2.1, shared risk): pass when ``q ≤ L``, else fail.
    * ``guarded`` (§4.2.2, guard band for a specific risk ≤ α = 2.5 %, JCGM 106 §8.3.2): pass
      when ``P_FA ≤ α``, i.e. ``q ≤ A`` with the acceptance limit ``A`` the value at which
      ``P_FA = α``; else fail.
    * ``non_binary`` (§4.2.3, figure 6): pass when ``P_FA ≤ α``; conditional pass when
      ``q ≤ L`` (but ``P_FA > α``); conditional fail when ``q > L`` and
      ``P(true ≤ L) > α``; fail when ``P(true ≤ L) ≤ α`` (``q`` beyond the rejection limit).

The overall verdict is the worst criterion's; the overall risk of an accepted device is the
sum of the criteria's risks (a Bonferroni bound on ``P(any criterion not met)``).

References
----------
.. [1] ILAC-G8:09/2019, "Guidelines on Decision Rules and Statements of Conformity",
   §4.2.1–4.2.3, figure 6.
.. [2] JCGM 106:2012, "Evaluation of measurement data — The role of measurement uncertainty in
   conformity assessment", §7 (acceptance limits, guard bands), §8.3, §9.5 (specific risk).
.. [3] J. S. Bendat, A. G. Piersol, "Random Data", 4th ed., Wiley, 2010, Sect. 8.2.
.. [4] JCGM 101:2008, "Propagation of distributions using a Monte Carlo method", 5.9, 7.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import scipy.optimize
import scipy.special
import scipy.stats

from analysis.errors import AnalysisError

__all__ = [
    "ALPHA",
    "DRAWS",
    "RULES",
    "VERDICTS",
    "Criterion",
    "Decision",
    "SigmaPosterior",
    "decide",
    "decide_values",
    "mean_criterion",
    "mean_limits",
    "mean_posterior_exceeds",
    "sigma_criterion",
    "sigma_limits",
    "sigma_posterior",
]

RULES = ("simple", "guarded", "non_binary")
#: From best to worst; the overall verdict is the worst criterion's.
VERDICTS = ("pass", "conditional pass", "conditional fail", "fail")
#: Specific risk the guarded rule accepts (ILAC-G8 §4.2.2: w = U at 95 %, one side 2.5 %).
ALPHA = 0.025
#: Monte Carlo draws of the state of knowledge of σ (JCGM 101, 7.2: 10⁵ for a 95 % interval).
DRAWS = 100_000
#: Seed of those draws: a decision on the same numbers is the same decision.
SEED = 20260
_Z = 1.959963984540054
#: ``r_ν² = NU_REL_VAR/ν``: relative variance of the estimated ν (C1'). Bartlett's ν is
#: ``N/τ̂`` with ``τ̂`` an integrated correlation time summed to an automatic window ``M``;
#: Madras & Sokal give ``var(τ̂)/τ² ≈ 2(2M + 1)/N``, i.e. ``20/ν`` at Sokal's ``M = 5τ``.
#: Risk model v2 took half that; over 800–2 000 records of a device exactly at the limit
#: (``benchmarks/bench_decision.py``'s processes) it passed 3.6 ± 0.4 % (narrow + 120 s drift,
#: 2 min) and 4.3 ± 0.7 % (the same, 15 min), where ``20/ν`` passes 1.8 ± 0.3 % and
#: 2.8 ± 0.6 % (narrow alone: 1.3 and 2.2 %), at 2–6 points more false rejects at 0.8 × the
#: limit. A σ̂ that came out low comes with a ν̂ that came out high (correlation −0.6): the
#: records passed at the limit had ν̂ 1.5–3 × the median.
NU_REL_VAR = 20.0
_GH_X, _GH_W = np.polynomial.hermite_e.hermegauss(40)
_GH_W = _GH_W / _GH_W.sum()


@dataclass(frozen=True)
class Criterion:
    """One measured quantity against its limit.

    Attributes
    ----------
    name : str
        ``"sigma"``, ``"band_sigma"`` or ``"mean"``.
    rule : str
        One of :data:`RULES`.
    k : float
        The limit applies to ``k·value`` (1 for the mean).
    value : float
        σ̂ or |μ̂|, deg.
    quantity : float
        ``k·value``, deg: what is compared with the limit.
    limit : float
        ``L``, deg.
    acceptance_limit : float
        On `quantity`, deg: the guarded rule passes at or below it (``L`` for simple
        acceptance; 0 when no measured value would pass).
    rejection_limit : float
        On `quantity`, deg: the non-binary rule fails above it (``L`` for the other rules).
    interval : tuple of float
        95 % interval of the true value (σ or |μ|'s signed μ), deg.
    verdict : str
        One of :data:`VERDICTS`.
    p_exceeds : float or None
        ``P(true value > limit | data)`` (C4); None when the value has no uncertainty.
    risk_false_accept, risk_false_reject : float or None
        `p_exceeds` when accepted, ``1 − p_exceeds`` when rejected, else None.
    dof : float or None
        ν of the sampling part (σ) or of the mean's interval.
    basis : str
        ``"chi-square"``, ``"chi-square+budget"`` (C1 with C2), ``"long-run variance"`` (C3)
        or ``"none"`` (no uncertainty known: simple acceptance whatever the rule).
    """

    name: str
    rule: str
    k: float
    value: float
    quantity: float
    limit: float
    acceptance_limit: float
    rejection_limit: float
    interval: tuple[float, float]
    verdict: str
    p_exceeds: float | None
    risk_false_accept: float | None
    risk_false_reject: float | None
    dof: float | None
    basis: str

    @property
    def accepted(self) -> bool:
        return self.verdict in ("pass", "conditional pass")


@dataclass(frozen=True)
class Decision:
    """The statement of conformity.

    Attributes
    ----------
    rule : str
    verdict : str
        Worst criterion's verdict.
    criteria : tuple of Criterion
    risk_false_accept : float or None
        Accepted: ``Σ p_exceeds`` over the criteria (bounded by 1), the probability that a
        criterion is not met although the device is accepted; None when rejected.
    risk_by_criterion : dict
        ``{name: p_exceeds}`` of every criterion that has one.
    """

    rule: str
    verdict: str
    criteria: tuple[Criterion, ...]
    risk_false_accept: float | None
    risk_by_criterion: dict

    @property
    def acceptance_limit(self) -> float:
        """The σ criterion's acceptance limit on ``k·σ``, deg."""
        return self.criteria[0].acceptance_limit

    def criterion(self, name: str) -> Criterion:
        for c in self.criteria:
            if c.name == name:
                return c
        raise KeyError(name)

    def to_dict(self) -> dict:
        """JSON-safe plain Python (no NaN or infinity)."""
        return _clean(
            {
                "rule": self.rule,
                "verdict": self.verdict,
                "risk_false_accept": self.risk_false_accept,
                "risk_by_criterion": dict(self.risk_by_criterion),
                "criteria": [asdict(c) for c in self.criteria],
            }
        )


# --------------------------------------------------------------------------------------------
# state of knowledge of σ (C1, C2)


def _chi2_ppf(q: float, nu: float) -> float:
    """``scipy.stats.chi2.ppf(q, nu)`` for 0 < q < 1, to the bit: the same
    ``2·gammaincinv(ν/2, q)`` without the distribution object's argument handling (≈ 35 times
    faster; ``_chi_params`` solves for ν with it, at every look of a live run). NaN for
    ν ≤ 0, NaN or ∞, as ``chi2.ppf``."""
    if not (nu > 0 and math.isfinite(nu)):
        return math.nan
    return float(2 * scipy.special.gammaincinv(nu / 2, q))


def _chi_params(sigma: float, dof: float, ci) -> tuple[float, float]:
    """``(c, ν')`` of (C1): ``(σ̂, ν)``, or the pair that reproduces `ci` when it is wider.

    The evaluation only ever widens its interval beyond the χ²_ν one (the centring loss,
    Welch's time-domain extension), so the wider of the two is the state of knowledge.
    """
    if ci is None:
        return sigma, dof
    lo, hi = (float(v) for v in ci)
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        return sigma, dof
    ratio = hi / lo

    def r(nu):
        return math.sqrt(_chi2_ppf(0.975, nu) / _chi2_ppf(0.025, nu))

    plain = r(dof) if math.isfinite(dof) else 1.0
    if ratio <= plain * (1.0 + 1e-6):
        # not wider than the χ²_ν interval, but it may be shifted up: the centring loss
        # (E[σ̂²] = σ²(1 − ℓ)) divides both ends by √(1 − ℓ), and c is then σ̂/√(1 − ℓ)
        if not math.isfinite(dof):
            return max(sigma, hi), dof
        return max(sigma, hi * math.sqrt(_chi2_ppf(0.025, dof) / dof)), dof
    if ratio <= r(1e7):
        nu = 1e7
    elif ratio >= r(0.2):
        nu = 0.2
    else:
        nu = float(scipy.optimize.brentq(lambda v: r(v) - ratio, 0.2, 1e7, xtol=1e-9, rtol=1e-9))
    c = hi * math.sqrt(_chi2_ppf(0.025, nu) / nu)
    return c, nu


def _rows(budget) -> list[dict]:
    if budget is None:
        return []
    d = budget.to_dict() if hasattr(budget, "to_dict") else dict(budget)
    return [r for r in d.get("rows") or () if r.get("key") != "sampling" and r.get("source") != "A"]


def _draw_input(rng, distribution: str, u: float, n: int) -> np.ndarray:
    if distribution == "rectangular":
        return rng.uniform(-math.sqrt(3.0) * u, math.sqrt(3.0) * u, n)
    if distribution == "triangular":
        h = math.sqrt(6.0) * u
        return rng.triangular(-h, 0.0, h, n)
    return u * rng.standard_normal(n)


def _type_b(rows, sigma: float, rng, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``(Σ d_i, Σ Δ_i)``: variance increments (deg²) and corrections on σ (deg) of (C2)."""
    d = np.zeros(n)
    delta = np.zeros(n)
    for r in rows:
        dist = str(r.get("distribution") or "normal")
        ux = float(r.get("u_x") or 0.0)
        c = float(r.get("c") or 0.0)
        c2 = float(r.get("c2") or 0.0)
        unit = r.get("unit")
        if (ux <= 0 and dist != "stated") or dist == "in σ as read":
            continue  # the device's resolution is part of the measurand (uncertainty U4)
        if dist == "one-sided rectangular":
            # (C2'): an unknown reference noise (variance somewhere in [0, u²]) is not
            # credited to the device: it may be absent. Crediting it as the budget's rectangular
            # passed 3.0–3.7 % of the devices exactly at the limit on 15-minute records, 2.3 %
            # without (benchmarks/bench_decision.py, bench errors). The budget's interval keeps
            # the row; a *stated* noise (below) is subtracted.
            continue
        elif dist == "stated":  # a stated reference noise s: d = −s², s with its own ν
            s2_stated = float(r.get("x") or 0.0)  # s², deg²
            nu = r.get("dof")
            if nu is not None and math.isfinite(float(nu)) and float(nu) > 0:
                d -= s2_stated * rng.chisquare(float(nu), n) / float(nu)
            else:
                d -= s2_stated
        elif unit == "deg" and c == 1.0 and c2 == 0.0:
            delta += _draw_input(rng, dist, ux, n)
        elif unit in ("1", "s"):
            x = _draw_input(rng, dist, ux, n)
            d += 2.0 * x * c * sigma + x * x * (c2 * sigma + c * c)
        else:
            u_sigma = float(r.get("u_sigma_deg") or r.get("u_sigma") or 0.0)
            delta += u_sigma * rng.standard_normal(n)
    return d, delta


def sigma_posterior(
    *,
    sigma: float,
    dof: float,
    ci: tuple[float, float] | None = None,
    budget=None,
    draws: int = DRAWS,
    seed: int = SEED,
) -> SigmaPosterior:
    """Draws of the true σ given σ̂ (C1, C2), as a function of a hypothetical σ̂.

    Parameters
    ----------
    sigma : float
        σ̂, deg (> 0).
    dof : float
        ν of σ̂² (``Evaluation.dof_sigma``, > 0).
    ci : (float, float), optional
        The evaluation's 95 % interval of σ (``sigma_ci95``); (C1) reproduces it.
    budget : UncertaintyBudget or dict, optional
        Its type B rows enter as (C2).
    draws, seed : int
        Monte Carlo size and seed.

    Returns
    -------
    SigmaPosterior
    """
    if not (math.isfinite(sigma) and sigma > 0):
        raise AnalysisError(f"a decision on σ needs σ̂ > 0, got {sigma!r}")
    if not (dof is not None and dof > 0):
        raise AnalysisError(f"a decision on σ needs ν > 0, got {dof!r}")
    c, nu = _chi_params(float(sigma), float(dof), ci)
    rows = _rows(budget)
    finite = math.isfinite(nu) and nu < 1e7
    if not rows and finite:  # (C1) alone: closed forms, no draws
        empty = np.zeros(0)
        return SigmaPosterior(float(sigma), c / float(sigma), empty, empty, empty, float(nu))
    rng = np.random.default_rng(seed)
    if finite:
        nus = np.maximum(nu * np.exp(math.sqrt(NU_REL_VAR / nu) * rng.standard_normal(draws)), 0.5)
        g = nus / rng.chisquare(nus)
    else:
        g = np.ones(draws)
    d, delta = _type_b(rows, float(sigma), rng, draws)
    return SigmaPosterior(
        sigma=float(sigma), ratio=c / float(sigma), g=g, d=d, delta=delta, nu=None
    )


@dataclass(frozen=True)
class SigmaPosterior:
    """``σ(s) = √(max((r·s)²·g + d, 0)) + Δ`` draw by draw (C1, C2), ``s`` a σ̂ in deg.

    ``g = ν'/χ²_ν'``, ``r = c/σ̂``, ``d`` the type B variance increments, ``Δ`` the
    corrections on σ; ``nu`` is ν' when there are no type B draws (closed forms apply). Each
    draw is increasing in ``s``, so ``σ(s) > σ_L`` exactly when
    ``s > s_i = √(max((σ_L − Δ_i)² − d_i, 0)/g_i)/r`` (``s_i = 0`` when ``Δ_i ≥ σ_L``): the
    risk as a function of the measured value is the empirical distribution of the ``s_i``.
    """

    sigma: float
    ratio: float
    g: np.ndarray
    d: np.ndarray
    delta: np.ndarray
    nu: float | None = None

    def draws(self, s: float | None = None) -> np.ndarray:
        """The true σ's draws had σ̂ been `s` (default the measured σ̂), deg."""
        s = self.sigma if s is None else float(s)
        return np.sqrt(np.clip((self.ratio * s) ** 2 * self.g + self.d, 0.0, None)) + self.delta

    def thresholds(self, sigma_limit: float) -> np.ndarray:
        """``s_i``: the σ̂ above which draw i exceeds `sigma_limit`, deg."""
        head = sigma_limit - self.delta
        s = np.sqrt(np.clip(head * head - self.d, 0.0, None) / self.g) / self.ratio
        return np.where(head > 0, s, 0.0)


def sigma_limits(
    post: SigmaPosterior, sigma_limit: float, alpha: float = ALPHA
) -> tuple[float, float, float]:
    """``P(σ > σ_L)`` at σ̂, and the σ̂ where it reaches α (acceptance) and 1 − α (rejection).

    Parameters
    ----------
    post : SigmaPosterior
        From :func:`sigma_posterior`.
    sigma_limit : float
        ``σ_L``, deg (the limit on ``k·σ`` divided by ``k``).
    alpha : float
        The specific risk at the acceptance limit (default :data:`ALPHA`; a sequential look
        uses its nominal level, :mod:`analysis.sequential`).

    Returns
    -------
    (float, float, float)
        ``P(σ > σ_L | σ̂)``, and the acceptance and rejection limits on σ̂, deg.

    Without type B rows (C1, C1') by quadrature: ``P = Σ_j w_j F_{χ²_ν_j}(ν_j·(r·σ̂)²/σ_L²)``
    (for a known ν this is the chi-square rule of JCGM 106 §9.5, whose acceptance limit is
    ``σ_L·√(χ²_{α,ν}/ν)``).
    """
    if post.nu is not None:
        r = post.ratio
        p = _mixture_sf(post.nu, r * post.sigma, sigma_limit)
        acc = _solve_s(lambda v: _mixture_sf(post.nu, r * v, sigma_limit) - alpha, sigma_limit)
        rej = _solve_s(
            lambda v: _mixture_sf(post.nu, r * v, sigma_limit) - (1.0 - alpha), sigma_limit
        )
        return p, acc, rej
    th = post.thresholds(sigma_limit)
    p = float(np.count_nonzero(th < post.sigma)) / th.size
    acc, rej = np.quantile(th, [alpha, 1.0 - alpha])
    return p, float(acc), float(rej)


def _nu_nodes(nu: float) -> np.ndarray:
    return np.maximum(nu * np.exp(math.sqrt(NU_REL_VAR / nu) * _GH_X), 0.5)


def _mixture_sf(nu: float, c: float, x: float) -> float:
    """``P(σ > x)`` for ``σ = c·√(ν'/χ²_ν')`` averaged over ν' (C1')."""
    if not x > 0:
        return 1.0
    nus = _nu_nodes(nu)
    return float(np.sum(_GH_W * scipy.special.chdtr(nus, nus * (c / x) ** 2)))


def _solve_s(f, scale: float) -> float:
    """The root in (0, ∞) of an increasing `f` (0 when ``f(0⁺) > 0``)."""
    lo, hi = 1e-9 * scale, scale
    if f(lo) > 0:
        return 0.0
    while f(hi) < 0:
        hi *= 2.0
    return float(scipy.optimize.brentq(f, lo, hi, xtol=1e-12 * scale, rtol=1e-12))


# --------------------------------------------------------------------------------------------
# the mean (C3)


def mean_posterior_exceeds(mean: float, u: float, dof: float | None, limit: float) -> float:
    """``P(|μ| > L)`` for ``μ ~ mean + u·t_ν`` (C3; normal for ν None or ∞).

    ``= F((mean − L)/u) + F((−L − mean)/u)``, ``F`` the t (or normal) distribution function.
    """
    a, b = (mean - limit) / u, (-limit - mean) / u
    if dof is None or not math.isfinite(dof) or dof > 1e7:
        return float(scipy.special.ndtr(a) + scipy.special.ndtr(b))
    nu = max(float(dof), 0.5)
    return float(scipy.special.stdtr(nu, a) + scipy.special.stdtr(nu, b))


def mean_limits(
    mean: float, u: float, dof: float | None, limit: float, alpha: float = ALPHA
) -> tuple[float, float, float]:
    """``P(|μ| > L_μ)`` (C3) and the acceptance and rejection limits on ``|μ̂|`` at `alpha`, deg."""
    p = mean_posterior_exceeds(mean, u, dof, limit)

    def solve(target):
        f = lambda m: mean_posterior_exceeds(m, u, dof, limit) - target  # noqa: E731
        if f(0.0) > 0:
            return 0.0
        hi = limit
        while f(hi) < 0:
            hi *= 2.0
        return float(scipy.optimize.brentq(f, 0.0, hi, xtol=1e-12 * max(limit, 1e-12)))

    return p, solve(alpha), solve(1.0 - alpha)


# --------------------------------------------------------------------------------------------
# rules


def _verdict(rule, quantity, limit, p, alpha=ALPHA) -> str:
    if rule == "simple" or p is None:
        return "pass" if quantity <= limit else "fail"
    if p <= alpha:
        return "pass"
    if rule == "guarded":
        return "fail"
    if quantity <= limit:
        return "conditional pass"
    return "conditional fail" if p < 1.0 - alpha else "fail"


def _criterion(
    name, rule, k, value, limit, p, acc, rej, interval, dof, basis, alpha=ALPHA
) -> Criterion:
    q = k * value
    verdict = _verdict(rule, q, limit, p, alpha)
    if rule == "simple" or p is None:
        acc_q, rej_q = limit, limit
    else:
        acc_q = k * acc
        rej_q = k * rej if rule == "non_binary" else limit
    accepted = verdict in ("pass", "conditional pass")
    return Criterion(
        name=name,
        rule=rule,
        k=float(k),
        value=float(value),
        quantity=float(q),
        limit=float(limit),
        acceptance_limit=float(acc_q),
        rejection_limit=float(rej_q),
        interval=(float(interval[0]), float(interval[1])),
        verdict=verdict,
        p_exceeds=p,
        risk_false_accept=p if (accepted and p is not None) else None,
        risk_false_reject=(1.0 - p) if (not accepted and p is not None) else None,
        dof=None if dof is None or not math.isfinite(dof) else float(dof),
        basis=basis,
    )


def sigma_criterion(
    *,
    rule: str,
    k: float,
    sigma: float,
    dof: float,
    limit: float,
    ci: tuple[float, float] | None = None,
    budget=None,
    name: str = "sigma",
    alpha: float = ALPHA,
) -> Criterion:
    """Decide ``k·σ ≤ L`` (C1, C2, C4): see :func:`decide_values` for the parameters."""
    _check_rule(rule, k, limit)
    post = sigma_posterior(sigma=sigma, dof=dof, ci=ci, budget=budget)
    p, acc, rej = sigma_limits(post, limit / k, alpha)
    if post.nu is not None:
        c = post.ratio * sigma
        lo, hi = (
            _solve_s(lambda x, q=q: q - _mixture_sf(post.nu, c, x), sigma) for q in (0.975, 0.025)
        )
    else:
        lo, hi = np.quantile(post.draws(), [0.025, 0.975])
    basis = "chi-square+budget" if _rows(budget) else "chi-square"
    return _criterion(name, rule, k, sigma, limit, p, acc, rej, (lo, hi), dof, basis, alpha)


def mean_criterion(
    *,
    rule: str,
    mean: float,
    limit: float,
    u: float | None = None,
    dof: float | None = None,
    alpha: float = ALPHA,
) -> Criterion:
    """Decide ``|μ| ≤ L_μ`` (C3, C4); simple acceptance (basis ``"none"``) without `u`."""
    if mean is None or not math.isfinite(mean):
        raise AnalysisError("a |mean| limit needs the mean error")
    _check_rule(rule, 1.0, limit)
    if u is None or not (math.isfinite(u) and u > 0):
        return _criterion(
            "mean", rule, 1.0, abs(mean), limit, None, 0, 0, (mean, mean), None, "none"
        )
    p, acc, rej = mean_limits(float(mean), float(u), dof, float(limit), alpha)
    tq = (
        _Z
        if dof is None or not math.isfinite(dof)
        else float(scipy.stats.t.ppf(0.975, max(float(dof), 0.5)))
    )
    iv = (mean - tq * u, mean + tq * u)
    return _criterion(
        "mean", rule, 1.0, abs(mean), limit, p, acc, rej, iv, dof, "long-run variance", alpha
    )


def _check_rule(rule, k, limit) -> None:
    if rule not in RULES:
        raise AnalysisError(f"unknown decision rule {rule!r} (expected one of {', '.join(RULES)})")
    for key, v in (("k", k), ("limit", limit)):
        if not (v is not None and math.isfinite(v) and v > 0):
            raise AnalysisError(f"{key} must be a positive number, got {v!r}")


def decide_values(
    *,
    rule: str,
    k: float,
    sigma: float,
    dof: float,
    sigma_limit: float,
    sigma_ci: tuple[float, float] | None = None,
    budget=None,
    mean: float | None = None,
    mean_u: float | None = None,
    mean_dof: float | None = None,
    mean_limit: float | None = None,
    band: dict | None = None,
    band_sigma_limit: float | None = None,
    alpha: float = ALPHA,
) -> Decision:
    """:func:`decide` on plain numbers (what a stored result holds).

    Parameters
    ----------
    rule : {"simple", "guarded", "non_binary"}
    k : float
        The σ limits apply to ``k·σ`` (> 0).
    sigma, dof : float
        σ̂ (deg) and ν of σ̂².
    sigma_limit : float
        ``L`` on ``k·σ``, deg.
    sigma_ci : (float, float), optional
        The evaluation's 95 % interval of σ (C1).
    budget : UncertaintyBudget or dict, optional
        Its type B rows (C2).
    mean, mean_u, mean_dof, mean_limit : float, optional
        μ̂, its standard uncertainty (deg) and ν (C3), and ``L_μ`` on ``|μ|``. Without
        `mean_u` the mean is decided by simple acceptance (basis ``"none"``).
    band, band_sigma_limit : dict, float, optional
        σ in a band (``sigma_deg``, ``ci95_deg``, ``dof``) and ``L`` on ``k·σ_band``: (C1).
    alpha : float
        The specific risk each criterion accepts (default :data:`ALPHA`, ILAC-G8 §4.2.2; the
        last look of a sequential design uses the level its spending left,
        :mod:`analysis.sequential`).

    Returns
    -------
    Decision
    """
    criteria = [
        sigma_criterion(
            rule=rule,
            k=k,
            sigma=sigma,
            dof=dof,
            limit=sigma_limit,
            ci=sigma_ci,
            budget=budget,
            alpha=alpha,
        )
    ]
    if band_sigma_limit is not None:
        if band is None:
            raise AnalysisError("a band σ limit needs the evaluation's σ in that band")
        criteria.append(
            sigma_criterion(
                name="band_sigma",
                rule=rule,
                k=k,
                sigma=float(band["sigma_deg"]),
                dof=float(band["dof"]),
                limit=band_sigma_limit,
                ci=tuple(band.get("ci95_deg") or ()) or None,
                alpha=alpha,
            )
        )
    if mean_limit is not None:
        criteria.append(
            mean_criterion(
                rule=rule,
                mean=float("nan") if mean is None else float(mean),
                limit=mean_limit,
                u=mean_u,
                dof=mean_dof,
                alpha=alpha,
            )
        )
    verdict = max((c.verdict for c in criteria), key=VERDICTS.index)
    risks = {c.name: c.p_exceeds for c in criteria if c.p_exceeds is not None}
    risk = None
    if verdict in ("pass", "conditional pass") and risks:
        risk = min(1.0, float(sum(risks.values())))
    return Decision(
        rule=rule,
        verdict=verdict,
        criteria=tuple(criteria),
        risk_false_accept=risk,
        risk_by_criterion=risks,
    )


def decide(*, rule, k, evaluation, sigma_limit, mean_limit=None, budget=None) -> Decision:
    """Statement of conformity of an evaluation against a tolerance (ILAC-G8; JCGM 106).

    Parameters
    ----------
    rule : {"simple", "guarded", "non_binary"}
        ILAC-G8:09/2019 §4.2.1, §4.2.2 (α = 2.5 % specific risk), §4.2.3.
    k : float
        The limit applies to ``k·σ``.
    evaluation : Evaluation
        From :func:`analysis.spectral.evaluate`: ``sigma``, ``dof_sigma``, ``sigma_ci95``,
        ``mean``, ``mean_u``, ``mean_dof``.
    sigma_limit : float
        ``L`` on ``k·σ``, deg (``L = 1°`` with ``k = 2``: σ ≤ 0.5°).
    mean_limit : float, optional
        ``L_μ`` on ``|mean|``, deg.
    budget : UncertaintyBudget, optional
        From :func:`analysis.uncertainty.uncertainty_budget`: its type B rows (C2).

    Returns
    -------
    Decision
        ``verdict``, ``criteria`` (each with ``acceptance_limit``, ``p_exceeds``) and
        ``risk_false_accept`` (summed over the criteria).

    Examples
    --------
    >>> import numpy as np
    >>> from analysis.spectral import evaluate
    >>> from analysis.conformity import decide
    >>> rng = np.random.default_rng(2)
    >>> t = np.arange(9000) / 10.0
    >>> x = 5 * np.sin(2 * np.pi * 0.1 * t)
    >>> ev = evaluate(x, x + 0.3 * rng.standard_normal(t.size), 10.0)
    >>> d = decide(rule="guarded", k=2, evaluation=ev, sigma_limit=1.0)
    >>> d.verdict, d.risk_false_accept < 0.001
    ('pass', True)
    """
    ci = tuple(getattr(evaluation, "sigma_ci95", ()) or ()) or None
    band = getattr(evaluation, "band", None)
    return decide_values(
        rule=rule,
        k=k,
        sigma=float(evaluation.sigma),
        dof=float(evaluation.dof_sigma),
        sigma_ci=ci,
        sigma_limit=sigma_limit,
        budget=budget,
        mean=float(evaluation.mean),
        mean_u=_opt(getattr(evaluation, "mean_u", None)),
        mean_dof=_opt(getattr(evaluation, "mean_dof", None)),
        mean_limit=mean_limit,
        band=None if band is None else band.to_dict(),
    )


def _opt(v):
    return None if v is None or not math.isfinite(float(v)) else float(v)


def _clean(v):
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, np.floating):
        return _clean(float(v))
    return v
