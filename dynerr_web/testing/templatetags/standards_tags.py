"""Template tags that show, on pages of other apps, the reference standards of a run (frozen
at test time) and of a bench (one query each)."""

from __future__ import annotations

from typing import Any

from django import template
from django.utils import timezone

from dynerr_web.lab.standards.models import ReferenceStandard
from dynerr_web.lab.standards.selectors import current_calibrations
from dynerr_web.testing.benchruns.models import RunReference

register = template.Library()


@register.inclusion_tag("standards/includes/run_references.html")
def run_references(run):
    """The reference unit(s) and calibration certificate(s) the run was made with."""
    links = list(
        RunReference.objects.filter(run=run)
        .select_related("standard", "calibration")
        .order_by("standard__code")
    )
    return {"links": links}


@register.inclusion_tag("standards/includes/bench_standards.html")
def bench_standards(bench):
    """The standards registered on the bench, with their current certificate's due date."""
    # Any: each row gains ``current`` below
    standards: list[Any] = list(
        ReferenceStandard.objects.filter(bench=bench).order_by("kind", "code")
    )
    today = timezone.localdate()
    due = {c.standard_id: c for c in current_calibrations(standards, today)}
    for s in standards:
        s.current = due.get(s.pk)
    return {"standards": standards, "today": today}
