from django.apps import AppConfig


class RegistryConfig(AppConfig):
    """Device types and models, customers, production batches and devices. The tables keep
    the names the former ``devices`` app gave them (``Meta.db_table``), the audit trail the
    labels (``audit_label``)."""

    name = "dynerr_web.registry"
    label = "registry"
