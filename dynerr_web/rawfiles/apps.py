from django.apps import AppConfig


class RawfilesConfig(AppConfig):
    name = "dynerr_web.rawfiles"
    label = "rawfiles"
