"""Environmental conditions read from a log's own columns.

A bench log may carry the ambient temperature, relative humidity or supply voltage as extra
CSV columns beside time, reference and device. :func:`environment_from_channels` finds them
by name (the unit is part of the name, so a column is never read in the wrong unit) and
summarises each as its mean, minimum and maximum over the finite samples. ISO/IEC 17025
§6.3.3 asks that such conditions be recorded when they influence the result; the web layer
checks the extremes, not only the mean, against the device model's limits.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Protocol

import numpy as np

__all__ = ["ENVIRONMENT_COLUMNS", "EnvironmentSeries", "environment_from_channels"]


class _Series(Protocol):
    """What is read of a channel: its samples (``analysis.readers.Channel.values``)."""

    @property
    def values(self) -> np.ndarray: ...  # read-only: Channel is a frozen dataclass


# quantity -> accepted column names (lower case), unit in the name: °C, %, V.
ENVIRONMENT_COLUMNS: dict[str, tuple[str, ...]] = {
    "temperature": (
        "temperature_c",
        "ambient_temperature_c",
        "temp_c",
        "t_amb_c",
        "air_temperature_c",
    ),
    "humidity": ("humidity_pct", "relative_humidity_pct", "rh_pct", "humidity_percent"),
    "supply_voltage": ("supply_voltage_v", "supply_v", "voltage_v", "u_supply_v"),
}


@dataclass(frozen=True)
class EnvironmentSeries:
    """One condition as recorded in a log column.

    Attributes
    ----------
    name : {"temperature", "humidity", "supply_voltage"}
    column : str
        The column it was read from.
    n : int
        Finite samples used (non-finite ones are left out and counted in ``n_missing``).
    n_missing : int
    mean, min, max : float
        Over the finite samples, in the column's unit (°C, %, V).
    """

    name: str
    column: str
    n: int
    n_missing: int
    mean: float
    min: float
    max: float

    def to_dict(self) -> dict:
        return asdict(self)


def environment_from_channels(channels: Mapping[str, _Series]) -> dict[str, EnvironmentSeries]:
    """Summaries of the environmental columns among ``channels``.

    Parameters
    ----------
    channels : mapping of str to Channel
        :attr:`analysis.readers.LogRecord.channels` (objects with a ``values`` array).

    Returns
    -------
    dict of str to EnvironmentSeries
        Keyed by quantity; a quantity whose column is absent or has no finite sample is left
        out. When several accepted names are present, the first in
        :data:`ENVIRONMENT_COLUMNS` order is used.
    """
    by_lower = {str(k).lower(): k for k in channels}
    out: dict[str, EnvironmentSeries] = {}
    for quantity, names in ENVIRONMENT_COLUMNS.items():
        key = next((by_lower[n] for n in names if n in by_lower), None)
        if key is None:
            continue
        v = np.asarray(channels[key].values, dtype=np.float64)
        ok = np.isfinite(v)
        if not ok.any():
            continue
        f = v[ok]
        out[quantity] = EnvironmentSeries(
            name=quantity,
            column=str(key),
            n=int(f.size),
            n_missing=int(v.size - f.size),
            mean=float(np.mean(f)),
            min=float(np.min(f)),
            max=float(np.max(f)),
        )
    return out
