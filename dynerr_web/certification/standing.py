"""The one definition of "passed": how a run stands against a tolerance.

A run *passes* a tolerance when a certificate of it against that tolerance, prepared now,
would state a conformity the device passes:

1. the decision the draft would freeze (:func:`.selectors.predicted_decision`: the tolerance's
   decision rule, the uncertainty budget when the result has one, the mean and the band σ)
   is ``pass`` or ``conditional_pass`` (:data:`PASSING_VERDICTS`), and
2. no condition of the run itself fails (:func:`.conditions.certification_conditions`):
   the record resolves the band (``record_length``), the motion matched its program, the
   run was within its environmental limits, the bench and the reference standards were in
   calibration, σ has a finite interval, the tolerance was fixed before the run, …

A run failing a condition of its own is *failed* whatever σ is: no certificate could state
its pass. The conditions about the certificate records rather than the run
(:data:`RECORD_CONDITIONS`: another certificate or open draft on the run, the SHA-256 of the
stored evidence recomputed) block a draft but do not change the run's verdict.

An issued certificate's own verdict decides the run it rests on (a revoked one does not).
The statistics (:mod:`dynerr_web.insight.stats.maintenance` stores the verdict of each counting run
with :func:`counts_as_passed`), the device and batch pages, the run page, the prepare page and
the certificate all read the verdict through :func:`standing_verdict` / :func:`counts_as_passed`.
"""

from __future__ import annotations

from collections.abc import Iterable

from .conditions import Condition

__all__ = [
    "FAIL",
    "PASSING_VERDICTS",
    "RECORD_CONDITIONS",
    "counts_as_passed",
    "run_failures",
    "standing_verdict",
]

#: Verdicts of a decision (or a certificate) the device passes with.
PASSING_VERDICTS = ("pass", "conditional_pass")
#: The verdict of a run that fails a condition of its own.
FAIL = "fail"
#: Conditions about the certificate records, not the run: they block a draft but do not
#: make the run fail (checked when a draft is prepared and signed).
RECORD_CONDITIONS = frozenset({"single_certificate", "integrity"})


def run_failures(conditions: Iterable[Condition]) -> tuple[Condition, ...]:
    """The failing conditions of the run itself (those of :data:`RECORD_CONDITIONS` left out)."""
    return tuple(c for c in conditions if not c.ok and c.code not in RECORD_CONDITIONS)


def standing_verdict(decision: dict | None, conditions: Iterable[Condition]) -> str | None:
    """The verdict of a run against one tolerance (see the module notes).

    Parameters
    ----------
    decision : dict or None
        The decision a draft would freeze (``Decision.to_dict()``); None when none can be made
        (no finite interval of σ, the band not analysed).
    conditions : iterable of Condition
        The run's certification conditions against that tolerance.

    Returns
    -------
    str or None
        ``"fail"`` when a condition of the run fails, else the decision's verdict; None when
        no decision can be made and no condition says why.
    """
    if run_failures(conditions):
        return FAIL
    if decision is None:
        return None
    return decision.get("verdict")


def counts_as_passed(verdict: str | None) -> bool:
    """Whether a run (or a certificate) with this verdict counts as passed."""
    return verdict in PASSING_VERDICTS
