"""The content types of the testing context's models, renamed from their former apps'
labels (``dynerr_web.core.relabel``): permissions and admin log entries follow."""

from django.db import migrations

from dynerr_web.core.relabel import content_type_mover

MOVES = {
    "benchrun": "benchruns",
    "benchrunrawfile": "benchruns",
    "sharedlogjustification": "benchruns",
    "analysisresult": "benchruns",
    "deterministicseries": "benchruns",
    "harmonicrun": "benchruns",
    "runreference": "standards",
    "seatrialreference": "references",
    "seatrialrawfile": "references",
}


class Migration(migrations.Migration):
    dependencies = [
        ("testing", "0001_initial"),
        ("contenttypes", "0002_remove_content_type_name"),
    ]

    operations = [
        migrations.RunPython(
            content_type_mover("testing", MOVES), content_type_mover("testing", MOVES, back=True)
        ),
    ]
