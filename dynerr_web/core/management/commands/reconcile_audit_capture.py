"""Record, as audit entries, database changes the capture triggers saw without an entry."""

from django.core.management.base import BaseCommand

from dynerr_web.core.capture import reconcile_capture, unreconciled_changes


class Command(BaseCommand):
    help = (
        "PostgreSQL: tie every captured change of an audited table to the audit entry "
        "the application wrote for it, and record the others (bulk writes, raw SQL) as "
        "entries of their own, hash-chained like any other. --dry-run lists them only. "
        "The beat task core.reconcile_audit_capture runs this every minute."
    )

    def add_arguments(self, parser):
        parser.add_argument("--dry-run", action="store_true")
        parser.add_argument(
            "--min-age",
            type=float,
            default=0.0,
            help="Leave changes younger than this many seconds (default 0).",
        )

    def handle(self, *args, dry_run=False, min_age=0.0, **opts):
        if dry_run:
            pending = unreconciled_changes(min_age_s=min_age)
            for p in pending:
                self.stdout.write(p.describe())
            self.stdout.write(f"{len(pending)} change(s) without an audit entry")
            return
        n = reconcile_capture(min_age_s=min_age)
        self.stdout.write(f"{n} captured change(s) recorded in the audit trail")
