"""Celery application. Broker from CELERY_BROKER_URL (Redis in production; a filesystem
transport under var/broker for the local `make run`, so no Redis is needed there).

Every worker also sweeps for stale work itself (:class:`StaleWorkSweep`): once when it is
ready and then every ``DYNERR_SWEEP_SECONDS``, so work a dead worker held, or a message lost
with a broker restart, is re-queued within minutes even where no beat process runs.
"""

import logging
import os

from celery import Celery, bootsteps

os.environ.setdefault("DJANGO_SETTINGS_MODULE", "dynerr_web.settings")

log = logging.getLogger(__name__)

app = Celery("dynerr_web")
app.config_from_object("django.conf:settings", namespace="CELERY")


def task_packages() -> list[str]:
    """Every installed app, and each area package of a dynerr context holding a ``tasks``
    module (``dynerr_web.testing.benchruns``): Celery imports their ``tasks``."""
    from pathlib import Path

    from django.apps import apps

    out = []
    for config in apps.get_app_configs():
        out.append(config.name)
        if config.name.startswith("dynerr_web."):
            areas = sorted(p.parent.name for p in Path(config.path).glob("*/tasks.py"))
            out += [f"{config.name}.{area}" for area in areas]
    return out


app.autodiscover_tasks(task_packages)


def sweep_stale_work() -> int:
    """Run :func:`~dynerr_web.core.jobs.requeue_stale_jobs` once, never raising
    (a sweep that fails, e.g. with the database away, is logged and tried again later)."""
    from django.db import close_old_connections

    from dynerr_web.core import jobs

    close_old_connections()
    try:
        return jobs.requeue_stale_jobs()
    except Exception:
        log.exception("the stale-work sweep failed; it runs again in a minute")
        return 0
    finally:
        close_old_connections()


class StaleWorkSweep(bootsteps.StartStopStep):
    """A worker step: sweep for stale work at start and every ``DYNERR_SWEEP_SECONDS``.

    Runs on the worker's own timer (its main process, not a pool process), so it needs no beat
    and keeps running while the pool is busy. Several workers sweeping at once is safe: the
    sweep locks rows with ``skip_locked`` and the analysis is idempotent.
    """

    requires = {"celery.worker.components:Timer"}

    def __init__(self, worker, **kwargs):
        super().__init__(worker, **kwargs)
        self.tref = None

    def start(self, worker):
        from django.conf import settings

        interval = float(settings.DYNERR_SWEEP_SECONDS)
        if interval <= 0:
            return
        worker.timer.call_after(1.0, sweep_stale_work)
        self.tref = worker.timer.call_repeatedly(interval, sweep_stale_work)

    def stop(self, worker):
        if self.tref is not None:
            self.tref.cancel()
            self.tref = None


app.steps["worker"].add(StaleWorkSweep)
