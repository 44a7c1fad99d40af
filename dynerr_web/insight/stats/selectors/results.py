"""The statistics' result types (frozen dataclasses; the API serializes them)."""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass

from analysis.control import RULE_TEXT
from dynerr_web.certification.models import Certificate
from dynerr_web.insight.stats.filters import StatsFilter
from dynerr_web.registry.models import ControlRules, Device, ProductionBatch
from dynerr_web.testing.benchruns.models import Method

from .common import _rate

# --------------------------------------------------------------------------------------------
# result types


@dataclass(frozen=True)
class GroupStats:
    """Deciding runs of one device model under one profile."""

    device_model_id: int
    device_model: str
    profile_id: int | None
    profile: str
    n: int
    passed: int
    failed: int
    no_tolerance: int
    mean_sigma: float | None
    sd_sigma: float | None
    min_sigma: float | None
    max_sigma: float | None
    sigma_limit: float | None
    mean_limit: float | None
    #: The tolerance's limit L on k·σ, deg, and its factor k (σ limit = L/k); None without one.
    limit_deg: float | None = None
    sigma_factor: float | None = None

    @property
    def key(self) -> tuple[int, int | None]:
        return (self.device_model_id, self.profile_id)

    @property
    def label(self) -> str:
        return f"{self.device_model} · {self.profile}"

    @property
    def pass_rate(self) -> float | None:
        return _rate(self.passed, self.failed)


@dataclass(frozen=True)
class RunCounts:
    """Runs inside the filter by state (all methods)."""

    total: int
    counting: int
    excluded: int
    in_progress: int
    failed_analysis: int


@dataclass(frozen=True)
class Summary:
    """Devices tested, passed, failed and pending, and the groups behind them."""

    devices: int
    tested: int
    passed: int
    failed: int
    no_tolerance: int
    pending: int
    runs: RunCounts
    groups: tuple[GroupStats, ...]

    @property
    def pass_rate(self) -> float | None:
        return _rate(self.passed, self.failed)


@dataclass(frozen=True)
class Capability:
    """One-sided Cpk of a group against its σ limit, with Bissell's interval ([2])."""

    device_model_id: int
    device_model: str
    profile_id: int | None
    profile: str
    n: int
    mean_sigma: float | None
    sd_sigma: float | None
    sigma_limit: float | None
    cpk: float | None
    cpk_low: float | None
    cpk_high: float | None
    confidence: float

    @property
    def label(self) -> str:
        return f"{self.device_model} · {self.profile}"


@dataclass(frozen=True)
class Histogram:
    """Counts of device σ in bins ``[edges[i], edges[i+1])`` of one group, by verdict."""

    group: GroupStats | None
    width: float | None
    edges: tuple[float, ...]
    counts: tuple[int, ...]
    passed: tuple[int, ...]
    failed: tuple[int, ...]

    @property
    def n(self) -> int:
        return sum(self.counts)


@dataclass(frozen=True)
class ControlPoint:
    seq: int
    run_id: int
    device_id: int
    serial: str
    batch: str
    tested_at: dt.datetime
    sigma: float
    moving_range: float | None
    beyond_x: bool
    beyond_mr: bool
    #: Codes of the run rules this point is part of a signal of (``"WE2"``, ``"N3"``…).
    rules: tuple[str, ...] = ()


@dataclass(frozen=True)
class ControlSignal:
    """One run-rule signal on the drawn points (:func:`analysis.control.run_rules`)."""

    rule: str
    first_seq: int
    last_seq: int
    seqs: tuple[int, ...]
    run_ids: tuple[int, ...]

    @property
    def text(self) -> str:
        return RULE_TEXT[self.rule]


@dataclass(frozen=True)
class ControlChart:
    """Individuals and moving-range chart of device σ in test order ([1] §6.4).

    ``rule_set`` is the focus model's ``control_rules``; the warning limits are
    ``X̄ ± 2σ̂`` with ``σ̂ = MR̄ / d2`` (d2 = 1.128), and ``signals`` the run rules that fire
    on the drawn points (the last ``points``; the limits use every point).
    """

    group: GroupStats | None
    n: int
    xbar: float | None
    mr_bar: float | None
    ucl_x: float | None
    lcl_x: float | None
    ucl_mr: float | None
    beyond_x: int
    beyond_mr: int
    points: tuple[ControlPoint, ...]
    rule_set: str = "none"
    sigma: float | None = None
    ucl_warning: float | None = None
    lcl_warning: float | None = None
    signals: tuple[ControlSignal, ...] = ()

    @property
    def rule_set_label(self) -> str:
        """The run-rule set by its label in the active language (``western_electric`` →
        "Western Electric rules 1–4")."""
        try:
            return str(ControlRules(self.rule_set).label)
        except ValueError:
            return self.rule_set


