"""Database triggers: raw-file and analysis-result rows cannot be updated or deleted.
See dynerr_web.benchruns.dbguard."""

from django.db import migrations


def forwards(apps, schema_editor):
    from dynerr_web.benchruns.dbguard import install_guard

    install_guard(schema_editor.connection, raw_model=apps.get_model("benchruns", "RawFile"),
                  result_model=apps.get_model("benchruns", "AnalysisResult"))


def backwards(apps, schema_editor):
    from dynerr_web.benchruns.dbguard import unguard_sql

    with schema_editor.connection.cursor() as cur:
        for sql in unguard_sql(schema_editor.connection.vendor):
            cur.execute(sql)


class Migration(migrations.Migration):
    dependencies = [
        ("benchruns", "0001_initial"),
        ("core", "0003_auditentry_append_only"),
    ]
    operations = [migrations.RunPython(forwards, backwards)]
