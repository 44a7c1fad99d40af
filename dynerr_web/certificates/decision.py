"""Decision rules for statements of conformity (ILAC-G8:09/2019), as pure functions.

A tolerance states an upper limit ``L`` (deg) on ``k·σ`` — ``k = 1`` for a limit on σ itself,
``k = 2`` or ``√2`` where a standard states an amplitude (see :mod:`.presets`) — and optionally
on ``|mean|`` and on σ in a frequency band. The analysis gives σ with a 95 % chi-square
interval ``[σ_lo, σ_hi]`` and the degrees of freedom ``ν`` of the variance estimate
(``analysis.spectral.evaluate``: ``σ_lo = σ·√(ν/χ²_{0.975,ν})``, ``σ_hi = σ·√(ν/χ²_{0.025,ν})``).

Expanded uncertainty
    ``U = σ_hi − σ`` (the upper side of the 95 % interval), and ``U₋ = σ − σ_lo`` for the
    rejection side of the non-binary rule. The interval is asymmetric (a variance estimate is
    skewed), and for an upper limit only an understated σ can lead to a false acceptance, so
    the guard band is the distance from σ to the interval's upper end. It is wider than the
    half-width ``(σ_hi − σ_lo)/2``, so the rule errs on the safe side, and it makes the
    specific false-accept risk at the acceptance limit exactly 2.5 % (see
    :func:`false_accept_risk`).

Rules (ILAC-G8:09/2019 §4.2; quantity ``q = k·σ``, all in deg)
    * simple acceptance (§4.2.1): pass when ``q ≤ L``; shared risk, up to 50 % at the limit;
    * guarded acceptance (§4.2.2) with guard band ``w = k·U``: pass when ``q ≤ L − w``,
      i.e. ``k·σ_hi ≤ L``; otherwise fail;
    * non-binary (§4.2.3, figure 6): pass when ``k·σ_hi ≤ L``; conditional pass when
      ``q ≤ L < k·σ_hi``; conditional fail when ``k·σ_lo ≤ L < q``; fail when ``L < k·σ_lo``.

False-accept risk
    With a Jeffreys prior ``p(σ) ∝ 1/σ`` the posterior of ``ν·σ̂²/σ²`` is ``χ²_ν``, the same
    distribution the analysis's interval is built from, so the probability that the true σ
    exceeds the σ limit ``σ_L = L/k`` given the estimate ``σ̂`` is
    ``P_FA = F_{χ²_ν}(ν·σ̂²/σ_L²)`` (JCGM 106:2012 §9.5, specific risk). At ``σ_hi = σ_L`` it
    is 2.5 %. :func:`false_accept_risk_normal` is the large-ν normal approximation
    ``σ ~ N(σ̂, σ̂/√(2ν))`` used as a cross-check.

With an uncertainty budget
    When the run's result carries an uncertainty budget (:mod:`analysis.uncertainty`: the
    sampling term plus the bench reference's uncertainty, scale and timing errors and the
    device's resolution, GUM / EA-4/02), the interval ``[σ_lo, σ_hi]`` above is the budget's
    coverage interval ``σ̂ + s ± U`` (``U = k·u_c``, k from Student's t with ``ν_eff``, or from
    the convolved distributions), so ``U₊ = σ_hi − σ̂`` is the budget's ``U`` moved by the
    budget's mean shift ``s``; and the false-accept risk is ``P(σ > σ_L)`` with
    ``σ ~ σ̂ + s + u_c·t_{ν_eff}`` (:func:`false_accept_risk_budget`, JCGM 106 §9.5 with the
    GUM's t-distribution for the measurand, JCGM 100 G.6.2). Without a budget the chi-square
    interval of the sampling term alone is used, and the certificate says so.

The mean has no uncertainty in the analysis output, so ``|mean| ≤ limit`` is always decided by
simple acceptance, and the certificate says so.

References
----------
.. [1] ILAC-G8:09/2019, "Guidelines on Decision Rules and Statements of Conformity",
   §4.2.1–4.2.3 and figure 6.
.. [2] JCGM 106:2012, "Evaluation of measurement data — The role of measurement uncertainty in
   conformity assessment", §7 (guard bands), §9 (specific risk).
.. [3] J. S. Bendat, A. G. Piersol, "Random Data", 4th ed., 2010, Sect. 8.2 (chi-square
   distribution of a mean-square estimate).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import scipy.stats

__all__ = [
    "RULES",
    "VERDICTS",
    "Criterion",
    "Decision",
    "combine",
    "decide",
    "decide_limit",
    "decide_mean",
    "false_accept_risk",
    "false_accept_risk_budget",
    "false_accept_risk_normal",
    "sigma_uncertainty",
]

RULES = ("simple", "guarded", "non_binary")
#: From best to worst; the overall verdict is the worst of the criteria.
VERDICTS = ("pass", "conditional_pass", "conditional_fail", "fail")


@dataclass(frozen=True)
class Criterion:
    """One comparison of a measured quantity with its limit.

    Attributes
    ----------
    name : str
        ``"sigma"``, ``"band_sigma"`` or ``"mean"``.
    rule : str
        Rule applied to this criterion (one of :data:`RULES`).
    k : float
        The limit applies to ``k·value``.
    value : float
        Measured σ or |mean|, deg (before multiplying by k).
    quantity : float
        ``k·value``, deg: what is compared with the limit.
    limit : float
        Tolerance limit ``L`` on the quantity, deg.
    u_plus, u_minus : float or None
        ``σ_hi − σ`` and ``σ − σ_lo``, deg (None for the mean).
    guard_band : float
        ``w = k·u_plus`` for the guarded and non-binary rules, 0 for simple acceptance, deg.
    acceptance_limit : float
        ``L − w``, deg.
    rejection_limit : float
        ``L + k·u_minus`` for the non-binary rule (above it: fail), else ``L``, deg.
    verdict : str
        One of :data:`VERDICTS`.
    risk_false_accept : float or None
        ``P(true value > limit | measurement)`` when the verdict accepts (pass or
        conditional pass), else None.
    risk_false_reject : float or None
        ``P(true value ≤ limit | measurement)`` when the verdict rejects, else None.
    dof : float or None
        Degrees of freedom the risk was computed with.
    uncertainty_basis : str
        ``"chi-square"`` (the sampling interval of σ) or ``"budget"`` (the GUM budget's
        interval and ``u_c``, ``ν_eff``).
    """

    name: str
    rule: str
    k: float
    value: float
    quantity: float
    limit: float
    u_plus: float | None
    u_minus: float | None
    guard_band: float
    acceptance_limit: float
    rejection_limit: float
    verdict: str
    risk_false_accept: float | None
    risk_false_reject: float | None
    dof: float | None
    uncertainty_basis: str = "chi-square"

    @property
    def accepted(self) -> bool:
        return self.verdict in ("pass", "conditional_pass")


@dataclass(frozen=True)
class Decision:
    """The statement of conformity: every criterion and the overall verdict.

    Attributes
    ----------
    rule : str
        The tolerance's rule (applied to σ and band σ).
    verdict : str
        Worst verdict of the criteria.
    criteria : tuple of Criterion
    risk_false_accept : float or None
        Upper bound on the probability that the device is accepted although one criterion is
        not met: the sum of the accepted criteria's risks (Bonferroni); None when rejected.
    """

    rule: str
    verdict: str
    criteria: tuple[Criterion, ...]
    risk_false_accept: float | None

    def to_dict(self) -> dict:
        return {
            "rule": self.rule,
            "verdict": self.verdict,
            "risk_false_accept": self.risk_false_accept,
            "criteria": [asdict(c) for c in self.criteria],
        }


def sigma_uncertainty(sigma: float, ci_low: float, ci_high: float) -> tuple[float, float]:
    """Expanded uncertainty of σ from its 95 % interval.

    Parameters
    ----------
    sigma : float
        Estimate σ̂, deg.
    ci_low, ci_high : float
        95 % interval of σ, deg; ``ci_low ≤ σ ≤ ci_high``.

    Returns
    -------
    u_plus, u_minus : float
        ``U = ci_high − σ`` (the guard band of an upper limit) and ``U₋ = σ − ci_low``, deg.
    """
    _finite(sigma=sigma, ci_low=ci_low, ci_high=ci_high)
    if not (0.0 <= ci_low <= sigma <= ci_high):
        raise ValueError(
            f"the 95 % interval [{ci_low:g}, {ci_high:g}] ° must contain σ = {sigma:g} ° "
            "and be non-negative"
        )
    return ci_high - sigma, sigma - ci_low


def false_accept_risk(sigma_hat: float, sigma_limit: float, dof: float) -> float:
    """Probability that the true σ exceeds ``sigma_limit`` given the estimate ``sigma_hat``.

    Parameters
    ----------
    sigma_hat : float
        Estimated σ, deg (> 0).
    sigma_limit : float
        σ limit ``σ_L = L/k``, deg (> 0).
    dof : float
        Degrees of freedom ν of the variance estimate (> 0).

    Returns
    -------
    float
        ``F_{χ²_ν}(ν·σ̂²/σ_L²)``: the specific risk of a false acceptance if the device were
        accepted; ``1 −`` it is the risk of a false rejection.

    Notes
    -----
    With ``p(σ) ∝ 1/σ``, ``ν·σ̂²/σ² ~ χ²_ν`` a posteriori, so
    ``P(σ > σ_L) = P(χ²_ν < ν·σ̂²/σ_L²)`` ([2] §9, [3] Sect. 8.2). For ν = 2 this is
    ``1 − exp(−σ̂²/σ_L²)``.
    """
    _finite(sigma_hat=sigma_hat, sigma_limit=sigma_limit, dof=dof)
    if sigma_hat <= 0 or sigma_limit <= 0 or dof <= 0:
        raise ValueError(
            f"σ̂ = {sigma_hat:g} °, σ limit = {sigma_limit:g} ° and ν = {dof:g} must be positive"
        )
    return float(scipy.stats.chi2.cdf(dof * sigma_hat**2 / sigma_limit**2, dof))


def false_accept_risk_budget(
    centre: float, sigma_limit: float, u_c: float, dof_eff: float | None
) -> float:
    """``P(σ > σ_L)`` for ``σ ~ centre + u_c·t_ν`` (the budget's state of knowledge of σ).

    Parameters
    ----------
    centre : float
        ``σ̂ + s``: the estimate moved by the budget's mean shift, deg.
    sigma_limit : float
        σ limit ``σ_L = L/k``, deg (> 0).
    u_c : float
        Combined standard uncertainty, deg (> 0).
    dof_eff : float or None
        Welch–Satterthwaite ν_eff; None or ∞ gives the normal distribution.

    Returns
    -------
    float
        ``1 − F_t((σ_L − centre)/u_c; ν_eff)`` (JCGM 106:2012 §9.5; JCGM 100 G.6.2: the
        t-distribution of ``(σ − centre)/u_c``).
    """
    _finite(centre=centre, sigma_limit=sigma_limit, u_c=u_c)
    if sigma_limit <= 0 or u_c <= 0:
        raise ValueError(f"σ limit = {sigma_limit:g} ° and u_c = {u_c:g} ° must be positive")
    z = (sigma_limit - centre) / u_c
    if dof_eff is None or not math.isfinite(dof_eff):
        return float(scipy.stats.norm.sf(z))
    return float(scipy.stats.t.sf(z, dof_eff))


def false_accept_risk_normal(sigma_hat: float, sigma_limit: float, dof: float) -> float:
    """Normal approximation of :func:`false_accept_risk`.

    ``σ`` is taken as normal about ``σ̂`` with standard deviation ``σ̂/√(2ν)`` (the large-ν
    standard deviation of a σ estimate), so ``P(σ > σ_L) = Φ((σ̂ − σ_L)·√(2ν)/σ̂)``.
    """
    _finite(sigma_hat=sigma_hat, sigma_limit=sigma_limit, dof=dof)
    if sigma_hat <= 0 or dof <= 0:
        raise ValueError(f"σ̂ = {sigma_hat:g} ° and ν = {dof:g} must be positive")
    z = (sigma_hat - sigma_limit) * math.sqrt(2.0 * dof) / sigma_hat
    return float(scipy.stats.norm.cdf(z))


def decide_limit(
    *,
    name: str,
    rule: str,
    sigma: float,
    ci_low: float,
    ci_high: float,
    dof: float | None,
    limit: float,
    k: float = 1.0,
    budget: dict | None = None,
) -> Criterion:
    """Decide ``k·σ ≤ L`` by one of the ILAC-G8 rules.

    Parameters
    ----------
    name : str
        Criterion name (``"sigma"``, ``"band_sigma"``).
    rule : {"simple", "guarded", "non_binary"}
    sigma, ci_low, ci_high : float
        σ and its 95 % interval, deg.
    dof : float or None
        Degrees of freedom of the variance estimate; the risks are None without it.
    limit : float
        ``L``, deg (> 0).
    k : float
        The limit applies to ``k·σ`` (> 0).
    budget : dict, optional
        The uncertainty budget of σ (``analysis.uncertainty.UncertaintyBudget.to_dict``):
        its ``interval_deg`` replaces ``[ci_low, ci_high]`` (widened to contain σ) and the
        risks use ``u_c_deg``, ``dof_eff`` and ``shift_deg``.

    Returns
    -------
    Criterion
    """
    basis = "chi-square"
    if budget is not None:
        lo, hi = budget["interval_deg"]
        ci_low, ci_high = min(float(lo), sigma), max(float(hi), sigma)
        basis = "budget"
    if rule not in RULES:
        raise ValueError(f"unknown decision rule {rule!r} (expected one of {', '.join(RULES)})")
    _finite(limit=limit, k=k)
    if limit <= 0 or k <= 0:
        raise ValueError(f"limit L = {limit:g} ° and k = {k:g} must be positive")
    u_plus, u_minus = sigma_uncertainty(sigma, ci_low, ci_high)
    q = k * sigma
    if rule == "simple":
        w = 0.0
        reject_at = limit
        verdict = "pass" if q <= limit else "fail"
    elif rule == "guarded":
        w = k * u_plus
        reject_at = limit
        verdict = "pass" if k * ci_high <= limit else "fail"
    else:
        w = k * u_plus
        reject_at = limit + k * u_minus
        if k * ci_high <= limit:
            verdict = "pass"
        elif q <= limit:
            verdict = "conditional_pass"
        elif k * ci_low <= limit:
            verdict = "conditional_fail"
        else:
            verdict = "fail"
    risk_fa = risk_fr = None
    p_exceeds = None
    if budget is not None:
        dof = budget.get("dof_eff")
        p_exceeds = false_accept_risk_budget(
            sigma + float(budget.get("shift_deg") or 0.0), limit / k, float(budget["u_c_deg"]), dof
        )
    elif dof is not None and math.isfinite(dof) and dof > 0 and sigma > 0:
        p_exceeds = false_accept_risk(sigma, limit / k, dof)
    if p_exceeds is not None:
        if verdict in ("pass", "conditional_pass"):
            risk_fa = p_exceeds
        else:
            risk_fr = 1.0 - p_exceeds
    return Criterion(
        name=name,
        rule=rule,
        k=float(k),
        value=float(sigma),
        quantity=float(q),
        limit=float(limit),
        u_plus=float(u_plus),
        u_minus=float(u_minus),
        guard_band=float(w),
        acceptance_limit=float(limit - w),
        rejection_limit=float(reject_at),
        verdict=verdict,
        risk_false_accept=risk_fa,
        risk_false_reject=risk_fr,
        dof=None if dof is None else float(dof),
        uncertainty_basis=basis,
    )


def decide_mean(*, mean: float, limit: float) -> Criterion:
    """``|mean| ≤ limit`` by simple acceptance (the analysis gives no uncertainty of the mean)."""
    _finite(mean=mean, limit=limit)
    if limit <= 0:
        raise ValueError(f"|mean| limit = {limit:g} ° must be positive")
    value = abs(mean)
    return Criterion(
        name="mean",
        rule="simple",
        k=1.0,
        value=float(value),
        quantity=float(value),
        limit=float(limit),
        u_plus=None,
        u_minus=None,
        guard_band=0.0,
        acceptance_limit=float(limit),
        rejection_limit=float(limit),
        verdict="pass" if value <= limit else "fail",
        risk_false_accept=None,
        risk_false_reject=None,
        dof=None,
    )


def combine(rule: str, criteria) -> Decision:
    """Overall verdict: the worst criterion; risk bound: the sum of the accepted ones' risks."""
    criteria = tuple(criteria)
    if not criteria:
        raise ValueError("a decision needs at least one criterion")
    verdict = max((c.verdict for c in criteria), key=VERDICTS.index)
    risk = None
    if verdict in ("pass", "conditional_pass"):
        risks = [c.risk_false_accept for c in criteria if c.risk_false_accept is not None]
        risk = min(1.0, sum(risks)) if risks else None
    return Decision(rule=rule, verdict=verdict, criteria=criteria, risk_false_accept=risk)


def decide(
    *,
    rule: str,
    k: float,
    sigma: float,
    ci_low: float,
    ci_high: float,
    dof: float | None,
    sigma_limit: float,
    mean: float | None = None,
    mean_limit: float | None = None,
    band: dict | None = None,
    band_sigma_limit: float | None = None,
    budget: dict | None = None,
) -> Decision:
    """Statement of conformity for one result against one tolerance.

    Parameters
    ----------
    rule : {"simple", "guarded", "non_binary"}
        Applied to σ and to the band σ.
    k : float
        Both σ limits apply to ``k·σ``.
    sigma, ci_low, ci_high, dof : float
        σ, its 95 % interval (deg) and the degrees of freedom of its variance estimate.
    sigma_limit : float
        ``L`` on ``k·σ``, deg.
    mean, mean_limit : float, optional
        Mean error and the limit on ``|mean|``, deg.
    band : dict, optional
        The band result of the analysis: ``sigma_deg``, ``ci95_deg`` [lo, hi], ``dof``.
    band_sigma_limit : float, optional
        ``L`` on ``k·σ_band``, deg.
    budget : dict, optional
        The uncertainty budget of σ (:func:`decide_limit`); it applies to σ only, the band σ
        keeps its chi-square interval.

    Returns
    -------
    Decision
    """
    criteria = [
        decide_limit(
            name="sigma",
            rule=rule,
            sigma=sigma,
            ci_low=ci_low,
            ci_high=ci_high,
            dof=dof,
            limit=sigma_limit,
            k=k,
            budget=budget,
        )
    ]
    if band_sigma_limit is not None:
        if band is None:
            raise ValueError("a band σ limit needs the analysis's σ in that band")
        lo, hi = band["ci95_deg"]
        criteria.append(
            decide_limit(
                name="band_sigma",
                rule=rule,
                sigma=band["sigma_deg"],
                ci_low=lo,
                ci_high=hi,
                dof=band.get("dof"),
                limit=band_sigma_limit,
                k=k,
            )
        )
    if mean_limit is not None:
        if mean is None:
            raise ValueError("a |mean| limit needs the mean error")
        criteria.append(decide_mean(mean=mean, limit=mean_limit))
    return combine(rule, criteria)


def _finite(**values) -> None:
    for key, v in values.items():
        if v is None or not math.isfinite(v):
            raise ValueError(f"{key} must be a finite number, got {v!r}")
