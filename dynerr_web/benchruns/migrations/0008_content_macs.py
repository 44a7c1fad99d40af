"""AnalysisResult.content_mac, and the MACs of the results and raw files already stored.

A result gets its MAC only when its content still hashes to its recorded ``content_sha256``
(one that does not is left without, and so stays refused by the integrity check); a raw
file's MAC covers its recorded ``sha256`` and ``size`` (its bytes are checked against them
at every use). The append-only triggers are lifted for the fill and put back; the fill is
recorded in the audit trail (one event naming how many rows got a MAC and which did not).
"""

from django.db import migrations, models


def fill(apps, schema_editor):
    from dynerr_web.benchruns import dbguard
    from dynerr_web.benchruns.integrity import result_content_sha256
    from dynerr_web.core.audit import audit_record
    from dynerr_web.core.contentmac import content_mac, guard_lifted, write_macs

    Result = apps.get_model("benchruns", "AnalysisResult")
    Raw = apps.get_model("rawfiles", "RawFile")
    conn = schema_editor.connection
    results = list(Result.objects.filter(content_mac="").order_by("pk"))
    raws = list(Raw.objects.filter(content_mac="").order_by("pk"))
    if not results and not raws:
        return
    filled = {
        r.pk: content_mac("benchruns.analysisresult", f"run={r.run_id}", r.content_sha256)
        for r in results
        if result_content_sha256(r) == r.content_sha256
    }
    left = [r.pk for r in results if r.pk not in filled]
    with guard_lifted(
        conn,
        dbguard.unguard_sql(conn.vendor),
        lambda: dbguard.install_guard(conn, raw_model=Raw, result_model=Result),
    ):
        write_macs(conn, Result, "content_mac", filled)
        write_macs(
            conn,
            Raw,
            "content_mac",
            {f.pk: content_mac("benchruns.rawfile", f.sha256, f"size={f.size}") for f in raws},
        )
    audit_record(
        action="event",
        model="benchruns.analysisresult",
        object_pk="*",
        object_repr="content MACs filled for the stored results and raw files",
        changes={
            "event": "content_mac_filled",
            "migration": "benchruns.0008_content_macs",
            "results_filled": len(filled),
            "results_left_without_mac": left,
            "raw_files_filled": len(raws),
        },
        reason="migration benchruns 0007: each stored result and raw file gets an HMAC of "
        "its content hash under a key the database never holds (results whose content no "
        "longer matches their hash are left without one)",
    )


def unguard(apps, schema_editor):
    """Going back: lift the append-only triggers before the column goes
    (:func:`~dynerr_web.core.contentmac.lift_guard_on_sqlite`, SQLite only); they are put
    back from the models after the migration (``dbguard``'s post-migrate hook)."""
    from dynerr_web.benchruns import dbguard
    from dynerr_web.core.contentmac import lift_guard_on_sqlite

    lift_guard_on_sqlite(schema_editor, dbguard.unguard_sql)


class Migration(migrations.Migration):
    dependencies = [
        ("benchruns", "0007_run_raw_file_links"),
        ("rawfiles", "0002_rawfile_content_mac"),
        ("core", "0006_idempotencykey"),
    ]

    operations = [
        migrations.AddField(
            model_name="analysisresult",
            name="content_mac",
            field=models.CharField(blank=True, default="", max_length=64),
        ),
        migrations.RunPython(migrations.RunPython.noop, unguard),
        migrations.RunPython(fill, migrations.RunPython.noop),
    ]
