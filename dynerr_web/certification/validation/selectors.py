"""Reads of the software validation: the report in force, the last run, the warning."""

from __future__ import annotations

import json
from dataclasses import dataclass

from dynerr_web.certification.models import ValidationReport

from .identity import software_sha256

__all__ = [
    "CaseRow",
    "ValidationStanding",
    "report_case_rows",
    "report_in_force",
    "validation_figures",
    "validation_standing",
]


def report_in_force(identity_sha256: str | None = None) -> ValidationReport | None:
    """The validation a certificate signed now rests on: the newest report made under the
    software identity running now (or the one given), if it passed. None when there is none,
    or when the newest run under this identity failed or was incomplete (a later failure
    withdraws an earlier pass: the installation no longer passes)."""
    sha = identity_sha256 or software_sha256()
    newest = (
        ValidationReport.objects.filter(software_sha256=sha).order_by("-ran_at", "-seq").first()
    )
    return newest if newest is not None and newest.status == ValidationReport.Status.PASS else None


def validation_figures() -> dict:
    """What a certificate signed now freezes into ``figures["validation"]``.

    ``{"number", "sha256", "ran_at", "software_sha256"}`` of the report in force (``sha256``
    the SHA-256 of its JSON), or ``number`` "" when none is in force (the certificate says so).
    """
    sha = software_sha256()
    r = report_in_force(sha)
    if r is None:
        return {"number": "", "sha256": "", "ran_at": "", "software_sha256": sha}
    return {
        "number": r.number,
        "sha256": r.json_sha256,
        "ran_at": r.ran_at.isoformat(),
        "software_sha256": sha,
    }


@dataclass(frozen=True)
class ValidationStanding:
    """The administrators' view: the last run, the last pass, and whether the software
    running now differs from the last pass's (``changed``; also when there is no pass)."""

    last: ValidationReport | None
    last_pass: ValidationReport | None
    in_force: ValidationReport | None
    current_sha256: str

    @property
    def changed(self) -> bool:
        return self.in_force is None


def validation_standing() -> ValidationStanding:
    sha = software_sha256()
    last = ValidationReport.objects.order_by("-ran_at", "-seq").first()
    last_pass = (
        ValidationReport.objects.filter(status=ValidationReport.Status.PASS)
        .order_by("-ran_at", "-seq")
        .first()
    )
    in_force = report_in_force(sha)
    return ValidationStanding(last=last, last_pass=last_pass, in_force=in_force, current_sha256=sha)


@dataclass(frozen=True)
class CaseRow:
    """One check of one case as the page shows it, read from the report's stored JSON:
    ``expected`` the value (or the range), ``tolerance`` the allowed deviation as the case
    states it, ``obtained`` what this installation computed, ``passed`` the verdict (None for
    a case with no checks: skipped or in error, ``reason`` says why)."""

    case: str
    title: str
    status: str
    quantity: str
    expected: str
    tolerance: str
    obtained: str
    passed: bool | None
    reason: str


def _tolerance(check: dict) -> str:
    if check.get("value") is None:
        return "[min, max]"
    parts = []
    if check.get("abs_tol"):
        parts.append(f"abs {check['abs_tol']:.3g}")
    if check.get("rel_tol"):
        parts.append(f"rel {check['rel_tol']:.3g}")
    return ", ".join(parts) or "0"


def report_case_rows(report: ValidationReport) -> list[CaseRow]:
    """Every check of every case of ``report`` (its stored JSON), in the report's order."""
    data = json.loads(report.report_json)
    rows = []
    for case in data["pack"]["cases"]:
        checks = case.get("checks") or []
        if not checks:
            rows.append(
                CaseRow(
                    case["id"],
                    case.get("title", ""),
                    case["status"],
                    "—",
                    "",
                    "",
                    "",
                    None,
                    case.get("reason", ""),
                )
            )
        for c in checks:
            value = c.get("value")
            expected = c.get("expected", "") if value is None else f"{value:.10g}"
            obtained = "—" if c.get("obtained") is None else f"{c['obtained']:.10g}"
            rows.append(
                CaseRow(
                    case["id"],
                    case.get("title", ""),
                    case["status"],
                    c["quantity"],
                    expected,
                    _tolerance(c),
                    obtained,
                    bool(c["pass"]),
                    case.get("reason", ""),
                )
            )
    return rows
