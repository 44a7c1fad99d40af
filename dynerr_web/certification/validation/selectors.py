"""Reads of the software validation: the report in force, the last run, the warning."""

from __future__ import annotations

from dataclasses import dataclass

from dynerr_web.certification.models import ValidationReport

from .identity import software_sha256

__all__ = ["ValidationStanding", "report_in_force", "validation_figures", "validation_standing"]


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
