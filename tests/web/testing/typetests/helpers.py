"""A gyro-compass and a magnetic compass with their plans, and their simulated records."""

from __future__ import annotations

from pathlib import Path

from django.core.files.uploadedfile import SimpleUploadedFile

from analysis.simulate_typetests import write_type_test
from dynerr_web.registry.models import DeviceType
from dynerr_web.testing.typetests import services
from tests.web import factories as F

GYRO_PARAMS = {
    "settling": {"latitude_deg": 55.0, "true_heading_deg": 90.0},
    "output": {"power_cut_s": 300.0},
    "speed_error": {"speed_kn": 20.0, "course_deg": 0.0, "latitude_deg": 55.0},
}
COMPASS_PARAMS = {
    "swirl": {"field_ut": 18.0},
    "card_settling": {"limit_s": 60.0},
    "friction": {"field_ut": 18.0},
}
GYRO_FILES = {
    "follow_up": ["ramps.csv"],
    "course_change": ["course_change.csv"],
    "settling": ["settling.csv"],
    "static": ["static.csv"],
    "output": ["output.log"],
    "speed_error": ["speed.csv"],
}
COMPASS_FILES = {
    "follow_up": ["ramps.csv"],
    "static": ["static.csv"],
    "swirl": ["swirl.csv"],
    "card_settling": ["card_left.csv", "card_right.csv"],
    "friction": ["friction_left.csv", "friction_right.csv"],
}


def planned_device(kind: str, user):
    """A device of a new model of `kind` ("gyro"/"compass") with the default plan, its
    parameters set as the simulated records need, and its record opened."""
    dt_kind = DeviceType.Kind.GYROCOMPASS if kind == "gyro" else DeviceType.Kind.MAGNETIC_COMPASS
    device = F.make_device(kind=dt_kind)
    items = services.default_plan_items(dt_kind)
    extra = GYRO_PARAMS if kind == "gyro" else COMPASS_PARAMS
    for item in items:
        item["params"] = {**item.get("params", {}), **extra.get(item["test"], {})}
    plan = services.type_test_plan_create(
        device_model=device.device_model, name=f"{kind} type test", items=items, user=user
    )
    record = services.type_test_record_open(device=device, user=user)
    return device, plan, record


def record_files(kind: str, folder: Path) -> dict[str, list[Path]]:
    """``{test: [paths]}`` of the simulated type test written into `folder`."""
    write_type_test(kind, folder, seed=1)
    names = GYRO_FILES if kind == "gyro" else COMPASS_FILES
    return {t: [folder / n for n in ns] for t, ns in names.items()}


def uploads(paths: list[Path]) -> list[SimpleUploadedFile]:
    return [SimpleUploadedFile(p.name, p.read_bytes(), content_type="text/csv") for p in paths]
