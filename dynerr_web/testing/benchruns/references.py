"""A run's reference standards, frozen when the run is created: the reference unit(s) in use
on its bench and the calibration certificate valid on its test date."""

from __future__ import annotations

from django.utils import timezone

from dynerr_web.lab.standards.selectors import (
    bench_standards,
    calibration_on,
    standard_in_calibration,
)

from .models import RunReference

__all__ = ["run_references_freeze"]


def run_references_freeze(*, run) -> list[RunReference]:
    """Link ``run`` to each standard in use on its bench and the calibration certificate valid
    on its test date (inside the caller's transaction, when the run is created). The link is
    never changed afterwards: a later certificate does not rewrite the past."""
    on = timezone.localdate(run.tested_at)
    links = []
    for standard in bench_standards(run.bench):
        cal = calibration_on(standard, on)
        link = RunReference(
            run=run,
            standard=standard,
            calibration=cal,
            in_calibration=standard_in_calibration(standard, on, cal),
        )
        link.save()
        links.append(link)
    return links
