"""The append-only triggers of the software validation reports (certification.dbguard)."""

from django.db import migrations


def install(apps, schema_editor):
    from dynerr_web.certification.dbguard import install_validation_guard

    install_validation_guard(
        schema_editor.connection, report_model=apps.get_model("certification", "ValidationReport")
    )


def remove(apps, schema_editor):
    from dynerr_web.certification.dbguard import validation_unguard_sql

    with schema_editor.connection.cursor() as cur:
        for sql in validation_unguard_sql(schema_editor.connection.vendor):
            cur.execute(sql)


class Migration(migrations.Migration):
    dependencies = [("certification", "0003_validationreport")]

    operations = [migrations.RunPython(install, remove)]
