from django.apps import AppConfig


class StatsConfig(AppConfig):
    name = "dynerr_web.stats"
    label = "stats"

    def ready(self) -> None:
        # CountingRun follows every write of runs, certificates and devices.
        from .maintenance import connect

        connect()
