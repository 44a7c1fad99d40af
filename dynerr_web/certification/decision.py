"""Decision rules for statements of conformity (ILAC-G8:09/2019), as pure functions.

A tolerance states an upper limit ``L`` (deg) on ``k·σ`` — ``k = 1`` for a limit on σ itself,
``k = 2`` or ``√2`` where a standard states an amplitude (see :mod:`.presets`) — and optionally
on ``|mean|`` and on σ in a frequency band. The analysis gives σ with a 95 % chi-square
interval ``[σ_lo, σ_hi]`` and the degrees of freedom ``ν`` of the variance estimate
(``analysis.spectral.evaluate``: ``σ_lo = σ·√(ν/χ²_{0.975,ν})``, ``σ_hi = σ·√(ν/χ²_{0.025,ν})``).

Computation
    The verdicts, acceptance limits and risks are computed by :mod:`analysis.conformity`
    (pure numpy/scipy; its docstring has the formulas C1–C4): the state of knowledge of σ is
    the chi-square sampling distribution of σ̂ (``σ̂²·ν/σ² ~ χ²_ν``, scaled to reproduce the
    result's stated 95 % interval) combined, when the result carries an uncertainty budget,
    with the budget's type B rows by a fixed-seed Monte Carlo in the variance (the budget's
    own model U1), not a symmetric ``σ̂ ± t·u_c``. The mean, when the result states its
    long-run standard uncertainty, is ``μ ~ μ̂ + u_μ·t_ν``; older results without it decide
    ``|mean|`` by simple acceptance, and the certificate says so.

Expanded uncertainty
    ``U₊ = σ_hi − σ`` and ``U₋ = σ − σ_lo`` of the 95 % interval of the true value; the guard
    band is ``w = L − A`` with ``A`` the acceptance limit.

Rules (ILAC-G8:09/2019 §4.2; quantity ``q = k·σ``, all in deg)
    * simple acceptance (§4.2.1): pass when ``q ≤ L``; shared risk, up to 50 % at the limit;
    * guarded acceptance (§4.2.2): pass when the specific false-accept risk
      ``P(σ > L/k | data) ≤ 2.5 %``, i.e. ``q ≤ A``; otherwise fail;
    * non-binary (§4.2.3, figure 6): pass as guarded; conditional pass when ``q ≤ L`` but the
      risk exceeds 2.5 %; conditional fail when ``q > L`` and ``P(σ ≤ L/k) > 2.5 %``; fail
      otherwise.

False-accept risk
    ``P(true value > limit | data)`` (JCGM 106:2012 §9.5.2, specific risk); summed over the
    criteria for the device. :func:`false_accept_risk` is its closed form for σ alone,
    ``F_{χ²_ν}(ν·σ̂²/σ_L²)`` (Jeffreys prior), :func:`false_accept_risk_normal` the large-ν
    normal approximation.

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

from analysis import conformity
from analysis.errors import AnalysisError
from dynerr_web.testing.benchruns.summary import ResultSummary, thaw

__all__ = [
    "RULES",
    "VERDICTS",
    "Criterion",
    "Decision",
    "combine",
    "decide",
    "decide_frozen",
    "decide_limit",
    "decide_mean",
    "false_accept_risk",
    "false_accept_risk_normal",
    "freeze_budget",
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
        ``"chi-square"`` (the sampling distribution of σ̂), ``"budget"`` (with the GUM
        budget's type B rows), ``"long-run variance"`` (the mean) or ``"none"`` (no
        uncertainty known: the bare comparison).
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


#: The risk model of today's decisions (analysis.conformity): σ̂²·ν'/σ² ~ χ²(ν'), ν' averaged
#: over the estimate of ν, with the budget's type B rows by Monte Carlo; v3 (issue 18): the
#: interval gives back the variance the centring removed (Welch's segments, a slow drift), an
#: unknown reference noise is not credited to the device and ν's relative variance is Madras
#: and Sokal's 20/ν (v2: 10/ν). v2 decisions keep their text.
RISK_MODEL = "chi-square-estimated-dof-v3"
#: Models whose certificates are described with the v2 text (no centring loss, noise credited).
RISK_MODELS_V2 = ("chi-square-estimated-dof-v2",)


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
    risk_model : str
        How the risks were computed (:data:`RISK_MODEL`), stored with the decision so a
        certificate always describes the model that decided it; a decision stored before it
        was recorded has none (the symmetric Student-t budget model and the plain χ²).
    """

    rule: str
    verdict: str
    criteria: tuple[Criterion, ...]
    risk_false_accept: float | None
    risk_model: str = RISK_MODEL

    def to_dict(self) -> dict:
        return {
            "rule": self.rule,
            "verdict": self.verdict,
            "risk_false_accept": self.risk_false_accept,
            "risk_model": self.risk_model,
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
    """Decide ``k·σ ≤ L`` by one of the ILAC-G8 rules (:func:`analysis.conformity.sigma_criterion`).

    Parameters
    ----------
    name : str
        Criterion name (``"sigma"``, ``"band_sigma"``).
    rule : {"simple", "guarded", "non_binary"}
    sigma, ci_low, ci_high : float
        σ and its 95 % interval, deg (the chi-square interval the state of knowledge of σ
        reproduces).
    dof : float or None
        Degrees of freedom of the variance estimate; without it the interval alone fixes ν.
    limit : float
        ``L``, deg (> 0).
    k : float
        The limit applies to ``k·σ`` (> 0).
    budget : dict, optional
        The uncertainty budget of σ (``analysis.uncertainty.UncertaintyBudget.to_dict``): its
        type B rows join the sampling distribution (C2 of :mod:`analysis.conformity`).

    Returns
    -------
    Criterion
    """
    if rule not in RULES:
        raise ValueError(f"unknown decision rule {rule!r} (expected one of {', '.join(RULES)})")
    _finite(limit=limit, k=k)
    if limit <= 0 or k <= 0:
        raise ValueError(f"limit L = {limit:g} ° and k = {k:g} must be positive")
    sigma_uncertainty(sigma, ci_low, ci_high)  # refuses an interval without σ
    nu = dof if dof is not None and math.isfinite(dof) and dof > 0 else None
    if nu is None and ci_low > 0 and ci_high > ci_low:
        nu = 1e6  # the interval alone fixes ν (C1)
    if not (sigma > 0 and nu is not None):  # no uncertainty to decide with: the bare comparison
        return _bare(name, rule, k, sigma, limit, ci_low, ci_high)
    try:
        c = conformity.sigma_criterion(
            name=name,
            rule=rule,
            k=k,
            sigma=sigma,
            dof=nu,
            limit=limit,
            ci=(ci_low, ci_high) if ci_high > ci_low else None,
            budget=budget,
        )
    except AnalysisError as exc:
        raise ValueError(str(exc)) from exc
    return _from_analysis(c, "budget" if budget is not None else "chi-square")


def decide_mean(
    *,
    mean: float,
    limit: float,
    rule: str = "simple",
    u: float | None = None,
    dof: float | None = None,
) -> Criterion:
    """``|mean| ≤ limit``: by `rule` with the mean's standard uncertainty `u` (long-run
    variance, ν = `dof`), by simple acceptance without it (older results)."""
    _finite(mean=mean, limit=limit)
    if limit <= 0:
        raise ValueError(f"|mean| limit = {limit:g} ° must be positive")
    if u is None or not (math.isfinite(u) and u > 0):
        return _bare("mean", "simple", 1.0, abs(mean), limit, None, None)
    try:
        c = conformity.mean_criterion(rule=rule, mean=mean, limit=limit, u=u, dof=dof)
    except AnalysisError as exc:
        raise ValueError(str(exc)) from exc
    return _from_analysis(c, "long-run variance")


def _from_analysis(c, basis: str) -> Criterion:
    """:class:`analysis.conformity.Criterion` → this module's (verdicts with underscores)."""
    lo, hi = c.interval
    if c.name == "mean":  # μ̂ ± t·u: symmetric
        u_plus = u_minus = (hi - lo) / 2.0
    else:
        u_plus, u_minus = max(hi - c.value, 0.0), max(c.value - lo, 0.0)
    return Criterion(
        name=c.name,
        rule=c.rule,
        k=c.k,
        value=c.value,
        quantity=c.quantity,
        limit=c.limit,
        u_plus=float(u_plus),
        u_minus=float(u_minus),
        guard_band=float(max(c.limit - c.acceptance_limit, 0.0)),
        acceptance_limit=c.acceptance_limit,
        rejection_limit=c.rejection_limit,
        verdict=c.verdict.replace(" ", "_"),
        risk_false_accept=c.risk_false_accept,
        risk_false_reject=c.risk_false_reject,
        dof=c.dof,
        uncertainty_basis=basis,
    )


def _bare(name, rule, k, value, limit, lo, hi) -> Criterion:
    q = k * value
    return Criterion(
        name=name,
        rule=rule,
        k=float(k),
        value=float(value),
        quantity=float(q),
        limit=float(limit),
        u_plus=None if hi is None else float(hi - value),
        u_minus=None if lo is None else float(value - lo),
        guard_band=0.0,
        acceptance_limit=float(limit),
        rejection_limit=float(limit),
        verdict="pass" if q <= limit else "fail",
        risk_false_accept=None,
        risk_false_reject=None,
        dof=None,
        uncertainty_basis="none",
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
    mean_u: float | None = None,
    mean_dof: float | None = None,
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
    mean_u, mean_dof : float, optional
        The mean's standard uncertainty (deg) and ν (the result's ``mean_u_deg``,
        ``mean_dof``): the rule applies to ``|mean|`` with them, simple acceptance without.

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
        criteria.append(decide_mean(mean=mean, limit=mean_limit, rule=rule, u=mean_u, dof=mean_dof))
    return combine(rule, criteria)


def _finite(**values) -> None:
    for key, v in values.items():
        if v is None or not math.isfinite(v):
            raise ValueError(f"{key} must be a finite number, got {v!r}")


# ---- the decision a certificate freezes, from a stored result ------------------------------


def freeze_budget(result) -> dict:
    """The uncertainty of σ the certificate states and decides with (frozen with the figures).

    ``{"basis": "budget", "budget": {…}}`` with the result's GUM budget
    (:mod:`analysis.uncertainty`), or ``{"basis": "chi-square", "reason": …, "U_deg": σ_hi − σ}``
    when the result has none (the bench states no reference data, or an older result).
    """
    s = ResultSummary.of(result)
    budget = thaw(s.budget)
    if budget:
        keep = (
            "sigma_deg",
            "rows",
            "u_c_deg",
            "dof_eff",
            "coverage",
            "k",
            "k_t",
            "k_method",
            "U_deg",
            "shift_deg",
            "interval_deg",
            "u_plus_deg",
            "u_minus_deg",
            "u_type_a_deg",
            "reference",
            "findings",
            "sigma_corrected_deg",
            "reference_noise",
        )
        return {"basis": "budget", "budget": {k: budget.get(k) for k in keep if k in budget}}
    reason = thaw(s.budget_reason)
    if isinstance(reason, dict):
        reason = reason.get("text")
    return {
        "basis": "chi-square",
        "reason": reason or "The analysis result carries no uncertainty budget.",
        "U_deg": result.sigma_ci_high_deg - result.sigma_deg,
    }


def decide_frozen(tolerance, result, figures: dict) -> dict:
    """The decision a certificate freezes for ``result`` (an ``AnalysisResult``) against
    ``tolerance``, from the frozen ``figures`` (their ``uncertainty`` and the result's band):
    the one definition the draft, its preview and the dashboard's standing share."""
    s = ResultSummary.of(result)
    unc = figures.get("uncertainty") or {}
    return decide(
        budget=unc.get("budget") if unc.get("basis") == "budget" else None,
        rule=tolerance.decision_rule,
        k=tolerance.sigma_factor,
        sigma=result.sigma_deg,
        ci_low=result.sigma_ci_low_deg,
        ci_high=result.sigma_ci_high_deg,
        dof=s.dof_sigma,
        sigma_limit=tolerance.sigma_limit_deg,
        mean=result.mean_deg,
        mean_limit=tolerance.mean_limit_deg,
        mean_u=s.mean_u_deg,
        mean_dof=s.mean_dof,
        band=figures["result"]["band"] if tolerance.band_sigma_limit_deg is not None else None,
        band_sigma_limit=tolerance.band_sigma_limit_deg,
    ).to_dict()
