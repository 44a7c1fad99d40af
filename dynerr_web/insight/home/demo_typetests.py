"""The demo's type tests (``manage.py demo_data``): one gyro-compass and one magnetic compass,
each with its model's plan and a record holding every planned test, made through the type-test
services from the simulator's complete records
(:func:`analysis.simulate_typetests.write_type_test`), and its signed type-test report issued
by the lead. Idempotent: a device whose record already holds results is left alone."""

from __future__ import annotations

from pathlib import Path

from django.core.files.uploadedfile import SimpleUploadedFile

from analysis.simulate_typetests import COMPASS, GYRO, write_type_test
from dynerr_web.certification.signing import ensure_signing_key
from dynerr_web.certification.typetest_report import typetest_report_issue
from dynerr_web.registry.models import DeviceModel
from dynerr_web.testing.typetests.models import TypeTestPlan
from dynerr_web.testing.typetests.services import (
    default_plan_items,
    type_test_plan_create,
    type_test_record_open,
    type_test_result_upload,
)

__all__ = ["DEMO_TYPE_TESTS", "demo_type_tests"]

#: simulator kind → the plan's parameters per test and the record(s) each test reads.
DEMO_TYPE_TESTS: dict[str, dict] = {
    "gyro": {
        "params": {
            "settling": {
                "latitude_deg": GYRO["latitude_deg"],
                "true_heading_deg": GYRO["true_heading_deg"],
            },
            "output": {"power_cut_s": GYRO["power_cut_s"]},
            "speed_error": {
                "speed_kn": GYRO["speed_kn"],
                "course_deg": GYRO["course_deg"],
                "latitude_deg": GYRO["latitude_deg"],
            },
        },
        "files": {
            "follow_up": ["ramps.csv"],
            "course_change": ["course_change.csv"],
            "settling": ["settling.csv"],
            "static": ["static.csv"],
            "output": ["output.log"],
            "speed_error": ["speed.csv"],
        },
    },
    "compass": {
        "params": {
            "swirl": {"field_ut": COMPASS["field_ut"]},
            "card_settling": {"limit_s": 60.0},
            "friction": {"field_ut": COMPASS["field_ut"]},
        },
        "files": {
            "follow_up": ["ramps.csv"],
            "static": ["static.csv"],
            "swirl": ["swirl.csv"],
            "card_settling": ["card_left.csv", "card_right.csv"],
            "friction": ["friction_left.csv", "friction_right.csv"],
        },
    },
}


def demo_type_tests(*, models: dict[str, DeviceModel], folder: Path, lead, operator) -> int:
    """Plans for `models` ``{"gyro": …, "compass": …}`` (made by `lead`) and the first
    device's complete record (uploaded by `operator`); the number of results added."""
    added = 0
    for kind, model in models.items():
        spec = DEMO_TYPE_TESTS[kind]
        plan = TypeTestPlan.objects.filter(device_model=model).first()
        if plan is None:
            items = default_plan_items(model.device_type.kind)
            for entry in items:
                extra = spec["params"].get(entry["test"], {})
                entry["params"] = {**entry.get("params", {}), **extra}
            plan = type_test_plan_create(
                device_model=model, name=f"Type test of {model}", items=items, user=lead
            )
        device = model.devices.order_by("serial").first()
        if device is None:
            continue
        record = type_test_record_open(device=device, user=operator)
        if record.results.exists():
            continue
        out = folder / f"typetest-{kind}"
        write_type_test(kind, out, seed=1)
        for planned in plan.items.all():
            names = spec["files"].get(planned.test)
            if not names:
                continue
            files = [
                SimpleUploadedFile(n, (out / n).read_bytes(), content_type="text/csv")
                for n in names
            ]
            type_test_result_upload(record=record, item=planned, files=files, user=operator)
            added += 1
        ensure_signing_key()  # the report is signed with the certificates' key
        typetest_report_issue(record=record, user=lead)
    return added
