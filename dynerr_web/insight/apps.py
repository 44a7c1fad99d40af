from django.apps import AppConfig


class InsightConfig(AppConfig):
    """What the lab reads out of its records: statistics and their control charts, the home
    page and the demo, notifications (``stats``, ``home``, ``notifications``). Tables and
    audit labels keep the former apps' names."""

    name = "dynerr_web.insight"
    label = "insight"

    def ready(self) -> None:
        # Events (core.events) become webhooks and e-mails once their transaction commits.
        from .notifications import events  # noqa: F401

        # CountingRun follows every write of runs, certificates and devices.
        from .stats.maintenance import connect

        connect()

        # Dashboard exports are jobs: the stale-work sweep re-sends one a worker lost.
        from dynerr_web.core.jobs import register_job

        from .stats.models import StatsExport

        register_job(StatsExport, task="stats.export_dashboard")
