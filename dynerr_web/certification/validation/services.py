"""Writes of the software validation: run the pack, build and sign the report, store it."""

from __future__ import annotations

import datetime as dt
import hashlib
import json
from pathlib import Path

from django.conf import settings
from django.core.files.base import ContentFile
from django.db import transaction
from django.utils import timezone
from django.utils.translation import gettext as _

from analysis.validation import CASES_DIR, run_pack
from dynerr_web.certification import signing
from dynerr_web.certification.models import ValidationReport
from dynerr_web.core.audit import audit_context, audit_event
from dynerr_web.rawfiles.services import stored_files_guard

from .identity import (
    installation_checks,
    installation_identity,
    software_identity,
    software_sha256,
)
from .pdf import render_validation_pdf

__all__ = ["REPORT_FORMAT", "validation_report_json_name", "validation_run"]

#: Format of the installation's report (the pack's report is inside, as ``pack``).
REPORT_FORMAT = "dynerr-installation-validation/1"


def validation_report_json_name(number: str) -> str:
    """The JSON report's file name: embedded in the PDF and offered for download."""
    return f"{number}.json"


def _person(user) -> str:
    if user is None:
        return ""
    return user.get_full_name() or user.get_username()


def _status(pack_status: str, checks) -> str:
    if pack_status == "fail" or not all(c.passed for c in checks):
        return ValidationReport.Status.FAIL
    if pack_status == "incomplete":
        return ValidationReport.Status.INCOMPLETE
    return ValidationReport.Status.PASS


def validation_run(
    *,
    user=None,
    quick: bool = False,
    cases_dir: Path | None = None,
    real_data: Path | None = None,
    now: dt.datetime | None = None,
) -> ValidationReport:
    """Run the validation pack and the installation checks; store the signed report.

    Parameters
    ----------
    user : User, optional
        Who ran it (``manage.py validate_software --user``); None for an unattended run.
    quick : bool
        The quick variant of the cases (fewer Monte Carlo runs and records).
    cases_dir, real_data : Path, optional
        Another folder of cases (tests) and of the real logs; default the published cases
        and ``$DYNERR_REAL_DATA`` or ``../shared/data/real``.
    now : datetime, optional
        Time of the run (tests); default now.

    Returns
    -------
    ValidationReport
        Stored whatever the outcome: a failed validation is evidence too.
    """
    checks = installation_checks()
    pack = run_pack(cases_dir or CASES_DIR, quick=quick, real_data=real_data)
    ran_at = now or timezone.now()
    software = software_identity()
    return _store(
        user=user,
        ran_at=ran_at,
        pack=pack.to_dict(),
        checks=checks,
        software=software,
        status=_status(pack.status, checks),
        seconds=pack.seconds,
    )


@transaction.atomic
def _store(*, user, ran_at, pack: dict, checks, software: dict, status: str, seconds: float):
    year = timezone.localtime(ran_at).year
    # The year's rows are locked (PostgreSQL refuses FOR UPDATE with an aggregate, so the
    # numbers are read and the largest taken here); two first runs of a year racing for
    # seq 1 meet the unique (year, seq) constraint and the second fails: a rare command.
    seqs = (
        ValidationReport.objects.select_for_update().filter(year=year).values_list("seq", flat=True)
    )
    seq = max(seqs, default=0) + 1
    number = f"VAL-{year}-{seq:04d}"
    installation = installation_identity()
    report = {
        "format": REPORT_FORMAT,
        "number": number,
        "status": status,
        "ran_at": ran_at.astimezone(dt.UTC).isoformat(),
        "ran_by": _person(user),
        "seconds": round(seconds, 3),
        "software": software,
        "software_sha256": software_sha256(software),
        "installation": installation,
        "installation_checks": [c.to_dict() for c in checks],
        "pack": pack,
    }
    body = json.dumps(report, indent=2, ensure_ascii=False).encode()
    json_sha256 = hashlib.sha256(body).hexdigest()
    pdf = signing.sign_pdf(
        render_validation_pdf(report),
        reason=f"{number}: software validation {status}",
        location=settings.LAB_ADDRESS,
        name=_person(user) or settings.LAB_NAME,
        attachments=(
            signing.Attachment(
                name=validation_report_json_name(number),
                data=body,
                mime_type="application/json",
                description=f"Software validation report {number} (JSON)",
            ),
        ),
    )
    row = ValidationReport(
        number=number,
        year=year,
        seq=seq,
        ran_at=ran_at,
        ran_by=user,
        ran_by_name=_person(user),
        variant=pack["variant"],
        status=status,
        software_sha256=report["software_sha256"],
        software=software,
        installation=installation,
        seconds=seconds,
        report_json=body.decode(),
        json_sha256=json_sha256,
        pdf_sha256=hashlib.sha256(pdf).hexdigest(),
        signing_cert_sha256=signing.lab_certificate_sha256(),
    )
    with stored_files_guard() as created:
        row.pdf.save(f"{number}.pdf", ContentFile(pdf), save=False)
        created.append(row.pdf.name)
        row.full_clean()
        with audit_context(actor=user, reason=_("software validation %(n)s") % {"n": number}):
            row.save()
            audit_event(
                row,
                "validated",
                actor=user,
                status=status,
                json_sha256=json_sha256,
                software_sha256=row.software_sha256,
            )
    return row
