from django.apps import AppConfig
from django.db.models.signals import post_migrate


class TestingConfig(AppConfig):
    """What is done to a device: bench runs with their results and reference links,
    deterministic series, sea trials, and the evaluation pipeline (``benchruns``,
    ``seatrials``). Tables and audit labels keep the former apps' names."""

    name = "dynerr_web.testing"
    label = "testing"

    def ready(self) -> None:
        from dynerr_web.core import audit
        from dynerr_web.core.jobs import register_job

        from .benchruns import dbguard
        from .benchruns.models import BenchRun, DeterministicSeries
        from .seatrials.models import SeaTrialReference
        from .typetests import pages as typetest_pages

        audit.GUARDED_TABLES.update(dbguard.TABLES)
        typetest_pages.register()
        # The jobs the stale-job sweep (core.jobs) re-queues / re-sends.
        register_job(BenchRun, task="benchruns.analyse_run", queued_field="queued_at")
        register_job(
            DeterministicSeries, task="benchruns.analyse_series", queued_field="created_at"
        )
        register_job(
            SeaTrialReference, task="references.analyse_sea_trial", queued_field="created_at"
        )
        post_migrate.connect(
            _reinstall_guard, sender=self, dispatch_uid="dynerr-benchruns-guard-post-migrate"
        )


def _reinstall_guard(sender, using="default", **kwargs):
    # SQLite's schema editor rebuilds tables (dropping their triggers) for many field
    # changes; re-create them with the current columns after every migrate.
    from django.db import connections

    from dynerr_web.rawfiles.models import RawFile

    from .benchruns import dbguard
    from .benchruns.models import AnalysisResult

    conn = connections[using]
    if conn.vendor == "sqlite" and set(dbguard.TABLES) <= set(conn.introspection.table_names()):
        dbguard.install_guard(conn, raw_model=RawFile, result_model=AnalysisResult)
