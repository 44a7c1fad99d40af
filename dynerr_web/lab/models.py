"""The lab's models (Django finds an app's models here)."""

from .benches.models import Axis, Bench, ReferenceCalibration
from .seastates.models import BenchProgram, SeaStateProfile
from .standards.models import ReferenceStandard, ReminderSent, StandardCalibration

__all__ = [
    "Axis",
    "Bench",
    "BenchProgram",
    "ReferenceCalibration",
    "ReferenceStandard",
    "ReminderSent",
    "SeaStateProfile",
    "StandardCalibration",
]
