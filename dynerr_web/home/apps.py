from django.apps import AppConfig


class HomeConfig(AppConfig):
    """The top app: pages and commands that compose several domains (nothing imports it)."""

    name = "dynerr_web.home"
    label = "home"
