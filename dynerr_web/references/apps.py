from django.apps import AppConfig


class ReferencesConfig(AppConfig):
    name = "dynerr_web.references"
    label = "references"

    def ready(self) -> None:
        from dynerr_web.core.jobs import register_job
        from dynerr_web.seastates.services import register_trial_profile_deriver

        from .models import SeaTrialReference
        from .services import sea_trial_derive_profile

        # The stale-job sweep (core.jobs) re-queues / re-sends sea-trial analyses too.
        register_job(
            SeaTrialReference, task="references.analyse_sea_trial", queued_field="created_at"
        )
        # seastates (below) makes a profile from a chosen sea trial through this service.
        register_trial_profile_deriver(sea_trial_derive_profile)
