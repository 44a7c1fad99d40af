"""The content types of the insight context's models, renamed from their former apps'
labels (``dynerr_web.core.relabel``): permissions and admin log entries follow."""

from django.db import migrations

from dynerr_web.core.relabel import content_type_mover

MOVES = {
    "countingrun": "stats",
    "runtally": "stats",
    "nonconformance": "stats",
    "webhooksubscriber": "notifications",
    "webhookdelivery": "notifications",
    "webhookattempt": "notifications",
    "notificationpreference": "notifications",
}


class Migration(migrations.Migration):
    dependencies = [
        ("insight", "0001_initial"),
        ("contenttypes", "0002_remove_content_type_name"),
    ]

    operations = [
        migrations.RunPython(
            content_type_mover("insight", MOVES), content_type_mover("insight", MOVES, back=True)
        ),
    ]
