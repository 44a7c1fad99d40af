"""Re-install the audit capture layer on a database migrated before the reconciler-only guard
(issue 19 item 1).

``0005_auditcapture`` installs the capture functions when it runs, so a database that had
already applied it kept the old guard — which let anyone who may UPDATE ``core_auditcapture``
set ``entry_seq`` on an unreconciled row, hiding the change from the trail — and had neither
``dynerr_capture_reconcile()`` nor ``dynerr_capture_link_ok()``: the reconciler failed on it
and ``db_runtime_role`` refused to run. This re-creates every capture function, the guard
and the triggers (idempotent ``CREATE OR REPLACE``), as a fresh database has them.
"""

from django.db import migrations


def install(apps, schema_editor):
    from dynerr_web.core.capture import install_capture

    install_capture(schema_editor.connection)


class Migration(migrations.Migration):
    dependencies = [
        ("core", "0006_idempotencykey"),
    ]

    operations = [
        migrations.RunPython(install, migrations.RunPython.noop),
    ]
