"""RawFile leaves benchruns for the rawfiles app (state only: the table ``benchruns_rawfile``,
its rows and the append-only triggers stay; see rawfiles/migrations/0001_initial.py)."""

import django.db.models.deletion
from django.db import migrations, models


class Migration(migrations.Migration):
    dependencies = [
        ("benchruns", "0005_job_fields_verbose_names"),
        ("rawfiles", "0001_initial"),
        # references' relation moves first, so nothing points at benchruns.RawFile when the
        # state drops it.
        ("references", "0004_raw_files_to_rawfiles_app"),
    ]

    operations = [
        migrations.SeparateDatabaseAndState(
            state_operations=[
                migrations.AlterField(
                    model_name="benchrun",
                    name="raw_files",
                    field=models.ManyToManyField(blank=True, related_name="bench_runs",
                                                 to="rawfiles.rawfile"),
                ),
                migrations.AlterField(
                    model_name="harmonicrun",
                    name="raw_file",
                    field=models.ForeignKey(on_delete=django.db.models.deletion.PROTECT,
                                            related_name="harmonic_runs",
                                            to="rawfiles.rawfile"),
                ),
                migrations.DeleteModel(name="RawFile"),
            ],
            database_operations=[],
        ),
    ]
