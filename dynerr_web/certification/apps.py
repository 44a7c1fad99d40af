from django.apps import AppConfig
from django.db.models.signals import post_migrate


class CertificationConfig(AppConfig):
    """Tolerances, certificates and the impact reviews of a reference found out of tolerance.
    Tables and audit labels keep the former ``certificates`` and ``standards`` apps' names."""

    name = "dynerr_web.certification"
    label = "certification"

    def ready(self) -> None:
        from dynerr_web.core import audit

        from . import dbguard, pages

        pages.register()
        audit.GUARDED_TABLES.update(
            {dbguard.CERT_TABLE, dbguard.VALIDATION_TABLE, dbguard.TYPETEST_REPORT_TABLE}
        )
        if _certificate_heads not in audit.HEAD_SOURCES:
            audit.HEAD_SOURCES.append(_certificate_heads)
        post_migrate.connect(
            _reinstall_guard, sender=self, dispatch_uid="dynerr-certificate-guard-post-migrate"
        )


def _reinstall_guard(sender, using="default", **kwargs):
    # SQLite's schema editor rebuilds tables (dropping their triggers) for many field
    # changes; re-create them with the current columns after every migrate.
    from django.db import connections

    from . import dbguard
    from .models import REVOKE_COLUMNS, Certificate, TypeTestReport, ValidationReport

    conn = connections[using]
    tables = conn.introspection.table_names() if conn.vendor == "sqlite" else []
    if dbguard.CERT_TABLE in tables:
        dbguard.install_guard(conn, certificate_model=Certificate, revoke_columns=REVOKE_COLUMNS)
    if dbguard.VALIDATION_TABLE in tables:
        dbguard.install_validation_guard(conn, report_model=ValidationReport)
    if dbguard.TYPETEST_REPORT_TABLE in tables:
        dbguard.install_typetest_report_guard(conn, report_model=TypeTestReport)


def _certificate_heads():
    """The audit heads printed on issued (and revoked) certificates."""
    from dynerr_web.core.audit import HeadAnchor

    from .models import Certificate

    rows = (
        Certificate.objects.filter(state__in=[Certificate.State.ISSUED, Certificate.State.REVOKED])
        .exclude(number=None)
        .values_list("number", "figures__audit_head")
    )
    return [
        HeadAnchor(seq=int(h["seq"]), hash=str(h["hash"]), source=f"certificate {n}")
        for n, h in rows
        if isinstance(h, dict) and h.get("seq")
    ]
