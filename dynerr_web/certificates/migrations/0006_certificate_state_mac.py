"""Certificate.state_mac, and the MACs of the standing of the certificates already issued.

``content_mac`` (0005) covers a certificate's number and hashes but not whether it is issued
or revoked: whoever can lift the triggers could un-revoke a certificate, or rewrite its
revocation, and the verification page would say "valid". ``state_mac`` is the HMAC of the
number and the standing (``Certificate.state_mac_parts``), written at issue and at
revocation. An issued or revoked certificate gets it here only when its ``content_mac``
verifies (one that does not stays without, and so stays flagged). The immutability triggers
are lifted for the fill and put back (now letting a revocation write ``state_mac``); the fill
is recorded in the audit trail (one event naming how many got a MAC and which did not).
"""

from django.db import migrations, models

KIND = "certificates.certificate"
STATE_KIND = "certificates.certificate.state"


def _state_parts(c) -> tuple[str, ...]:
    # As Certificate.state_mac_parts (a historical model has no methods).
    import datetime as dt

    at = c.revoked_at
    return (
        f"number={c.number}",
        f"state={c.state}",
        f"revoked_at={'' if at is None else at.astimezone(dt.UTC).isoformat()}",
        f"revoked_by={'' if c.revoked_by_id is None else c.revoked_by_id}",
        f"reason={c.revoke_reason}",
    )


def fill(apps, schema_editor):
    from dynerr_web.certificates import dbguard
    from dynerr_web.certificates.models import REVOKE_COLUMNS
    from dynerr_web.core.audit import audit_record
    from dynerr_web.core.contentmac import content_mac, content_mac_ok, guard_lifted, write_macs

    Certificate = apps.get_model("certificates", "Certificate")
    conn = schema_editor.connection

    def put_back():
        dbguard.install_guard(conn, certificate_model=Certificate, revoke_columns=REVOKE_COLUMNS)

    certs = list(
        Certificate.objects.filter(state__in=["issued", "revoked"], state_mac="").order_by("pk")
    )
    if not certs:
        # Nothing to fill; the triggers still learn that a revocation may write state_mac.
        put_back()
        return
    ok = [
        c
        for c in certs
        if content_mac_ok(
            c.content_mac,
            KIND,
            f"number={c.number}",
            c.record_sha256,
            c.pdf_sha256,
            c.signature_hash,
        )
    ]
    filled = [c.number for c in ok]
    left = [c.number for c in certs if c.number not in filled]
    with guard_lifted(conn, dbguard.unguard_sql(conn.vendor), put_back):
        write_macs(
            conn,
            Certificate,
            "state_mac",
            {c.pk: content_mac(STATE_KIND, *_state_parts(c)) for c in ok},
        )
    audit_record(
        action="event",
        model="certificates.certificate",
        object_pk="*",
        object_repr="state MACs filled for the issued and revoked certificates",
        changes={
            "event": "state_mac_filled",
            "migration": "certificates.0006_certificate_state_mac",
            "certificates_filled": len(filled),
            "certificates_left_without_mac": left,
        },
        reason="migration certificates 0006: each issued or revoked certificate gets an HMAC "
        "of its number and standing (state, revoked at, by, reason) under a key the database "
        "never holds (those whose content MAC does not verify are left without one)",
    )


def unguard(apps, schema_editor):
    """Going back: lift the triggers before the column goes
    (:func:`~dynerr_web.core.contentmac.lift_guard_on_sqlite`, SQLite only); they are put back
    with the columns left after the migration (``apps._reinstall_guard``)."""
    from dynerr_web.certificates import dbguard
    from dynerr_web.core.contentmac import lift_guard_on_sqlite

    lift_guard_on_sqlite(schema_editor, dbguard.unguard_sql)


class Migration(migrations.Migration):
    dependencies = [
        ("certificates", "0005_certificate_content_mac"),
        ("core", "0007_capture_reconciler_only"),
    ]

    operations = [
        migrations.AddField(
            model_name="certificate",
            name="state_mac",
            field=models.CharField(blank=True, default="", max_length=64),
        ),
        migrations.RunPython(migrations.RunPython.noop, unguard),
        migrations.RunPython(fill, migrations.RunPython.noop),
    ]
