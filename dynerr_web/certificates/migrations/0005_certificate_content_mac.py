"""Certificate.content_mac, and the MACs of the certificates already issued.

An issued or revoked certificate gets its MAC (``core.contentmac``: its number and its
record, PDF and signature hashes) only when its record and signature hashes still recompute;
one that does not is left without, and so stays refused. The immutability triggers are
lifted for the fill and put back; the fill is recorded in the audit trail.
"""

from django.db import migrations, models


def fill(apps, schema_editor):
    from dynerr_web.certificates import dbguard
    from dynerr_web.certificates.models import REVOKE_COLUMNS
    from dynerr_web.certificates.services.sign import _signature_hash, record_hash
    from dynerr_web.core.audit import audit_record
    from dynerr_web.core.contentmac import content_mac, guard_lifted, write_macs

    Certificate = apps.get_model("certificates", "Certificate")
    conn = schema_editor.connection
    certs = list(
        Certificate.objects.filter(state__in=["issued", "revoked"], content_mac="").order_by("pk")
    )
    if not certs:
        return
    ok = [
        c
        for c in certs
        if record_hash(c) == c.record_sha256
        and _signature_hash(c.record_sha256, c.pdf_sha256) == c.signature_hash
    ]
    filled = [c.number for c in ok]
    left = [c.number for c in certs if c.number not in filled]
    with guard_lifted(
        conn,
        dbguard.unguard_sql(conn.vendor),
        lambda: dbguard.install_guard(
            conn, certificate_model=Certificate, revoke_columns=REVOKE_COLUMNS
        ),
    ):
        write_macs(
            conn,
            Certificate,
            "content_mac",
            {
                c.pk: content_mac(
                    "certificates.certificate",
                    f"number={c.number}",
                    c.record_sha256,
                    c.pdf_sha256,
                    c.signature_hash,
                )
                for c in ok
            },
        )
    audit_record(
        action="event",
        model="certificates.certificate",
        object_pk="*",
        object_repr="content MACs filled for the issued certificates",
        changes={
            "event": "content_mac_filled",
            "migration": "certificates.0005_certificate_content_mac",
            "certificates_filled": filled,
            "certificates_left_without_mac": left,
        },
        reason="migration certificates 0005: each issued certificate gets an HMAC of its "
        "number and hashes under a key the database never holds (those whose hashes no "
        "longer recompute are left without one)",
    )


class Migration(migrations.Migration):
    dependencies = [
        ("certificates", "0004_tolerance_fixed_at"),
        ("core", "0006_idempotencykey"),
    ]

    operations = [
        migrations.AddField(
            model_name="certificate",
            name="content_mac",
            field=models.CharField(blank=True, default="", max_length=64),
        ),
        migrations.RunPython(fill, migrations.RunPython.noop),
    ]
