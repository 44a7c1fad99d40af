"""Reads for type tests: a record's rows (one per planned test, with its latest result and
status), the plan of a device, the result page's figure labels."""

from __future__ import annotations

from dataclasses import dataclass

from django.utils.translation import gettext as _

from analysis.typetests import presets as tt_presets

from .models import ResultState, TypeTestPlan, TypeTestPlanItem, TypeTestRecord, TypeTestResult

__all__ = [
    "RECORD_VERDICTS",
    "STATUSES",
    "ItemRow",
    "figure_labels",
    "item_sources",
    "plan_of_model",
    "plan_rows",
    "record_of_device",
    "record_rows",
    "record_verdict",
]

#: The status of a planned test in a record.
STATUSES = ("missing", "passed", "failed", "refused")
#: The verdict of a whole record (:func:`record_verdict`).
RECORD_VERDICTS = ("pass", "fail", "refused", "incomplete")


@dataclass(frozen=True)
class ItemRow:
    """One planned test of a record: the item, its clause(s), the latest result, its status
    (``missing``, ``passed``, ``failed`` — any verdict but pass —, ``refused``) and checks."""

    item: TypeTestPlanItem
    sources: tuple[str, ...]
    result: TypeTestResult | None
    status: str
    checks: tuple[dict, ...]
    n_results: int


def item_sources(item: TypeTestPlanItem) -> tuple[str, ...]:
    """The standard, edition and clause of each limit of the item's preset (the lab's own
    clause first when it set one)."""
    try:
        lims = tt_presets.limits(item.test, item.preset)
    except Exception:  # a preset the analysis no longer holds
        return (item.preset,)
    out = list(dict.fromkeys(lim.source() for lim in lims.values()))
    if item.lab_clause:
        out.insert(0, item.lab_clause)
    return tuple(out)


def _status(result: TypeTestResult | None) -> str:
    if result is None:
        return "missing"
    if result.state == ResultState.REFUSED:
        return "refused"
    return "passed" if result.verdict == "pass" else "failed"


def record_rows(record: TypeTestRecord) -> list[ItemRow]:
    """One :class:`ItemRow` per planned test of the record's plan, in the plan's order."""
    return plan_rows(record.plan, record)


def plan_of_model(device_model_id: int) -> TypeTestPlan | None:
    return TypeTestPlan.objects.filter(device_model_id=device_model_id).first()


def plan_rows(plan: TypeTestPlan, record: TypeTestRecord | None) -> list[ItemRow]:
    """One :class:`ItemRow` per item of `plan` with `record`'s latest result (all
    ``missing`` without a record); two queries."""
    items = list(plan.items.all())
    latest: dict[int, TypeTestResult] = {}
    counts: dict[int, int] = {}
    results = record.results.order_by("-created_at", "-pk") if record is not None else []
    for r in results:
        latest.setdefault(r.item_id, r)
        counts[r.item_id] = counts.get(r.item_id, 0) + 1
    rows = []
    for item in items:
        res = latest.get(item.pk)
        rows.append(
            ItemRow(
                item=item,
                sources=item_sources(item),
                result=res,
                status=_status(res),
                checks=tuple(res.checks) if res is not None else (),
                n_results=counts.get(item.pk, 0),
            )
        )
    return rows


def record_verdict(rows: list[ItemRow]) -> str:
    """``complete-pass``, ``fail`` (a test failed), ``refused`` or ``incomplete``."""
    statuses = {r.status for r in rows}
    if "failed" in statuses:
        return "fail"
    if "refused" in statuses:
        return "refused"
    if "missing" in statuses or not rows:
        return "incomplete"
    return "pass"


def record_of_device(device_id: int) -> TypeTestRecord | None:
    return (
        TypeTestRecord.objects.select_related("plan", "device__device_model")
        .filter(device_id=device_id)
        .first()
    )


def figure_labels() -> dict:
    """The translated words of the figures' keys (:data:`.figures.LABEL_KEYS`)."""
    return {
        "turn_rate": _("|turn rate|, °/s"),
        "error": _("error ε = y − x, °"),
        "error_magnitude": _("|ε − b|, ° (b: the static offset)"),
        "time_s": _("time, s"),
        "time_h": _("time from switch-on, h"),
        "heading": _("heading, °"),
        "deviation": _("deviation δ, °"),
        "measured": _("measured"),
        "plateau": _("follow-up error of the plateau ± U"),
        "limit": _("limit"),
        "band": _("band"),
        "readings": _("three readings 30 min apart"),
        "settle_readings": _("settle-point readings"),
        "fit": _("fit A–E"),
        "interval": _("interval between sentences, s"),
        "from_rest": _("card from its rest, °"),
        "from_original": _("card from its original position, °"),
        "no_data": _("No data for this figure."),
    }
