"""RawFile.content_mac: an HMAC of sha256 and size under a key the database never holds
(core.contentmac). Filled for the rows already stored by benchruns 0007."""

from django.db import migrations, models


class Migration(migrations.Migration):
    dependencies = [
        ("rawfiles", "0001_initial"),
    ]

    operations = [
        migrations.AddField(
            model_name="rawfile",
            name="content_mac",
            field=models.CharField(blank=True, default="", max_length=64),
        ),
    ]
