"""Celery tasks of core: the audit trail's daily signed head and capture reconciliation, and
the stale-job sweep over every registered job model (:func:`.jobs.requeue_stale_jobs`)."""

from celery import shared_task

from .audit import audit_context, publish_head
from .capture import reconcile_capture
from .jobs import job_task, requeue_stale_jobs


@shared_task(name="core.publish_audit_head")
def publish_audit_head() -> str:
    """Write the signed chain head into AUDIT_HEAD_DIR (daily, from beat)."""
    with audit_context(reason="daily audit head"):
        return str(publish_head())


@shared_task(name="core.reconcile_audit_capture")
def reconcile_audit_capture() -> int:
    """Record, as audit entries, captured database changes that have none (idempotent)."""
    return reconcile_capture(min_age_s=30.0)


@job_task("core.requeue_stale_runs")
def requeue_stale_runs() -> int:
    """Re-queue analyses whose worker is gone, re-send lost messages; returns how many."""
    return requeue_stale_jobs()


@job_task("benchruns.requeue_stale_runs")
def requeue_stale_runs_old_name() -> int:
    """The sweep under its name before the job machinery moved to core: a beat or a queued
    message of the previous release, during a rolling deploy, still finds a task."""
    return requeue_stale_jobs()
