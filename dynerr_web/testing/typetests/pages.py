"""What type tests add to the device page (``devices.device_detail``, through
:mod:`dynerr_web.core.pages`): the plan, the record and how many planned tests are done."""

from __future__ import annotations

from dynerr_web.core import pages

from . import selectors

__all__ = ["device_type_test_context", "register"]


def device_type_test_context(*, device) -> dict:
    """``type_test_plan``, ``type_test_record``, ``type_test_done``, ``type_test_n`` for
    templates/typetests/_device_typetest.html."""
    record = selectors.record_of_device(device.pk)
    plan = record.plan if record else selectors.plan_of_model(device.device_model_id)
    rows = selectors.plan_rows(plan, record) if plan and record else []
    return {
        "type_test_plan": plan,
        "type_test_record": record,
        "type_test_done": sum(r.status != "missing" for r in rows),
        "type_test_n": len(rows) if rows else (plan.items.count() if plan else 0),
    }


def register() -> None:
    pages.register_page_context("devices.device_detail", device_type_test_context)
