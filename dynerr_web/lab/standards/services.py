"""Writes for reference standards: register one and record a calibration certificate, by hand
or from its DCC (a run's frozen reference is ``testing.benchruns.references``;
out-of-tolerance marking and impact reviews are ``certification.services.impact``). Every
write is audited."""

from __future__ import annotations

import datetime as dt
import math

from django.core.exceptions import PermissionDenied, ValidationError
from django.core.files import File
from django.core.files.uploadedfile import UploadedFile
from django.db import transaction
from django.utils.translation import gettext as _

from dynerr_web.core import roles
from dynerr_web.core.audit import audit_context, audit_event
from dynerr_web.rawfiles.services import stored_files_guard
from dynerr_web.rawfiles.uploads import Spool

from .dcc import read_calibration_dcc
from .models import ReferenceStandard, StandardCalibration
from .selectors import bench_standards, calibration_on, standard_in_calibration

__all__ = [
    "references_in_calibration",
    "standard_calibration_import_dcc",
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
    value_deg: float | None = None,
    value_quantity: str = "",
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
        value_deg=value_deg,
        value_quantity=value_quantity,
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


@transaction.atomic
def standard_calibration_import_dcc(
    *, standard: ReferenceStandard, file: UploadedFile, user, result: str = ""
) -> StandardCalibration:
    """Record the calibration certificate of ``standard`` that its DCC states (number, issuer,
    dates, the angle result with U and k: ``dcc.read_calibration_dcc``), the DCC kept byte
    for byte under its SHA-256 like the file of a manual record, and audited like one (plus
    the event ``dcc_imported``). ``result`` is the key of the result to take when the DCC
    states several (a calibration at several points: ``dcc.DccResult.key``, listed by the
    ``dcc_ambiguous`` refusal).

    Raises
    ------
    ValidationError
        Nothing is saved. ``dcc_already_imported`` (a calibration already keeps a file with
        this SHA-256), the reader's refusals (``dcc_not_xml``, ``dcc_invalid``,
        ``dcc_too_long``, ``dcc_other_item``, ``dcc_no_due_date``, ``dcc_no_angle``,
        ``dcc_unit_not_angle``, ``dcc_list_mismatch``, ``dcc_ambiguous`` (a
        ``dcc.DccAmbiguous`` listing the results), ``dcc_no_such_result``,
        ``dcc_no_uncertainty``), then those of
        :func:`standard_calibration_record` (``due_before_calibration``, the upload's own).
    """
    _require(user, MANAGE_ROLES, _("record calibration certificates"))
    with Spool() as spool:  # the upload's own limits (size) first, and its SHA-256
        sp = spool.add(file)
        data = sp.path.read_bytes()
    same = (
        StandardCalibration.objects.filter(file_sha256=sp.sha256)
        .select_related("standard")
        .order_by("pk")
        .first()
    )
    if same is not None:
        raise ValidationError(
            _(
                "This file (SHA-256 %(h)s…) is already recorded: calibration certificate "
                "%(n)s of %(code)s."
            )
            % {
                "h": sp.sha256[:12],
                "n": same.certificate_number or same.pk,
                "code": same.standard.code,
            },
            code="dcc_already_imported",
        )
    stated = read_calibration_dcc(data, serial=standard.serial, result=result)
    cal = standard_calibration_record(
        standard=standard,
        user=user,
        due_on=stated.due_on,
        calibrated_on=stated.calibrated_on,
        certificate_number=stated.certificate_number,
        issuer=stated.issuer,
        uncertainty_deg=stated.uncertainty_deg,
        uncertainty_k=stated.uncertainty_k,
        value_deg=stated.value_deg,
        value_quantity=stated.quantity[:200],
        file=file,
    )
    audit_event(
        cal,
        "dcc_imported",
        actor=user,
        sha256=cal.file_sha256,
        quantity=stated.quantity,
        unit=stated.unit,
        coverage_probability=(
            stated.coverage_probability if math.isfinite(stated.coverage_probability) else None
        ),
        **({"result": stated.result.key} if stated.result is not None else {}),
    )
    return cal


def references_in_calibration(*, bench, on: dt.date) -> bool:
    """True when every standard in use on ``bench`` is in calibration on ``on`` (a bench with
    no registered standard: True; its own calibration dates decide)."""
    for standard in bench_standards(bench):
        if not standard_in_calibration(standard, on, calibration_on(standard, on)):
            return False
    return True
