"""Celery tasks of sea-trial references (same guarantees as :mod:`dynerr_web.benchruns.tasks`)."""

from __future__ import annotations

from celery import shared_task
from django.db import OperationalError

from dynerr_web.benchruns.services import heartbeat
from dynerr_web.core.audit import audit_context

from . import services
from .models import SeaTrialReference

__all__ = ["analyse_sea_trial"]


@shared_task(name="references.analyse_sea_trial", acks_late=True, reject_on_worker_lost=True,
             autoretry_for=(OperationalError,), retry_backoff=5, retry_backoff_max=300,
             retry_jitter=True, max_retries=8)
def analyse_sea_trial(reference_id: int) -> str:
    """Analyse sea trial `reference_id`; returns its status."""
    with audit_context(reason="analysis by worker"), heartbeat(SeaTrialReference, reference_id):
        return services.sea_trial_analyse(reference_id=reference_id).status
