"""Writes of the statistics app: non-conformance records opened by control-chart run rules.

A run rule (:mod:`analysis.control`) that fires on the control chart of a model and profile
opens one :class:`~dynerr_web.insight.stats.models.NonConformance` per batch it touches,
keyed by the batch, the rule and the batch's first signalling run, so checking the chart again opens
nothing new. QA leads then record the disposition (use as is, rework, scrap, retest) with
their reason; every change is in the audit trail.
"""

from __future__ import annotations

from django.core.exceptions import PermissionDenied, ValidationError
from django.db import transaction
from django.utils import timezone
from django.utils.translation import gettext as _

from dynerr_web.core.audit import audit_context
from dynerr_web.core.jobs import send_task_on_commit
from dynerr_web.core.roles import LEADS, has_role
from dynerr_web.registry.models import ProductionBatch
from dynerr_web.testing.benchruns.models import BenchRun

from .filters import StatsFilter
from .models import Disposition, NonConformance, StatsExport
from .selectors import ControlChart, control_chart

__all__ = [
    "nonconformance_dispose",
    "nonconformance_open",
    "nonconformances_check",
    "nonconformances_from_chart",
    "stats_export_request",
]


@transaction.atomic
def nonconformance_open(
    *,
    batch: ProductionBatch,
    rule: str,
    first_run: BenchRun,
    points: list[dict],
    description: str,
    user=None,
) -> tuple[NonConformance, bool]:
    """Open the non-conformance of ``batch`` for ``rule`` starting at ``first_run``, or return
    the one already open for them (idempotent). ``user`` None: opened by the system.

    Returns the record and whether it was created now.
    """
    existing = NonConformance.objects.filter(batch=batch, rule=rule, first_run=first_run).first()
    if existing is not None:
        return existing, False
    with audit_context(actor=user, reason=_("control-chart run rule %(rule)s") % {"rule": rule}):
        nc = NonConformance(
            batch=batch,
            rule=rule,
            first_run=first_run,
            points=points,
            description=description,
            opened_by=user,
        )
        nc.full_clean(validate_constraints=False)
        nc.save()
    return nc, True


@transaction.atomic
def nonconformance_dispose(
    *, nonconformance: NonConformance, disposition: str, reason: str, user
) -> NonConformance:
    """Record a QA lead's disposition of a non-conformance, with the reason (required)."""
    if not has_role(user, LEADS):
        raise PermissionDenied(_("Only QA leads set the disposition of a non-conformance."))
    if disposition not in Disposition.values or disposition == Disposition.OPEN:
        raise ValidationError(
            {
                "disposition": ValidationError(
                    _("Choose use as is, rework, scrap or retest."), code="invalid_disposition"
                )
            }
        )
    if not reason.strip():
        raise ValidationError(
            {
                "disposition_reason": ValidationError(
                    _("Give the reason for the disposition."), code="reason_required"
                )
            }
        )
    nc = NonConformance.objects.select_for_update().get(pk=nonconformance.pk)
    with audit_context(actor=user, reason=reason):
        nc.disposition, nc.disposition_reason = disposition, reason.strip()
        nc.disposition_by, nc.disposition_at = user, timezone.now()
        nc.full_clean(validate_constraints=False)
        nc.save()
    return nc


@transaction.atomic
def nonconformances_from_chart(*, chart: ControlChart, user=None) -> list[NonConformance]:
    """Open the non-conformances of every signal of ``chart``: one per batch a signal touches
    (its first point in that batch names it). Returns those created now."""
    if not chart.signals:
        return []
    by_run = {p.run_id: p for p in chart.points}
    runs = {
        r.pk: r
        for r in BenchRun.objects.filter(pk__in=list(by_run)).select_related("device__batch")
    }
    created = []
    for sig in chart.signals:
        batches: dict[int, list] = {}
        for run_id in sig.run_ids:
            run = runs[run_id]
            if run.device.batch_id is not None:
                batches.setdefault(run.device.batch_id, []).append(run)
        for batch_runs in batches.values():
            first = batch_runs[0]
            pts = [
                {
                    "run_id": r.pk,
                    "seq": by_run[r.pk].seq,
                    "serial": by_run[r.pk].serial,
                    "sigma_deg": by_run[r.pk].sigma,
                }
                for r in batch_runs
            ]
            text = _(
                "%(rule)s: %(text)s Points %(first)s–%(last)s of the control chart of %(group)s."
            ) % {
                "rule": sig.rule,
                "text": sig.text,
                "first": sig.first_seq,
                "last": sig.last_seq,
                "group": chart.group.label if chart.group else "",
            }
            nc, new = nonconformance_open(
                batch=first.device.batch,
                rule=sig.rule,
                first_run=first,
                points=pts,
                description=text,
                user=user,
            )
            if new:
                created.append(nc)
    return created


def nonconformances_check(
    *, device_model_id: int, profile_id: int | None, user=None
) -> list[NonConformance]:
    """Check the control chart of one model and profile (every point) and open what fires."""
    f = StatsFilter(device_model=device_model_id, profile=profile_id)
    chart = control_chart(f, points=100_000)
    return nonconformances_from_chart(chart=chart, user=user)


@transaction.atomic
def stats_export_request(
    *, user, query: str, fmt: str, labels: dict[str, str], language: str
) -> StatsExport:
    """Record a dashboard export of the filter `query` (a validated dashboard query string)
    in format `fmt` and send it to a worker once the transaction commits."""
    if fmt not in StatsExport.Format.values:
        raise ValidationError(
            _("Unknown export format %(fmt)s (expected csv or xlsx).") % {"fmt": fmt},
            code="export_format",
        )
    export = StatsExport.objects.create(
        requested_by=user, query=query, fmt=fmt, labels=labels, language=language
    )
    send_task_on_commit("stats.export_dashboard", export.pk)
    return export
