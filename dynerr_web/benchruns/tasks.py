"""Celery tasks of bench runs. Each takes an id, calls a service, and may run twice safely.

``acks_late`` and ``reject_on_worker_lost`` (settings) put a task back on the queue when the
pool process dies mid-analysis. While a task analyses, a heartbeat thread writes
``heartbeat_at`` every ``DYNERR_HEARTBEAT_SECONDS``; :func:`requeue_stale_runs` (beat and the
workers' own sweep, every ``DYNERR_SWEEP_SECONDS``) re-queues work whose heartbeat stopped (a
whole worker killed) and re-sends work left queued (a message lost with the broker).
A database that is briefly unavailable makes the task retry with back-off.
"""

from __future__ import annotations

from celery import shared_task
from django.db import OperationalError

from dynerr_web.core.audit import audit_context

from . import services
from .models import BenchRun, DeterministicSeries

__all__ = ["analyse_run", "analyse_series", "requeue_stale_runs"]

_COMMON = {
    "acks_late": True,
    "reject_on_worker_lost": True,
    "autoretry_for": (OperationalError,),
    "retry_backoff": 5,
    "retry_backoff_max": 300,
    "retry_jitter": True,
    "max_retries": 8,
}


@shared_task(name="benchruns.analyse_run", **_COMMON)
def analyse_run(run_id: int) -> str:
    """Analyse bench run `run_id`; returns its status."""
    with audit_context(reason="analysis by worker"), services.heartbeat(BenchRun, run_id):
        return services.bench_run_analyse(run_id=run_id).status


@shared_task(name="benchruns.analyse_series", **_COMMON)
def analyse_series(series_id: int) -> str:
    """Analyse deterministic series `series_id`; returns its status."""
    with audit_context(reason="analysis by worker"), \
            services.heartbeat(DeterministicSeries, series_id):
        return services.deterministic_series_analyse(series_id=series_id).status


@shared_task(name="benchruns.requeue_stale_runs", **_COMMON)
def requeue_stale_runs() -> int:
    """Re-queue analyses whose worker is gone, re-send lost messages; returns how many."""
    return services.bench_run_requeue_stale()
