from django.apps import AppConfig


class NotificationsConfig(AppConfig):
    name = "dynerr_web.notifications"
    label = "notifications"
