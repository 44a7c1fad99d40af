"""Reads for reference standards: the calibration valid on a date, what a reference supported
(reverse traceability) and what falls due."""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass
from typing import Any, cast

from django.db.models import Prefetch, Q
from django.utils import timezone
from django.utils.translation import gettext as _

from dynerr_web.benches.hooks import ReferenceCalibration
from dynerr_web.certificates.conditions import Condition, Subject
from dynerr_web.certificates.models import Certificate

from .models import ImpactReview, ReferenceStandard, RunReference, StandardCalibration

__all__ = [
    "bench_reference_calibration",
    "bench_standards",
    "calibration_on",
    "impact_of",
    "last_good_calibration",
    "reference_calibration_for_bench",
    "reference_conditions",
    "reference_standard_check",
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
    (:mod:`dynerr_web.benches.hooks`, connected in ``StandardsConfig.ready``)."""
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


def current_calibrations(standards, on: dt.date) -> list[StandardCalibration]:
    """For each of ``standards``, its latest-due calibration certificate (one query): what
    the list shows as "due"."""
    latest: dict[int, StandardCalibration] = {}
    for cal in StandardCalibration.objects.filter(standard__in=list(standards)).order_by(
        "standard_id", "-due_on", "-pk"
    ):
        latest.setdefault(cal.standard_id, cal)
    return list(latest.values())


def reference_conditions(run) -> list:
    """The certification conditions of the run's frozen reference standards (code
    ``reference_standard``): each was in calibration on the test date, and none has since
    been found out of tolerance over a period that includes the run (reverse traceability:
    such a run is reviewed on the standard's impact page, not certified). No frozen
    reference (a bench without registered standards): no condition."""
    test_date = timezone.localdate(run.tested_at)
    out = []
    for link in (
        RunReference.objects.filter(run=run)
        .select_related("standard", "calibration")
        .order_by("standard__code")
    ):
        s = link.standard
        if not link.in_calibration:
            out.append(
                Condition(
                    "reference_standard",
                    False,
                    _(
                        "Reference standard %(s)s had no valid calibration certificate on the test "
                        "date %(d)s."
                    )
                    % {"s": s.code, "d": test_date},
                )
            )
            continue
        if s.out_of_tolerance_since is not None:
            good = last_good_calibration(s)
            start = good.calibrated_on if good is not None else None
            if start is None or test_date >= start:
                out.append(
                    Condition(
                        "reference_standard",
                        False,
                        _(
                            "Reference standard %(s)s was found out of tolerance since %(since)s; "
                            "this run lies in the affected period (review it on the standard's "
                            "impact page)."
                        )
                        % {"s": s.code, "since": s.out_of_tolerance_since},
                    )
                )
                continue
        # an in-calibration link is frozen with the certificate that covered the test date
        calibration = cast(StandardCalibration, link.calibration)
        out.append(
            Condition(
                "reference_standard",
                True,
                _("Reference standard %(s)s was in calibration on %(d)s (certificate %(c)s).")
                % {
                    "s": s.code,
                    "d": test_date,
                    "c": calibration.certificate_number or calibration.pk,
                },
            )
        )
    return out


def reference_standard_check(subject: Subject) -> list:
    """The certification check ``reference_standard`` (registered after ``calibration`` by
    :class:`~dynerr_web.standards.apps.StandardsConfig`): :func:`reference_conditions`."""
    return reference_conditions(subject.run)
