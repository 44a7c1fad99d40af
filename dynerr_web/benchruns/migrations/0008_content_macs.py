"""AnalysisResult.content_mac, and the MACs of the results and raw files already stored.

A result gets its MAC only when its content still hashes to its recorded ``content_sha256``
(one that does not is left without, and so stays refused by the integrity check); a raw
file's MAC covers its recorded ``sha256`` and ``size`` (its bytes are checked against them
at every use). The append-only triggers are lifted for the fill and put back; the fill is
recorded in the audit trail (one event naming how many rows got a MAC and which did not).
"""

from django.db import migrations, models


def _set_mac(conn, model, pk, mac: str) -> None:
    # SQL, not QuerySet.update(): the live models' querysets refuse update().
    table = conn.ops.quote_name(model._meta.db_table)
    with conn.cursor() as cur:
        cur.execute(f"UPDATE {table} SET content_mac = %s WHERE id = %s", [mac, pk])  # noqa: S608


def fill(apps, schema_editor):
    from dynerr_web.benchruns import dbguard
    from dynerr_web.benchruns.integrity import result_content_sha256
    from dynerr_web.core.audit import audit_record
    from dynerr_web.core.contentmac import content_mac

    Result = apps.get_model("benchruns", "AnalysisResult")
    Raw = apps.get_model("rawfiles", "RawFile")
    conn = schema_editor.connection
    results = list(Result.objects.filter(content_mac="").order_by("pk"))
    raws = list(Raw.objects.filter(content_mac="").order_by("pk"))
    if not results and not raws:
        return
    with conn.cursor() as cur:
        for sql in dbguard.unguard_sql(conn.vendor):
            cur.execute(sql)
    filled, left = [], []
    for r in results:
        if result_content_sha256(r) != r.content_sha256:
            left.append(r.pk)
            continue
        mac = content_mac("benchruns.analysisresult", f"run={r.run_id}", r.content_sha256)
        _set_mac(conn, Result, r.pk, mac)
        filled.append(r.pk)
    for f in raws:
        _set_mac(conn, Raw, f.pk, content_mac("benchruns.rawfile", f.sha256, f"size={f.size}"))
    dbguard.install_guard(conn, raw_model=Raw, result_model=Result)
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
    """Going back: lift the append-only triggers before the column goes (SQLite checks every
    trigger of a table when one of its columns is dropped, and they name content_mac); they
    are put back from the models after the migration (``dbguard``'s post-migrate hook)."""
    from dynerr_web.benchruns import dbguard

    conn = schema_editor.connection
    if conn.vendor != "sqlite":  # PostgreSQL's guard names no columns: it stays in place
        return
    with conn.cursor() as cur:
        for sql in dbguard.unguard_sql(conn.vendor):
            cur.execute(sql)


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
