"""The content types of the certification context's models, renamed from their former apps'
labels (``dynerr_web.core.relabel``): permissions and admin log entries follow."""

from django.db import migrations

from dynerr_web.core.relabel import content_type_mover

MOVES = {
    "tolerance": "certificates",
    "certificatecounter": "certificates",
    "certificate": "certificates",
    "impactreview": "standards",
}


class Migration(migrations.Migration):
    dependencies = [
        ("certification", "0001_initial"),
        ("contenttypes", "0002_remove_content_type_name"),
    ]

    operations = [
        migrations.RunPython(
            content_type_mover("certification", MOVES), content_type_mover("certification", MOVES, back=True)
        ),
    ]
