"""An HMAC of each audit entry's hash with a key kept outside the database.

Entries written before this migration keep an empty ``mac``: an UPDATE of the append-only
table would be refused, and a MAC computed now would prove nothing about the past. The first
keyed entry's hash covers them all through the chain (see core.audit.verify_chain_report).
"""

from django.db import migrations, models


class Migration(migrations.Migration):
    dependencies = [("core", "0003_auditentry_append_only")]
    operations = [
        migrations.AddField(
            model_name="auditentry",
            name="mac",
            field=models.CharField(blank=True, default="", max_length=64),
        ),
    ]
