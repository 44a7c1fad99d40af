"""Reads for reference standards: the calibration valid on a date and the bench's reference
(what a reference supported, reverse traceability, is ``certification.impact``)."""

from __future__ import annotations

import datetime as dt

from django.db.models import Q

from dynerr_web.lab.benches.models import ReferenceCalibration

from .models import ReferenceStandard, StandardCalibration

__all__ = [
    "bench_reference_calibration",
    "bench_standards",
    "calibration_on",
    "last_good_calibration",
    "reference_calibration_for_bench",
    "standard_in_calibration",
]


def calibration_on(standard: ReferenceStandard, on: dt.date) -> StandardCalibration | None:
    """The calibration certificate of ``standard`` valid on ``on``: of those whose interval
    [calibrated_on, due_on] holds the day, the latest calibrated (then the latest due)."""
    qs = (
        StandardCalibration.objects.filter(standard=standard, due_on__gte=on)
        .filter(Q(calibrated_on__isnull=True) | Q(calibrated_on__lte=on))
        .order_by("-calibrated_on", "-due_on", "-pk")
    )
    return qs.first()


def standard_in_calibration(
    standard: ReferenceStandard, on: dt.date, calibration: StandardCalibration | None
) -> bool:
    """A certificate covers the day and the reference was not already found out of tolerance
    on or before it."""
    if calibration is None:
        return False
    since = standard.out_of_tolerance_since
    return not (since is not None and on >= since)


def bench_standards(bench) -> list[ReferenceStandard]:
    """The standards in use on ``bench`` (its reference sensor first)."""
    return list(ReferenceStandard.objects.filter(bench=bench, active=True).order_by("kind", "code"))


def reference_calibration_for_bench(bench, on: dt.date) -> StandardCalibration | None:
    """The calibration valid on ``on`` of the bench's reference sensor that states an
    uncertainty, or None (the uncertainty budget then uses the Bench fields)."""
    standards = ReferenceStandard.objects.filter(
        bench=bench, active=True, kind=ReferenceStandard.Kind.BENCH_REFERENCE
    ).order_by("code")
    for standard in standards:
        cal = calibration_on(standard, on)
        if cal is not None and cal.uncertainty_deg is not None:
            return cal
    return None


def bench_reference_calibration(bench, on: dt.date) -> ReferenceCalibration | None:
    """:func:`reference_calibration_for_bench` as the bench asks for it
    (``Bench.reference_data(calibration=...)``)."""
    cal = reference_calibration_for_bench(bench, on)
    if cal is None:
        return None
    assert cal.uncertainty_deg is not None  # reference_calibration_for_bench: one stating it
    return ReferenceCalibration(
        uncertainty_deg=cal.uncertainty_deg,
        uncertainty_k=cal.uncertainty_k,
        source=f"{cal.standard.code}: {cal.certificate_number or cal.pk}",
    )


def last_good_calibration(standard: ReferenceStandard) -> StandardCalibration | None:
    """The last calibration done before the reference was found out of tolerance: the one
    the results since then relied on."""
    since = standard.out_of_tolerance_since
    if since is None:
        return None
    return (
        StandardCalibration.objects.filter(standard=standard)
        .filter(Q(calibrated_on__isnull=True) | Q(calibrated_on__lte=since))
        .order_by("-calibrated_on", "-due_on", "-pk")
        .first()
    )


def current_calibrations(standards, on: dt.date) -> list[StandardCalibration]:
    """For each of ``standards``, its latest-due calibration certificate (one query): what
    the list shows as "due"."""
    latest: dict[int, StandardCalibration] = {}
    for cal in StandardCalibration.objects.filter(standard__in=list(standards)).order_by(
        "standard_id", "-due_on", "-pk"
    ):
        latest.setdefault(cal.standard_id, cal)
    return list(latest.values())
