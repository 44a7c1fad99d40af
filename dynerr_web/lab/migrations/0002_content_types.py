"""The content types of the lab context's models, renamed from their former apps'
labels (``dynerr_web.core.relabel``): permissions and admin log entries follow."""

from django.db import migrations

from dynerr_web.core.relabel import content_type_mover

MOVES = {
    "bench": "benches",
    "seastateprofile": "seastates",
    "benchprogram": "seastates",
    "referencestandard": "standards",
    "standardcalibration": "standards",
    "remindersent": "standards",
}


class Migration(migrations.Migration):
    dependencies = [
        ("lab", "0001_initial"),
        ("contenttypes", "0002_remove_content_type_name"),
    ]

    operations = [
        migrations.RunPython(
            content_type_mover("lab", MOVES), content_type_mover("lab", MOVES, back=True)
        ),
    ]
