from django.apps import AppConfig


class ReferencesConfig(AppConfig):
    name = "dynerr_web.references"
    label = "references"

    def ready(self) -> None:
        from dynerr_web.core.jobs import register_job

        from .models import SeaTrialReference

        # The stale-job sweep (core.jobs) re-queues / re-sends sea-trial analyses too.
        register_job(SeaTrialReference, task="references.analyse_sea_trial",
                     queued_field="created_at")
