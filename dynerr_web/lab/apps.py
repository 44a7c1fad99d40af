from django.apps import AppConfig


class LabConfig(AppConfig):
    """The lab's means of testing: benches, sea-state profiles and bench programs, reference
    standards with their calibration certificates and reminders (``benches``, ``seastates``,
    ``standards``). Tables and audit labels keep the former apps' names."""

    name = "dynerr_web.lab"
    label = "lab"
