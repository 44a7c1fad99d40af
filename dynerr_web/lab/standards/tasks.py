"""Celery tasks of the reference standards: the daily calibration reminders."""

from celery import shared_task

from .reminders import reminders_send


@shared_task(
    name="standards.send_calibration_reminders",
    autoretry_for=(OSError,),
    retry_backoff=60,
    max_retries=5,
)
def send_calibration_reminders() -> int:
    """E-mail the QA leads what falls due (idempotent: each reminder is sent once)."""
    return len(reminders_send())
