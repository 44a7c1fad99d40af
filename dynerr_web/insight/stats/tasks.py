"""Celery tasks of the statistics app."""

from __future__ import annotations

from celery import shared_task

from dynerr_web.core.audit import audit_context
from dynerr_web.core.jobs import job_task
from dynerr_web.testing.benchruns.models import BenchRun

from . import exportjobs, services

__all__ = ["control_rules_check", "export_dashboard"]


@job_task("stats.export_dashboard")
def export_dashboard(export_id: int) -> None:
    """Write the dashboard export `export_id` (:func:`.exportjobs.export_dashboard`)."""
    exportjobs.export_dashboard(export_id)


@shared_task(name="stats.control_rules_check", acks_late=True, ignore_result=True)
def control_rules_check(run_id: int) -> int:
    """Check the control chart of run `run_id`'s model and profile and open the
    non-conformances its run rules signal (idempotent); returns how many were opened."""
    row = BenchRun.objects.filter(pk=run_id).values("device__device_model_id", "profile_id").first()
    if row is None:
        return 0
    with audit_context(reason="control-chart run rules"):
        return len(
            services.nonconformances_check(
                device_model_id=row["device__device_model_id"], profile_id=row["profile_id"]
            )
        )
