"""Writes for reference standards: register one and record a calibration certificate (a run's
frozen reference is ``testing.benchruns.references``; out-of-tolerance marking and impact
reviews are ``certification.services.impact``). Every write is audited."""

from __future__ import annotations

import datetime as dt

from django.core.exceptions import PermissionDenied, ValidationError
from django.core.files import File
from django.db import transaction
from django.utils.translation import gettext as _

from dynerr_web.core import roles
from dynerr_web.core.audit import audit_context
from dynerr_web.rawfiles.services import stored_files_guard
from dynerr_web.rawfiles.uploads import Spool

from .models import ReferenceStandard, StandardCalibration
from .selectors import bench_standards, calibration_on, standard_in_calibration

__all__ = [
    "references_in_calibration",
    "standard_calibration_record",
    "standard_create",
]

MANAGE_ROLES = roles.LEADS


def _require(user, allowed, what: str) -> None:
    if not roles.has_role(user, allowed):
        raise PermissionDenied(_("Your role does not allow you to %(what)s.") % {"what": what})


@transaction.atomic
def standard_create(
    *,
    code: str,
    name: str,
    serial: str = "",
    manufacturer: str = "",
    model_name: str = "",
    kind: str = ReferenceStandard.Kind.BENCH_REFERENCE,
    bench=None,
    user,
) -> ReferenceStandard:
    """Register a measuring instrument (QA lead or admin)."""
    _require(user, MANAGE_ROLES, _("register reference standards"))
    standard = ReferenceStandard(
        code=code,
        name=name,
        serial=serial,
        manufacturer=manufacturer,
        model_name=model_name,
        kind=kind,
        bench=bench,
    )
    with audit_context(actor=user):
        standard.full_clean()
        standard.save()
    return standard


def standard_calibration_record(
    *,
    standard: ReferenceStandard,
    due_on: dt.date,
    user,
    calibrated_on: dt.date | None = None,
    certificate_number: str = "",
    issuer: str = "",
    uncertainty_deg: float | None = None,
    uncertainty_k: float = 2.0,
    file=None,
) -> StandardCalibration:
    """Record a calibration certificate of ``standard``; ``file`` (the certificate's scan or
    PDF) is kept byte for byte under its SHA-256 like a raw log.

    Raises
    ------
    ValidationError
        Codes ``due_before_calibration``, ``negative``, ``not_positive``, or the upload's own
        refusals (empty, too large).
    """
    _require(user, MANAGE_ROLES, _("record calibration certificates"))
    errors = {}
    if calibrated_on and due_on < calibrated_on:
        errors["due_on"] = ValidationError(
            _("Calibration cannot fall due before it was done."), code="due_before_calibration"
        )
    if uncertainty_deg is not None and uncertainty_deg < 0:
        errors["uncertainty_deg"] = ValidationError(_("Must not be negative."), code="negative")
    if uncertainty_k is None or uncertainty_k <= 0:
        errors["uncertainty_k"] = ValidationError(_("Must be positive."), code="not_positive")
    if errors:
        raise ValidationError(errors)
    cal = StandardCalibration(
        standard=standard,
        due_on=due_on,
        calibrated_on=calibrated_on,
        certificate_number=certificate_number,
        issuer=issuer,
        uncertainty_deg=uncertainty_deg,
        uncertainty_k=uncertainty_k,
        recorded_by=user,
    )
    with Spool() as spool:
        sp = spool.add(file) if file is not None else None
        with stored_files_guard() as created, audit_context(actor=user):
            if sp is not None:
                cal.file_sha256, cal.file_size, cal.file_name = sp.sha256, sp.size, sp.name
                with sp.path.open("rb") as fh:
                    cal.file.save(sp.name, File(fh, name=sp.name), save=False)
                created.append(cal.file.name)
            cal.full_clean()  # a refusal rolls back and the guard removes the stored file
            cal.save()
    return cal


def references_in_calibration(*, bench, on: dt.date) -> bool:
    """True when every standard in use on ``bench`` is in calibration on ``on`` (a bench with
    no registered standard: True; its own calibration dates decide)."""
    for standard in bench_standards(bench):
        if not standard_in_calibration(standard, on, calibration_on(standard, on)):
            return False
    return True
