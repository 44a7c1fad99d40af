"""The testing context's models (Django finds an app's models here)."""

from .benchruns.live.models import LiveChunk, LiveRun
from .benchruns.models import (
    AnalysisResult,
    BenchRun,
    BenchRunRawFile,
    DeterministicSeries,
    HarmonicRun,
    Method,
    RunReference,
    SharedLogJustification,
)
from .seatrials.models import SeaTrialRawFile, SeaTrialReference
from .typetests.models import (
    TypeTestPlan,
    TypeTestPlanItem,
    TypeTestRawFile,
    TypeTestRecord,
    TypeTestResult,
)

__all__ = [
    "AnalysisResult",
    "BenchRun",
    "BenchRunRawFile",
    "DeterministicSeries",
    "HarmonicRun",
    "LiveChunk",
    "LiveRun",
    "Method",
    "RunReference",
    "SeaTrialRawFile",
    "SeaTrialReference",
    "SharedLogJustification",
    "TypeTestPlan",
    "TypeTestPlanItem",
    "TypeTestRawFile",
    "TypeTestRecord",
    "TypeTestResult",
]
