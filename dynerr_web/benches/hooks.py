"""What a bench asks of the apps above it (connected in their ``AppConfig.ready()``).

``reference_calibration(bench, on)`` → :class:`ReferenceCalibration` or None: the calibration
certificate of the bench's reference sensor valid on ``on`` that states an uncertainty
(``dynerr_web.standards`` answers it). The first connected function that answers wins.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass

from dynerr_web.core.hooks import Hook

__all__ = ["ReferenceCalibration", "reference_calibration", "reference_calibration_hook"]


@dataclass(frozen=True)
class ReferenceCalibration:
    """The reference's expanded uncertainty (deg) with its coverage factor, and where it is
    stated (``"<standard>: <certificate>"``)."""

    uncertainty_deg: float
    uncertainty_k: float
    source: str


reference_calibration_hook = Hook("benches.reference_calibration")


def reference_calibration(bench, on: dt.date) -> ReferenceCalibration | None:
    """The first answer of the connected functions, or None (the bench's own fields apply)."""
    for fn in reference_calibration_hook:
        cal = fn(bench, on)
        if cal is not None:
            return cal
    return None
