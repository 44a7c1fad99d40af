"""Check the audit trail's hash chain; exit status 1 when any entry fails.

In the database: every entry's hash, link and MAC (``AUDIT_HMAC_KEY``), every head published
outside it (signed head files in ``AUDIT_HEAD_DIR``, heads printed on certificates), the
changes the database triggers captured without an entry, and every captured change marked
as recorded: by an entry that records it, or as changing nothing when it changed nothing
(PostgreSQL, ``core.capture.link_problems``).
"""

import json
from pathlib import Path

from django.core.management.base import BaseCommand, CommandError

from dynerr_web.core.audit import verify_chain_report, verify_export
from dynerr_web.core.capture import link_problems, unreconciled_changes


class Command(BaseCommand):
    help = (
        "Recompute every audit entry's hash, link and MAC, from the first entry (or in a "
        "JSON export with --file), and compare with the published heads. Exits 1 and "
        "lists the entries when the chain is broken, rewritten or truncated."
    )

    def add_arguments(self, parser):
        parser.add_argument(
            "--head", default="", help="Head hash recorded earlier: the last entry must carry it."
        )
        parser.add_argument(
            "--file",
            default="",
            help="Check a JSON export (manage.py export_audit --format json) "
            "instead of the database.",
        )
        parser.add_argument(
            "--heads-dir", default="", help="Folder of signed head files (default AUDIT_HEAD_DIR)."
        )
        parser.add_argument(
            "--no-published",
            action="store_true",
            help="Do not compare with published heads (files, certificates).",
        )
        parser.add_argument("--limit", type=int, default=50, help="Problems listed at most.")

    def handle(self, *args, head="", file="", heads_dir="", no_published=False, limit=50, **opts):
        if file:
            try:
                data = json.loads(Path(file).read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                raise CommandError(f"{file}: cannot be read as JSON ({exc})") from exc
            try:
                report = verify_export(data, expect_head=head or None, limit=limit)
            except ValueError as exc:
                raise CommandError(f"{file}: {exc}") from exc
        else:
            report = verify_chain_report(
                expect_head=head or None,
                limit=limit,
                published=not no_published,
                head_dir=heads_dir or None,
            )
            pending = unreconciled_changes()
            if pending:
                report.add(
                    f"{len(pending)} database change(s) of audited tables have no audit "
                    f"entry (bulk or raw SQL writes, first: {pending[0].describe()}); "
                    "manage.py reconcile_audit_capture records them",
                    limit,
                )
            for problem in link_problems()[1]:
                report.add(problem, limit)
        if report.ok:
            self.stdout.write(self.style.SUCCESS(report.summary()))
            return
        for p in report.problems:
            self.stderr.write(p)
        raise CommandError(f"audit chain broken: {report.summary()}")