@dataclass(frozen=True)
class BatchBox:
    """Quartiles of device σ in one batch (linear interpolation; Tukey 1.5·IQR whiskers)."""

    batch_id: int
    batch: str
    n: int
    minimum: float
    q1: float
    median: float
    q3: float
    maximum: float
    lower_whisker: float
    upper_whisker: float
    mean: float


@dataclass(frozen=True)
class BatchRow:
    batch_id: int
    batch: str
    device_model: str
    produced_on: dt.date | None
    devices: int
    tested: int
    passed: int
    failed: int
    no_tolerance: int
    mean_sigma: float | None
    sd_sigma: float | None
    max_sigma: float | None

    @property
    def pending(self) -> int:
        return self.devices - self.tested

    @property
    def pass_rate(self) -> float | None:
        return _rate(self.passed, self.failed)


@dataclass(frozen=True)
class BenchRow:
    """Counting runs of one model and profile on one bench (every run, not only deciding)."""

    device_model_id: int
    device_model: str
    profile_id: int | None
    profile: str
    bench_id: int
    bench: str
    runs: int
    mean_sigma: float | None
    sd_sigma: float | None
    passed: int
    failed: int
    delta_pct: float | None
    sea_sigma: float | None

    @property
    def pass_rate(self) -> float | None:
        return _rate(self.passed, self.failed)


@dataclass(frozen=True)
class SeaTrialRow:
    """Bench σ (deciding runs) against sea-trial σ for one model and profile."""

    device_model_id: int
    device_model: str
    profile_id: int | None
    profile: str
    bench_n: int
    bench_sigma: float | None
    sea_n: int
    sea_sigma: float | None

    @property
    def ratio(self) -> float | None:
        if self.bench_sigma is None or not self.sea_sigma:
            return None
        return self.bench_sigma / self.sea_sigma


@dataclass(frozen=True)
class FailureCategory:
    key: str
    label: str
    n: int
    share: float
    mean_sigma: float | None
    example_run_id: int
    example_serial: str
    example_sigma: float
    example_findings: tuple[str, ...]


@dataclass(frozen=True)
class Dashboard:
    filter: StatsFilter
    summary: Summary
    focus: GroupStats | None
    capability: tuple[Capability, ...]
    histogram: Histogram
    control: ControlChart
    boxes: tuple[BatchBox, ...]
    batches: tuple[BatchRow, ...]
    benches: tuple[BenchRow, ...]
    sea_trials: tuple[SeaTrialRow, ...]
    failures: tuple[FailureCategory, ...]


@dataclass(frozen=True)
class BatchDevice:
    device_id: int
    serial: str
    runs: int
    run_id: int | None
    tested_at: dt.datetime | None
    bench: str
    operator: str
    profile: str
    sigma: float | None
    mean: float | None
    sigma_limit: float | None
    verdict: str | None
    verdict_source: str | None
    certificate_id: int | None
    certificate_number: str
    certificate_verdict: str


@dataclass(frozen=True)
class BatchDetail:
    batch: ProductionBatch
    summary: Summary
    devices: tuple[BatchDevice, ...]


@dataclass(frozen=True)
class DeviceRun:
    run_id: int
    tested_at: dt.datetime
    bench: str
    operator: str
    profile: str
    method: str
    status: str
    sigma: float | None
    mean: float | None
    motion_valid: bool | None
    bench_in_calibration: bool | None
    counts: bool
    deciding: bool
    sigma_limit: float | None
    verdict: str | None

    @property
    def method_label(self) -> str:
        return str(Method(self.method).label) if self.method in Method.values else self.method


@dataclass(frozen=True)
class DeviceCertificate:
    certificate_id: int
    number: str
    state: str
    verdict: str
    run_id: int
    tolerance: str
    issued_at: dt.datetime | None
    revoked_at: dt.datetime | None

    @property
    def state_label(self) -> str:
        states = Certificate.State
        return str(states(self.state).label) if self.state in states.values else self.state


@dataclass(frozen=True)
class DeviceHistory:
    device: Device
    runs: tuple[DeviceRun, ...]
    certificates: tuple[DeviceCertificate, ...]
    verdict: str | None
