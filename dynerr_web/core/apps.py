from django.apps import AppConfig, apps
from django.db.models.signals import m2m_changed, post_delete, post_save, pre_save

# Apps whose every model is audited, plus the auth models for users and roles.
AUDITED_APPS = ("rawfiles", "registry", "lab", "testing", "certification")
AUDITED_EXTRA = (
    "auth.User",
    "auth.Group",
    "authtoken.Token",
    "insight.WebhookSubscriber",
    "insight.NotificationPreference",
    "insight.NonConformance",
)


class CoreConfig(AppConfig):
    name = "dynerr_web.core"
    label = "core"

    def ready(self) -> None:
        # lockout connects its signal receivers; capture its post_migrate re-install of the
        # capture triggers (a table a later migration adds gets one, whatever else migrate
        # imported).
        from . import audit, capture, lockout  # noqa: F401

        models = [m for label in AUDITED_APPS for m in apps.get_app_config(label).get_models()]
        models += [apps.get_model(name) for name in AUDITED_EXTRA]
        for model in models:
            uid = f"audit-{model._meta.label_lower}"
            pre_save.connect(audit._pre_save, sender=model, dispatch_uid=uid + "-pre")
            post_save.connect(audit._post_save, sender=model, dispatch_uid=uid + "-post")
            post_delete.connect(audit._post_delete, sender=model, dispatch_uid=uid + "-del")
            for f in model._meta.many_to_many:
                m2m_changed.connect(
                    audit._m2m_changed,
                    sender=f.remote_field.through,
                    dispatch_uid=f"{uid}-m2m-{f.name}",
                )
        from django.contrib.auth.models import User

        m2m_changed.connect(
            audit._m2m_changed, sender=User.groups.through, dispatch_uid="audit-user-groups"
        )
