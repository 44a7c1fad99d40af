"""Validate the software on this installation: the reference cases, the installation checks,
a signed report kept in the database (ISO/IEC 17025 §7.11.2)."""

import json
from pathlib import Path

from django.contrib.auth import get_user_model
from django.core.management.base import BaseCommand, CommandError

from dynerr_web.certification.validation.services import validation_run


class Command(BaseCommand):
    help = (
        "Run the published reference cases (python -m analysis validate) and the installation "
        "checks (migrations applied, database reachable, storage writable, PDF fonts, signing "
        "key) and store a signed report (JSON + PDF). The full variant runs by default (a few "
        "seconds); certificates signed afterwards name the report while the software is "
        "unchanged. Exit status 1 when the validation does not pass."
    )

    def add_arguments(self, parser):
        parser.add_argument(
            "--quick", action="store_true", help="the quick variant (fewer Monte Carlo runs)"
        )
        parser.add_argument("--user", default="", help="username of who runs it (recorded)")
        parser.add_argument("--cases", default="", help="another folder of case files")
        parser.add_argument(
            "--real-data", default="", help="folder of the real logs (default $DYNERR_REAL_DATA)"
        )
        parser.add_argument("--json", action="store_true", help="print the JSON report")

    def handle(self, *args, quick=False, user="", cases="", real_data="", **opts):
        who = None
        if user:
            try:
                who = get_user_model().objects.get(username=user)
            except get_user_model().DoesNotExist:
                raise CommandError(f"no user {user!r}") from None
        report = validation_run(
            user=who,
            quick=quick,
            cases_dir=Path(cases) if cases else None,
            real_data=Path(real_data) if real_data else None,
        )
        data = json.loads(report.report_json)
        if opts.get("json"):
            self.stdout.write(report.report_json)
        else:
            for c in data["installation_checks"]:
                self.stdout.write(
                    f"{c['name']:<14} {'pass' if c['pass'] else 'FAIL'}  {c['detail']}"
                )
            for case in data["pack"]["cases"]:
                self.stdout.write(f"{case['id']:<28} {case['status']}  {case['reason']}")
            self.stdout.write(
                f"{report.number}: {report.status} in {report.seconds:.1f} s; JSON SHA-256 "
                f"{report.json_sha256}; software {report.software_sha256}"
            )
        if report.status != "pass":
            raise CommandError(f"{report.number}: the validation did not pass ({report.status})")
