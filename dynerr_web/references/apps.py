from django.apps import AppConfig


class ReferencesConfig(AppConfig):
    name = "dynerr_web.references"
    label = "references"

    def ready(self) -> None:
        # seastates (below) makes a profile from a chosen sea trial through this service.
        from dynerr_web.seastates.services import register_trial_profile_deriver

        from .services import sea_trial_derive_profile

        register_trial_profile_deriver(sea_trial_derive_profile)
