"""Reverse traceability (ISO/IEC 17025 §7.10): what a reference standard found out of
tolerance supported (the check of a run's frozen standards is
``conditions.reference_conditions``)."""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass
from typing import Any

from django.db.models import Prefetch

from dynerr_web.lab.standards.models import ReferenceStandard, StandardCalibration
from dynerr_web.lab.standards.selectors import last_good_calibration
from dynerr_web.testing.benchruns.models import RunReference

from .models import Certificate, ImpactReview

__all__ = ["Impact", "impact_of"]


@dataclass(frozen=True)
class Impact:
    """What a reference found out of tolerance supported, since its last good calibration."""

    standard: ReferenceStandard
    since: dt.date | None  # start of the affected period (last good calibration)
    calibration: StandardCalibration | None
    links: list  # RunReference rows, run and device loaded
    certificates: list  # Certificate rows (issued or revoked), with .review
    reviewed: int
    #: Issued certificates without a review (a revoked one needs none).
    to_review: int


def impact_of(standard: ReferenceStandard) -> Impact:
    """Every run and certificate ``standard`` supported since its last good calibration
    (ISO/IEC 17025 §7.10: the impact of a nonconforming reference). The query count does not
    grow with the number of runs."""
    cal = last_good_calibration(standard)
    start = cal.calibrated_on if cal is not None else None
    link_qs = (
        RunReference.objects.filter(standard=standard)
        .select_related("run__device__device_model", "run__bench", "calibration")
        .order_by("run__tested_at", "run_id")
    )
    if start is not None:
        link_qs = link_qs.filter(run__tested_at__date__gte=start)
    links = list(link_qs)
    run_ids = [link.run_id for link in links]
    reviews = (
        ImpactReview.objects.filter(
            standard=standard, out_of_tolerance_since=standard.out_of_tolerance_since
        ).select_related("reviewer")
        if standard.out_of_tolerance_since
        else ImpactReview.objects.none()
    )
    # Any: each row gains ``review`` and ``needs_review`` below
    certs: list[Any] = list(
        Certificate.objects.filter(
            run_id__in=run_ids, state__in=[Certificate.State.ISSUED, Certificate.State.REVOKED]
        )
        .select_related("run__device__device_model")
        .prefetch_related(Prefetch("impact_reviews", queryset=reviews, to_attr="reviews"))
        .order_by("issued_at", "pk")
    )
    for c in certs:
        c.review = c.reviews[0] if c.reviews else None
        # A certificate revoked already attests nothing: there is nothing left to review.
        c.needs_review = c.review is None and c.state == Certificate.State.ISSUED
    reviewed = sum(1 for c in certs if c.review is not None)
    return Impact(
        standard=standard,
        since=start,
        calibration=cal,
        links=links,
        certificates=certs,
        reviewed=reviewed,
        to_review=sum(1 for c in certs if c.needs_review),
    )
