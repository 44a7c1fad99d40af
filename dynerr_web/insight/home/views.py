"""The role-aware start page: what the user's roles do first, and what needs attention.

It reads runs, benches, devices, batches and certificates, so it lives in the top app, above
every domain it composes (see docs/ARCHITECTURE.md).
"""

from __future__ import annotations

import datetime as dt

from django.db.models import Count
from django.shortcuts import render
from django.utils import timezone

from dynerr_web.certification.selectors import drafts_awaiting_signature
from dynerr_web.certification.validation.selectors import validation_standing
from dynerr_web.core.jobs import Status
from dynerr_web.core.permissions import role_required
from dynerr_web.core.roles import ADMIN, EVERYONE, MANAGER, QA, QA_LEAD, QA_OPERATOR, user_roles
from dynerr_web.lab.benches.models import CALIBRATION_WARNING_DAYS, Bench
from dynerr_web.registry.models import Device, ProductionBatch
from dynerr_web.testing.benchruns.models import BenchRun

__all__ = ["home"]


@role_required(read=EVERYONE)
def home(request):
    """The start page: what the user's roles do first, and what needs attention."""
    roles = user_roles(request.user)
    today = timezone.localdate()
    ctx: dict = {
        "is_qa": bool(roles & set(QA)),
        "is_manager": MANAGER in roles,
        "is_auditor": "auditor" in roles,
        "today": today,
    }
    runs = BenchRun.objects.select_related(
        "device__device_model", "bench", "operator", "program", "profile"
    )

    if ctx["is_qa"]:
        active = runs.filter(status__in=[Status.QUEUED, Status.RUNNING]).order_by("-created_at")
        mine = runs
        if roles == {QA_OPERATOR}:
            mine = mine.filter(operator=request.user)
        ctx["active_runs"] = list(active[:10])
        ctx["recent_runs"] = list(mine.order_by("-created_at")[:10])
        ctx["recent_runs_mine"] = roles == {QA_OPERATOR}
        ctx["benches_attention"] = list(
            Bench.objects.filter(
                calibration_due__lte=today + dt.timedelta(days=CALIBRATION_WARNING_DAYS)
            ).order_by("calibration_due")[:10]
        )
        ctx["failed_runs"] = list(runs.filter(status=Status.FAILED).order_by("-created_at")[:5])
        if roles & {QA_LEAD, ADMIN}:
            # The QA lead's queue: drafts awaiting signature, oldest first.
            ctx["drafts_awaiting"] = drafts_awaiting_signature(limit=20)
    if ctx["is_manager"] or ctx["is_auditor"] or not ctx["is_qa"]:
        ctx["counts"] = {
            "devices": Device.objects.count(),
            "batches": ProductionBatch.objects.count(),
            "runs_done": BenchRun.objects.filter(status=Status.DONE).count(),
        }
        ctx["recent_batches"] = list(
            ProductionBatch.objects.select_related("device_model")
            .annotate(n_devices=Count("devices"))
            .order_by("-produced_on", "code")[:8]
        )
        if not ctx["is_qa"]:
            ctx["recent_runs"] = list(runs.filter(status=Status.DONE).order_by("-tested_at")[:10])
    if ADMIN in roles:
        # The administrator is warned when no passing validation covers the software now.
        ctx["validation_standing"] = validation_standing()
    return render(request, "home/home.html", ctx)
