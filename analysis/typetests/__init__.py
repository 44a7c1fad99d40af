"""Type tests of heading and attitude devices beyond the dynamic error (issue 23).

One pure function per test, each returning a small frozen dataclass with the measured
quantities, the limit applied (from a preset of :mod:`analysis.typetests.presets`, which
names the clause and edition and marks drafts), its expanded uncertainty and a verdict by the
ILAC-G8 rules of :mod:`analysis.conformity`:

* :func:`follow_up`, :func:`course_change` (:mod:`.followup`);
* :func:`settling`, :func:`settle_point_repeatability` (:mod:`.settling`);
* :func:`static_error`, :func:`deviation_fit` (:mod:`.static`);
* :func:`band_peak_amplitude` (:mod:`.dynamic`);
* :func:`output_check`, :func:`read_output_log` (:mod:`.output`);
* :func:`swirl`, :func:`card_settling`, :func:`friction_error`,
  :func:`friction_from_releases` (:mod:`.magnetic`);
* :func:`speed_error_deg`, :func:`speed_correction` (:mod:`.speed`).

Refusals are :class:`TypeTestError` with a ``code``.
"""

from analysis.typetests._common import Check, TypeTestError
from analysis.typetests.dynamic import BandPeakResult, band_peak_amplitude
from analysis.typetests.followup import (
    CourseChangeResult,
    FollowUpResult,
    course_change,
    follow_up,
)
from analysis.typetests.magnetic import (
    CardSettlingResult,
    FrictionResult,
    SwirlResult,
    card_settling,
    friction_error,
    friction_from_releases,
    swirl,
)
from analysis.typetests.output import OutputLog, OutputResult, output_check, read_output_log
from analysis.typetests.settling import (
    RepeatabilityResult,
    SettlingResult,
    settle_point_repeatability,
    settling,
)
from analysis.typetests.speed import SpeedCorrectionResult, speed_correction, speed_error_deg
from analysis.typetests.static import DeviationFit, StaticResult, deviation_fit, static_error

__all__ = [
    "BandPeakResult",
    "CardSettlingResult",
    "Check",
    "CourseChangeResult",
    "DeviationFit",
    "FollowUpResult",
    "FrictionResult",
    "OutputLog",
    "OutputResult",
    "RepeatabilityResult",
    "SettlingResult",
    "SpeedCorrectionResult",
    "StaticResult",
    "SwirlResult",
    "TypeTestError",
    "band_peak_amplitude",
    "card_settling",
    "course_change",
    "deviation_fit",
    "follow_up",
    "friction_error",
    "friction_from_releases",
    "output_check",
    "read_output_log",
    "settle_point_repeatability",
    "settling",
    "speed_correction",
    "speed_error_deg",
    "static_error",
    "swirl",
]
