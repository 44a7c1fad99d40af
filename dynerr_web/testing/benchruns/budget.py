"""The uncertainty budget of a run's σ, from the bench's and the device model's reference data.

Kept apart from :mod:`.services` so the worker's call site is one line. The budget is
:func:`analysis.uncertainty.uncertainty_budget` on the run's evaluation, with the motion's
moments from the aligned pair and the figures of :meth:`Bench.reference_data
<dynerr_web.lab.benches.models.Bench.reference_data>` and ``DeviceModel.resolution_deg``.
"""

from __future__ import annotations

import math

from analysis.errors import AnalysisError
from analysis.uncertainty import motion_statistics, uncertainty_budget
from dynerr_web.core.findings import (
    budget_findings,
    budget_row_label,
    distribution_label,
    finding_texts,
)
from dynerr_web.lab.standards.selectors import bench_reference_calibration

from .summary import ResultSummary, thaw

__all__ = ["budget_context", "row_uncertainty", "run_budget"]

_SQRT12 = math.sqrt(12.0)


def row_uncertainty(row: dict) -> dict:
    """How a budget row's input uncertainty is printed (run page and certificate PDF alike).

    ``analysis.uncertainty`` states two inputs as *variances* (unit ``deg²``: the reference's
    random error, a variance in ``[0, u_ref²]``, and the device's quantisation, in
    ``[0, q²/12]``, both one-sided rectangular, so ``u(v) = a²/√12`` with ``a`` the angle's
    standard uncertainty). They are printed as the standard uncertainty of the angle, in deg
    (``a = √(u(v)·√12)``: ``u_ref`` and ``q/√12``), with the variance's own uncertainty beside
    it (what ``cᵢ`` multiplies). Every other input keeps its unit (°, 1, s).

    Returns
    -------
    dict
        ``u`` (float), ``unit`` (``"deg"``, ``"1"`` or ``"s"``) and ``u_variance_deg2``
        (float for a variance input, else None).
    """
    u_x, unit = float(row.get("u_x") or 0.0), row.get("unit", "")
    if unit == "deg²":
        return {"u": math.sqrt(max(u_x, 0.0) * _SQRT12), "unit": "deg", "u_variance_deg2": u_x}
    return {"u": u_x, "unit": unit, "u_variance_deg2": None}


def run_budget(
    *, bench, device_model, pair, evaluation, on=None
) -> tuple[dict | None, dict | None]:
    """``(budget.to_dict(), None)``, or ``(None, reason)`` when it cannot be computed.

    Parameters
    ----------
    bench : Bench
    device_model : DeviceModel
    pair : analysis.prepare.Pair
        The aligned logs the evaluation was made from.
    evaluation : analysis.spectral.Evaluation
    on : datetime.date, optional
        The test date: the reference's uncertainty then comes from its calibration
        certificate valid on that day, when one states it (``Bench.reference_data``).

    Returns
    -------
    tuple
        The budget's JSON (``analysis.uncertainty.UncertaintyBudget.to_dict``) and None, or
        None and why there is none, as a finding ``{"code", "text", ...}`` (codes
        ``budget_no_reference_data``, ``budget_failed``; stored beside it as ``budget_reason``).
    """
    cal = bench_reference_calibration(bench, on) if on is not None else None
    ref = bench.reference_data(resolution_deg=device_model.resolution_deg, calibration=cal)
    if ref is None:
        return None, {
            "code": "budget_no_reference_data",
            "text": (
                f"Bench {bench.code} does not state its reference's uncertainty, scale error "
                f"and synchronisation uncertainty: no uncertainty budget; the expanded "
                f"uncertainty is the sampling term alone."
            ),
            "bench": bench.code,
        }
    try:
        motion = motion_statistics(pair.x, pair.y, pair.fs, heading=bool(pair.heading))
        budget = uncertainty_budget(evaluation, reference=ref, motion=motion)
    except AnalysisError as err:
        return None, {
            "code": "budget_failed",
            "text": f"No uncertainty budget: {err}",
            "message": str(err),
        }
    return budget.to_dict(), None


def budget_context(summary: ResultSummary) -> dict:
    """Template context of a result's budget: ``budget`` (rows with their labels in the page's
    language), ``budget_findings`` and ``budget_reason``."""
    budget = thaw(summary.budget)
    if not budget:
        reason = thaw(summary.budget_reason)
        texts = finding_texts((), [reason]) if isinstance(reason, dict) else []
        return {"budget": None, "budget_findings": [], "budget_reason": texts[0] if texts else None}
    rows = [
        {
            **r,
            "label": budget_row_label(r.get("key", "")),
            "distribution_label": distribution_label(r.get("distribution", "")),
            **row_uncertainty(r),
        }
        for r in budget.get("rows") or []
    ]
    return {
        "budget": {
            **budget,
            "rows": rows,
            "has_variance_inputs": any(r["u_variance_deg2"] is not None for r in rows),
        },
        "budget_findings": budget_findings(budget),
        "budget_reason": None,
    }
