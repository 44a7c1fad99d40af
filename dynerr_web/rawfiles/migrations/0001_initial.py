"""RawFile, in its table ``benchruns_rawfile``.

A database made before the contexts (docs/CHANGELOG.md) applied this migration when RawFile
moved here from ``benchruns`` (in Django's state only, the table made by benchruns' migrations
and its content type renamed). Those migrations are replaced by ``testing`` 0001, so on a new
database this one creates the table itself; on an old one it is applied already and runs not.
"""

import django.db.models.deletion
from django.conf import settings
from django.db import migrations, models

import dynerr_web.rawfiles.models


class Migration(migrations.Migration):
    initial = True

    dependencies = [
        migrations.swappable_dependency(settings.AUTH_USER_MODEL),
    ]

    operations = [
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
    ]
