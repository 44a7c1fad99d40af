"""The raw files of a sea trial are rawfiles.RawFile now (state only: same table and columns;
see rawfiles/migrations/0001_initial.py)."""

from django.db import migrations, models


class Migration(migrations.Migration):
    dependencies = [
        ("references", "0003_job_fields_verbose_names"),
        ("rawfiles", "0001_initial"),
    ]

    operations = [
        migrations.SeparateDatabaseAndState(
            state_operations=[
                migrations.AlterField(
                    model_name="seatrialreference",
                    name="raw_files",
                    field=models.ManyToManyField(blank=True, related_name="sea_trials",
                                                 to="rawfiles.rawfile"),
                ),
            ],
            database_operations=[],
        ),
    ]
