"""RawFile moves here from benchruns: in Django's state only, its table and rows untouched.

Django's move-a-model recipe (``SeparateDatabaseAndState``): this migration creates the model
in the state with ``db_table = "benchruns_rawfile"``, the table benchruns' migrations made;
``benchruns`` and ``references`` then point their relations at it and ``benchruns`` drops its
own copy from the state, all without SQL. The content type is renamed so what refers to it
(admin log entries, permissions) follows the model.
"""

import django.db.models.deletion
from django.conf import settings
from django.db import migrations, models

import dynerr_web.rawfiles.models


def rename_content_type(apps, schema_editor, *, old="benchruns", new="rawfiles"):
    ContentType = apps.get_model("contenttypes", "ContentType")
    db = schema_editor.connection.alias
    if ContentType.objects.using(db).filter(app_label=new, model="rawfile").exists():
        return
    ContentType.objects.using(db).filter(app_label=old, model="rawfile").update(app_label=new)


def rename_content_type_back(apps, schema_editor):
    rename_content_type(apps, schema_editor, old="rawfiles", new="benchruns")


class Migration(migrations.Migration):
    initial = True

    dependencies = [
        ("benchruns", "0004_environment"),
        ("contenttypes", "0002_remove_content_type_name"),
        migrations.swappable_dependency(settings.AUTH_USER_MODEL),
    ]

    operations = [
        migrations.SeparateDatabaseAndState(
            state_operations=[
                migrations.CreateModel(
                    name="RawFile",
                    fields=[
                        ("id", models.BigAutoField(auto_created=True, primary_key=True,
                                                   serialize=False, verbose_name="ID")),
                        ("file", models.FileField(
                            max_length=300,
                            upload_to=dynerr_web.rawfiles.models.raw_file_path)),
                        ("original_name", models.CharField(max_length=255)),
                        ("size", models.BigIntegerField()),
                        ("sha256", models.CharField(db_index=True, max_length=64)),
                        ("role", models.CharField(choices=[
                            ("log", "log (reference and device)"),
                            ("device_log", "device log"),
                            ("bench_log", "bench log"),
                            ("reference_log", "reference instrument log"),
                            ("harmonic_log", "harmonic run log"),
                        ], max_length=20)),
                        ("uploaded_at", models.DateTimeField(auto_now_add=True)),
                        ("summary", models.JSONField(blank=True, default=dict)),
                        ("uploaded_by", models.ForeignKey(
                            null=True, on_delete=django.db.models.deletion.PROTECT,
                            related_name="+", to=settings.AUTH_USER_MODEL)),
                    ],
                    options={
                        "verbose_name": "raw file",
                        "verbose_name_plural": "raw files",
                        "db_table": "benchruns_rawfile",
                        "ordering": ["uploaded_at"],
                    },
                ),
            ],
            database_operations=[],
        ),
        migrations.RunPython(rename_content_type, rename_content_type_back),
    ]
