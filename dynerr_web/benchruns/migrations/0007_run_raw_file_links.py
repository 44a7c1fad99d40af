"""A run's raw files are its own: the table of the automatic many-to-many ``raw_files``
(``benchruns_benchrun_raw_files``) becomes the explicit link ``BenchRunRawFile`` and gains the
name and role the file has for that run (issue 17 item 4).

The table, its rows, its ``(benchrun_id, rawfile_id)`` unique constraint and its audit capture
trigger stay (state only for the model; the new columns are added). Existing links get the
name, role, time and uploader of their file, which is what the pages showed until now; a
deterministic series' cell (``HarmonicRun``, its own link row) gains ``file_name`` the same way.
``benchruns_rawfile`` is not touched (append-only; its hashes stay).
"""

import django.db.models.deletion
import django.utils.timezone
from django.conf import settings
from django.db import migrations, models
from django.db.models import OuterRef, Subquery

_ROLES = [
    ("log", "log (reference and device)"),
    ("device_log", "device log"),
    ("bench_log", "bench log"),
    ("reference_log", "reference instrument log"),
    ("harmonic_log", "harmonic run log"),
]


def fill_links(apps, schema_editor):
    """Each existing link: the name, role, time and uploader its file was stored with."""
    link_model = apps.get_model("benchruns", "BenchRunRawFile")
    raw_model = apps.get_model("rawfiles", "RawFile")
    db = schema_editor.connection.alias
    raw = raw_model.objects.using(db).filter(pk=OuterRef("raw_file_id"))
    link_model.objects.using(db).update(
        role=Subquery(raw.values("role")[:1]),
        original_name=Subquery(raw.values("original_name")[:1]),
        uploaded_at=Subquery(raw.values("uploaded_at")[:1]),
        uploaded_by_id=Subquery(raw.values("uploaded_by_id")[:1]),
    )
    cells = apps.get_model("benchruns", "HarmonicRun")
    cells.objects.using(db).update(
        file_name=Subquery(
            raw_model.objects.using(db).filter(pk=OuterRef("raw_file_id")).values(
                "original_name"
            )[:1]
        )
    )


class Migration(migrations.Migration):
    dependencies = [
        ("benchruns", "0006_rawfile_moved_to_rawfiles_app"),
        ("rawfiles", "0001_initial"),
        migrations.swappable_dependency(settings.AUTH_USER_MODEL),
    ]

    operations = [
        migrations.SeparateDatabaseAndState(
            state_operations=[
                migrations.CreateModel(
                    name="BenchRunRawFile",
                    fields=[
                        (
                            "id",
                            models.BigAutoField(
                                auto_created=True,
                                primary_key=True,
                                serialize=False,
                                verbose_name="ID",
                            ),
                        ),
                        (
                            "raw_file",
                            models.ForeignKey(
                                db_column="rawfile_id",
                                on_delete=django.db.models.deletion.CASCADE,
                                related_name="bench_run_links",
                                to="rawfiles.rawfile",
                            ),
                        ),
                        (
                            "run",
                            models.ForeignKey(
                                db_column="benchrun_id",
                                on_delete=django.db.models.deletion.CASCADE,
                                related_name="file_links",
                                to="benchruns.benchrun",
                            ),
                        ),
                    ],
                    options={
                        "verbose_name": "raw file of a run",
                        "verbose_name_plural": "raw files of runs",
                        "db_table": "benchruns_benchrun_raw_files",
                        "ordering": ["pk"],
                        "unique_together": {("run", "raw_file")},
                    },
                ),
                migrations.AlterField(
                    model_name="benchrun",
                    name="raw_files",
                    field=models.ManyToManyField(
                        blank=True,
                        related_name="bench_runs",
                        through="benchruns.BenchRunRawFile",
                        to="rawfiles.rawfile",
                    ),
                ),
            ],
            database_operations=[],
        ),
        migrations.AddField(
            model_name="benchrunrawfile",
            name="role",
            field=models.CharField(blank=True, choices=_ROLES, default="", max_length=20),
        ),
        migrations.AddField(
            model_name="benchrunrawfile",
            name="original_name",
            field=models.CharField(blank=True, default="", max_length=255),
        ),
        migrations.AddField(
            model_name="benchrunrawfile",
            name="uploaded_at",
            field=models.DateTimeField(default=django.utils.timezone.now),
        ),
        migrations.AddField(
            model_name="benchrunrawfile",
            name="uploaded_by",
            field=models.ForeignKey(
                blank=True,
                null=True,
                on_delete=django.db.models.deletion.PROTECT,
                related_name="+",
                to=settings.AUTH_USER_MODEL,
            ),
        ),
        migrations.AddField(
            model_name="harmonicrun",
            name="file_name",
            field=models.CharField(blank=True, default="", max_length=255),
        ),
        migrations.RunPython(fill_links, migrations.RunPython.noop),
    ]
