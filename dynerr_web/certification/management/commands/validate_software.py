"""Validate the software on this installation: the reference cases, the installation checks,
a signed report kept in the database (ISO/IEC 17025 §7.11.2)."""

import json
from pathlib import Path

from django.contrib.auth import get_user_model
from django.core.management.base import BaseCommand, CommandError

from dynerr_web.certification.models import ValidationReport
from dynerr_web.certification.validation.rebuild import check_rebuild, rebuild_pdf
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
        parser.add_argument(
            "--rebuild",
            default="",
            metavar="VAL-YYYY-NNNN",
            help=(
                "run nothing: rebuild that report's PDF from its stored JSON and compare the "
                "text (and bytes) with the stored signed PDF; exit status 1 when they differ"
            ),
        )
        parser.add_argument(
            "--from-json",
            default="",
            metavar="FILE",
            help="with --rebuild: render this JSON file (a copy of the report's) instead",
        )
        parser.add_argument(
            "--out", default="", metavar="FILE", help="with --rebuild: write the rebuilt PDF"
        )

    def _rebuild(self, number: str, from_json: str, out: str) -> None:
        try:
            report = ValidationReport.objects.get(number=number)
        except ValidationReport.DoesNotExist:
            raise CommandError(f"no validation report {number!r}") from None
        text = Path(from_json).read_text(encoding="utf-8") if from_json else None
        if out:
            Path(out).write_bytes(rebuild_pdf(report.report_json if text is None else text))
        check = check_rebuild(report, json_text=text)
        self.stdout.write(
            f"{number}: text {'same' if check.same_text else 'DIFFERENT'} "
            f"({check.lines} lines); bytes {'same' if check.same_bytes else 'not the same'}; "
            f"JSON SHA-256 {'as recorded' if check.json_sha256_ok else 'NOT as recorded'}; "
            f"embedded JSON {'the same' if check.embedded_json_ok else 'DIFFERENT'}"
        )
        for line in check.differences:
            self.stdout.write(f"  {line}")
        if not check.ok:
            raise CommandError(f"{number}: the PDF does not say what the JSON says")

    def handle(self, *args, quick=False, user="", cases="", real_data="", **opts):
        if opts.get("rebuild"):
            self._rebuild(opts["rebuild"], opts.get("from_json", ""), opts.get("out", ""))
            return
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
