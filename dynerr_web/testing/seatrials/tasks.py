"""Celery tasks of sea-trial references (same guarantees as
:mod:`dynerr_web.testing.benchruns.tasks`)."""

from __future__ import annotations

from dynerr_web.core.audit import audit_context
from dynerr_web.core.jobs import job_task

from . import services

__all__ = ["analyse_sea_trial"]


@job_task("references.analyse_sea_trial")
def analyse_sea_trial(reference_id: int) -> str:
    """Analyse sea trial `reference_id`; returns its status."""
    with audit_context(reason="analysis by worker"):
        return services.sea_trial_analyse(reference_id=reference_id).status
