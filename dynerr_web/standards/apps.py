from django.apps import AppConfig


class StandardsConfig(AppConfig):
    name = "dynerr_web.standards"
    label = "standards"
    verbose_name = "reference standards"
