"""Celery tasks of the audit trail: the daily signed head and the capture reconciliation."""

from celery import shared_task

from .audit import audit_context, publish_head
from .capture import reconcile_capture


@shared_task(name="core.publish_audit_head")
def publish_audit_head() -> str:
    """Write the signed chain head into AUDIT_HEAD_DIR (daily, from beat)."""
    with audit_context(reason="daily audit head"):
        return str(publish_head())


@shared_task(name="core.reconcile_audit_capture")
def reconcile_audit_capture() -> int:
    """Record, as audit entries, captured database changes that have none (idempotent)."""
    return reconcile_capture(min_age_s=30.0)
