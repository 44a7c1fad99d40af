"""Reads for motion benches."""

from __future__ import annotations

import datetime as dt

from django.db.models import Count, Q, QuerySet
from django.utils import timezone

from .models import Bench

__all__ = ["bench_get", "bench_list", "benches_in_calibration"]


def bench_list(*, filters: dict | None = None) -> QuerySet[Bench]:
    """Benches with their run counts. Filters: ``axis``, ``in_calibration`` (bool, today)."""
    f = filters or {}
    qs = Bench.objects.annotate(n_runs=Count("bench_runs"))
    if f.get("axis"):
        qs = qs.filter(axis=f["axis"])
    if f.get("in_calibration") is not None:
        today = timezone.localdate()
        ok = Q(calibration_due__gte=today) & (
            Q(calibrated_on__isnull=True) | Q(calibrated_on__lte=today)
        )
        qs = qs.filter(ok) if f["in_calibration"] else qs.exclude(ok)
    return qs.order_by("code")


def bench_get(*, bench_id: int) -> Bench:
    return Bench.objects.get(pk=bench_id)


def benches_in_calibration(*, on: dt.date | None = None) -> QuerySet[Bench]:
    """Benches whose calibration interval contains `on` (default today)."""
    on = on or timezone.localdate()
    return Bench.objects.filter(
        Q(calibration_due__gte=on) & (Q(calibrated_on__isnull=True) | Q(calibrated_on__lte=on))
    )
