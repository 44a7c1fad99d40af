"""Environmental conditions of a bench run against the limits of its device model.

ISO/IEC 17025 §6.3.3 asks that conditions influencing a result be monitored and recorded,
and §7.8.3.1 a that the certificate state them. A run records the ambient temperature,
relative humidity and supply voltage (:class:`~dynerr_web.testing.benchruns.models.BenchRun`); the
device model may set limits (``env_*`` fields of
:class:`~dynerr_web.registry.models.DeviceModel`). A value outside its limits, or a limited
quantity left unrecorded, makes the run *outside its conditions*: it is flagged on its page
and :func:`dynerr_web.certification.selectors.certification_conditions` refuses to certify it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

__all__ = [
    "QUANTITIES",
    "EnvironmentCheck",
    "EnvironmentItem",
    "environment_check",
    "environment_values",
]

# (name, run field, model's lower-limit field, model's upper-limit field, unit, English label)
QUANTITIES: tuple[tuple[str, str, str | None, str | None, str, str], ...] = (
    (
        "temperature",
        "ambient_temperature_c",
        "env_temperature_min_c",
        "env_temperature_max_c",
        "°C",
        "ambient temperature",
    ),
    ("humidity", "relative_humidity_pct", None, "env_humidity_max_pct", "%", "relative humidity"),
    (
        "supply_voltage",
        "supply_voltage_v",
        "env_supply_min_v",
        "env_supply_max_v",
        "V",
        "supply voltage",
    ),
)


@dataclass(frozen=True)
class EnvironmentItem:
    """One quantity: its recorded value, the model's limits and the verdict.

    ``status``: ``ok`` (within limits), ``out`` (outside), ``missing`` (limited but not
    recorded), ``recorded`` (recorded, no limit), ``not_recorded`` (neither).
    """

    name: str
    label: str
    unit: str
    value: float | None
    low: float | None
    high: float | None
    status: str
    # Read from a log column: its name and the extremes the limits were checked on.
    column: str = ""
    min: float | None = None
    max: float | None = None

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class EnvironmentCheck:
    """All quantities of a run; ``ok`` is False when any is ``out`` or ``missing``."""

    items: tuple[EnvironmentItem, ...]

    @property
    def ok(self) -> bool:
        return not any(i.status in {"out", "missing"} for i in self.items)

    @property
    def limited(self) -> bool:
        """The device model sets at least one limit."""
        return any(i.low is not None or i.high is not None for i in self.items)

    @property
    def problems(self) -> tuple[EnvironmentItem, ...]:
        return tuple(i for i in self.items if i.status in {"out", "missing"})

    def text(self) -> str:
        """One English sentence listing the values (and limits) for logs and findings."""
        parts = []
        for i in self.items:
            if i.value is None:
                continue
            lim = _limits_text(i)
            parts.append(f"{i.label} {i.value:g} {i.unit}" + (f" ({lim})" if lim else ""))
        return "; ".join(parts) or "no conditions recorded"

    def to_dict(self) -> dict:
        return {"ok": self.ok, "limited": self.limited, "items": [i.to_dict() for i in self.items]}


def _limits_text(i: EnvironmentItem) -> str:
    if i.low is not None and i.high is not None:
        return f"limits {i.low:g} … {i.high:g} {i.unit}"
    if i.low is not None:
        return f"at least {i.low:g} {i.unit}"
    if i.high is not None:
        return f"at most {i.high:g} {i.unit}"
    return ""


def _status(value, low, high, vmin=None, vmax=None) -> str:
    """``vmin``/``vmax``: the extremes of a logged series (default: the value itself)."""
    if value is None:
        return "missing" if (low is not None or high is not None) else "not_recorded"
    if low is None and high is None:
        return "recorded"
    vmin = value if vmin is None else vmin
    vmax = value if vmax is None else vmax
    if (low is not None and vmin < low) or (high is not None and vmax > high):
        return "out"
    return "ok"


def environment_values(run) -> dict[str, float | None]:
    """``{"temperature": …, "humidity": …, "supply_voltage": …}`` recorded with ``run``."""
    return {name: getattr(run, field) for name, field, *_rest in QUANTITIES}


def environment_check(run, device_model=None) -> EnvironmentCheck:
    """Check the conditions recorded with ``run`` against its device model's limits.

    A condition read from a log column (``run.environment_log``) is within its limits only
    when its minimum and maximum over the run are.

    Parameters
    ----------
    run : BenchRun
        With ``ambient_temperature_c``, ``relative_humidity_pct``, ``supply_voltage_v``.
    device_model : DeviceModel, optional
        Default ``run.device.device_model``.

    Returns
    -------
    EnvironmentCheck
        A limit is inclusive: a value equal to it is within.
    """
    model = device_model if device_model is not None else run.device.device_model
    logged = getattr(run, "environment_log", None) or {}
    items = []
    for name, field, low_f, high_f, unit, label in QUANTITIES:
        value = getattr(run, field)
        low = getattr(model, low_f) if low_f else None
        high = getattr(model, high_f) if high_f else None
        series = logged.get(name) or {}
        vmin, vmax = series.get("min"), series.get("max")
        items.append(
            EnvironmentItem(
                name=name,
                label=label,
                unit=unit,
                value=value,
                low=low,
                high=high,
                status=_status(value, low, high, vmin, vmax),
                column=series.get("column", ""),
                min=vmin,
                max=vmax,
            )
        )
    return EnvironmentCheck(items=tuple(items))
