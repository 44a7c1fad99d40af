"""A sea trial's raw files are its own: the table of the automatic many-to-many
``raw_files`` (``references_seatrialreference_raw_files``) becomes the explicit link
``SeaTrialRawFile`` and gains the name and role the file has for that trial (issue 17 item 4).

The table, its rows, its unique constraint and its audit capture trigger stay (state only for
the model; the new columns are added). Existing links get the name, role, time and uploader
of their file, which is what the pages showed until now.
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
    link_model = apps.get_model("references", "SeaTrialRawFile")
    raw_model = apps.get_model("rawfiles", "RawFile")
    db = schema_editor.connection.alias
    raw = raw_model.objects.using(db).filter(pk=OuterRef("raw_file_id"))
    link_model.objects.using(db).update(
        role=Subquery(raw.values("role")[:1]),
        original_name=Subquery(raw.values("original_name")[:1]),
        uploaded_at=Subquery(raw.values("uploaded_at")[:1]),
        uploaded_by_id=Subquery(raw.values("uploaded_by_id")[:1]),
    )


class Migration(migrations.Migration):
    dependencies = [
        ("references", "0004_raw_files_to_rawfiles_app"),
        ("rawfiles", "0001_initial"),
        migrations.swappable_dependency(settings.AUTH_USER_MODEL),
    ]

    operations = [
        migrations.SeparateDatabaseAndState(
            state_operations=[
                migrations.CreateModel(
                    name="SeaTrialRawFile",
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
                                related_name="sea_trial_links",
                                to="rawfiles.rawfile",
                            ),
                        ),
                        (
                            "trial",
                            models.ForeignKey(
                                db_column="seatrialreference_id",
                                on_delete=django.db.models.deletion.CASCADE,
                                related_name="file_links",
                                to="references.seatrialreference",
                            ),
                        ),
                    ],
                    options={
                        "verbose_name": "raw file of a sea trial",
                        "verbose_name_plural": "raw files of sea trials",
                        "db_table": "references_seatrialreference_raw_files",
                        "ordering": ["pk"],
                        "unique_together": {("trial", "raw_file")},
                    },
                ),
                migrations.AlterField(
                    model_name="seatrialreference",
                    name="raw_files",
                    field=models.ManyToManyField(
                        blank=True,
                        related_name="sea_trials",
                        through="references.SeaTrialRawFile",
                        to="rawfiles.rawfile",
                    ),
                ),
            ],
            database_operations=[],
        ),
        migrations.AddField(
            model_name="seatrialrawfile",
            name="role",
            field=models.CharField(blank=True, choices=_ROLES, default="", max_length=20),
        ),
        migrations.AddField(
            model_name="seatrialrawfile",
            name="original_name",
            field=models.CharField(blank=True, default="", max_length=255),
        ),
        migrations.AddField(
            model_name="seatrialrawfile",
            name="uploaded_at",
            field=models.DateTimeField(default=django.utils.timezone.now),
        ),
        migrations.AddField(
            model_name="seatrialrawfile",
            name="uploaded_by",
            field=models.ForeignKey(
                blank=True,
                null=True,
                on_delete=django.db.models.deletion.PROTECT,
                related_name="+",
                to=settings.AUTH_USER_MODEL,
            ),
        ),
        migrations.RunPython(fill_links, migrations.RunPython.noop),
    ]
