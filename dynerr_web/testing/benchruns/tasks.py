"""Celery tasks of bench runs. Each takes an id, calls a service, and may run twice safely.

The options (:data:`dynerr_web.core.jobs.JOB_TASK_OPTIONS`, one place for every analysis
task): ``acks_late`` and ``reject_on_worker_lost`` put a task back on the queue when the pool
process dies mid-analysis; a database that is briefly unavailable makes the task retry with
back-off. While a job runs, :func:`dynerr_web.core.jobs.run_job` keeps a heartbeat thread
writing ``heartbeat_at`` every ``DYNERR_HEARTBEAT_SECONDS``; the stale-job sweep
(``core.requeue_stale_runs``: beat and the workers' own sweep, every ``DYNERR_SWEEP_SECONDS``)
re-queues work whose heartbeat stopped (a whole worker killed) and re-sends work left queued
(a message lost with the broker).
"""

from __future__ import annotations

from dynerr_web.core.audit import audit_context
from dynerr_web.core.jobs import job_task

from . import services

__all__ = ["analyse_run", "analyse_series"]


@job_task("benchruns.analyse_run")
def analyse_run(run_id: int) -> str:
    """Analyse bench run `run_id`; returns its status."""
    with audit_context(reason="analysis by worker"):
        return services.bench_run_analyse(run_id=run_id).status


@job_task("benchruns.analyse_series")
def analyse_series(series_id: int) -> str:
    """Analyse deterministic series `series_id`; returns its status."""
    with audit_context(reason="analysis by worker"):
        return services.deterministic_series_analyse(series_id=series_id).status
