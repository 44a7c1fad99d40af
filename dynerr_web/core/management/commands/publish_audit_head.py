"""Write the audit chain's head, signed with the audit key, into AUDIT_HEAD_DIR."""

from django.core.management.base import BaseCommand

from dynerr_web.core.audit import publish_head


class Command(BaseCommand):
    help = (
        "Write the signed head of the audit chain (last entry's seq, hash and MAC) into "
        "AUDIT_HEAD_DIR (or --dir). verify_audit_chain compares the trail with every head "
        "file there: entries deleted from the end are found. The beat task "
        "core.publish_audit_head does this daily; copy the files off the database host."
    )

    def add_arguments(self, parser):
        parser.add_argument("--dir", default="", help="Folder (default AUDIT_HEAD_DIR).")

    def handle(self, *args, dir="", **opts):
        path = publish_head(directory=dir or None)
        self.stdout.write(str(path))
