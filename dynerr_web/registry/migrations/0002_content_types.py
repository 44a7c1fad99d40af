"""The content types of the registry context's models, renamed from their former apps'
labels (``dynerr_web.core.relabel``): permissions and admin log entries follow."""

from django.db import migrations

from dynerr_web.core.relabel import content_type_mover

MOVES = {
    "devicetype": "devices",
    "devicemodel": "devices",
    "customer": "devices",
    "productionbatch": "devices",
    "device": "devices",
}


class Migration(migrations.Migration):
    dependencies = [
        ("registry", "0001_initial"),
        ("contenttypes", "0002_remove_content_type_name"),
    ]

    operations = [
        migrations.RunPython(
            content_type_mover("registry", MOVES), content_type_mover("registry", MOVES, back=True)
        ),
    ]
