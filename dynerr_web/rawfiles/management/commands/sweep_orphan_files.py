"""Remove stored raw-file and parse-cache files no raw-file row names (older than a day)."""

from __future__ import annotations

from django.core.management.base import BaseCommand

from dynerr_web.rawfiles.services import sweep_orphan_files


class Command(BaseCommand):
    help = (
        "Remove files under raw/ that no raw-file row names (left by a COMMIT whose outcome "
        "was unknown and did not commit, or a crash), older than --older-than seconds."
    )

    def add_arguments(self, parser):
        parser.add_argument("--older-than", type=float, default=24 * 3600, metavar="SECONDS")
        parser.add_argument("--dry-run", action="store_true", help="list, remove nothing")

    def handle(self, *args, older_than=24 * 3600, dry_run=False, **opts):
        names = sweep_orphan_files(older_than_s=older_than, dry_run=dry_run)
        for name in names:
            self.stdout.write(name)
        verb = "would be removed" if dry_run else "removed"
        self.stdout.write(f"{len(names)} orphan files {verb}")
