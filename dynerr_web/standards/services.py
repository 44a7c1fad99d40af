"""Writes for reference standards: register, record a calibration certificate, freeze a run's
reference at test time, mark a reference out of tolerance and record the impact review of each
certificate it supported. Every write is audited (the standards app is an audited app)."""

from __future__ import annotations

import datetime as dt

from django.contrib.auth import authenticate
from django.core.exceptions import PermissionDenied, ValidationError
from django.core.files import File
from django.db import transaction
from django.utils import timezone
from django.utils.translation import gettext as _

from dynerr_web.certificates.services import certificate_revoke
from dynerr_web.certificates.standing import notify_standing_changed
from dynerr_web.core import roles
from dynerr_web.core.audit import audit_context, audit_event
from dynerr_web.core.lockout import is_locked, lockout_message
from dynerr_web.rawfiles.services import stored_files_guard
from dynerr_web.rawfiles.uploads import Spool

from .models import ImpactReview, ReferenceStandard, RunReference, StandardCalibration
from .selectors import bench_standards, calibration_on, impact_of, standard_in_calibration

__all__ = [
    "impact_review_record",
    "references_in_calibration",
    "run_references_freeze",
    "standard_calibration_record",
    "standard_create",
    "standard_mark_out_of_tolerance",
]

MANAGE_ROLES = roles.LEADS
REVIEW_ROLES = (roles.QA_LEAD,)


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
    # The last good calibration bounds the period a finding out of tolerance affects.
    notify_standing_changed(run_ids=_runs_of(standard))
    return cal


def _runs_of(standard: ReferenceStandard) -> list[int]:
    return list(RunReference.objects.filter(standard=standard).values_list("run_id", flat=True))


def references_in_calibration(*, bench, on: dt.date) -> bool:
    """True when every standard in use on ``bench`` is in calibration on ``on`` (a bench with
    no registered standard: True; its own calibration dates decide)."""
    for standard in bench_standards(bench):
        if not standard_in_calibration(standard, on, calibration_on(standard, on)):
            return False
    return True


def run_references_freeze(*, run) -> list[RunReference]:
    """Link ``run`` to each standard in use on its bench and the calibration certificate valid
    on its test date (inside the caller's transaction, when the run is created). The link is
    never changed afterwards: a later certificate does not rewrite the past."""
    on = timezone.localdate(run.tested_at)
    links = []
    for standard in bench_standards(run.bench):
        cal = calibration_on(standard, on)
        link = RunReference(
            run=run,
            standard=standard,
            calibration=cal,
            in_calibration=standard_in_calibration(standard, on, cal),
        )
        link.save()
        links.append(link)
    return links


@transaction.atomic
def standard_mark_out_of_tolerance(
    *, standard: ReferenceStandard, since: dt.date, reason: str, user
) -> ReferenceStandard:
    """Record that ``standard`` was found out of tolerance and has been since ``since`` (QA
    lead or admin): its runs since the last good calibration then need an impact review.

    Raises
    ------
    ValidationError
        Codes ``reason_required``, ``future_date``.
    """
    _require(user, MANAGE_ROLES, _("mark reference standards out of tolerance"))
    if not (reason or "").strip():
        raise ValidationError(
            {
                "reason": ValidationError(
                    _("Say how the reference was found out of tolerance."), code="reason_required"
                )
            }
        )
    if since > timezone.localdate():
        raise ValidationError(
            {"since": ValidationError(_("The date cannot be in the future."), code="future_date")}
        )
    standard = ReferenceStandard.objects.select_for_update().get(pk=standard.pk)
    standard.out_of_tolerance_since = since
    standard.out_of_tolerance_reason = reason.strip()
    standard.out_of_tolerance_marked_by = user
    standard.out_of_tolerance_marked_at = timezone.now()
    with audit_context(actor=user, reason=reason.strip()):
        standard.save()
        audit_event(
            standard,
            "found out of tolerance",
            actor=user,
            since=since.isoformat(),
            runs=len(impact_of(standard).links),
        )
    notify_standing_changed(run_ids=_runs_of(standard))
    return standard


def _check_password(user, password: str, *, standard: ReferenceStandard) -> None:
    if is_locked(user.get_username()):
        audit_event(
            standard, "impact review refused", actor=user, reason=_("too many wrong passwords")
        )
        raise ValidationError(lockout_message(), code="locked")
    who = authenticate(username=user.get_username(), password=password or "")
    if who is None or who.pk != user.pk:
        # Outside any transaction: the refusal stays in the trail.
        audit_event(standard, "impact review refused", actor=user, reason=_("wrong password"))
        raise ValidationError(
            _("The password is not correct; nothing was signed."), code="wrong_password"
        )


def impact_review_record(
    *, standard: ReferenceStandard, certificate, decision: str, reason: str, reviewer, password: str
) -> ImpactReview:
    """Record and sign the impact review of one certificate ``standard`` supported while out of
    tolerance (QA lead, password re-entered like a certificate signature). ``revoke`` revokes
    the certificate in the same act (:func:`certificate_revoke`, same password and reason).

    Raises
    ------
    ValidationError
        Codes ``not_out_of_tolerance``, ``not_affected``, ``already_reviewed``,
        ``reason_required``, ``bad_decision``, ``wrong_password``, ``locked``.
    """
    _require(reviewer, REVIEW_ROLES, _("record impact reviews"))
    standard = ReferenceStandard.objects.get(pk=standard.pk)  # the marking as stored
    if decision not in ImpactReview.Decision.values:
        raise ValidationError(
            {"decision": ValidationError(_("Choose a decision."), code="bad_decision")}
        )
    if not (reason or "").strip():
        raise ValidationError(
            {
                "reason": ValidationError(
                    _("An impact review needs its reason."), code="reason_required"
                )
            }
        )
    if standard.out_of_tolerance_since is None:
        raise ValidationError(
            _("This reference is not marked out of tolerance."), code="not_out_of_tolerance"
        )
    if certificate.pk not in {c.pk for c in impact_of(standard).certificates}:
        raise ValidationError(
            _("This certificate was not supported by the reference in the affected period."),
            code="not_affected",
        )
    _check_password(reviewer, password, standard=standard)
    if decision == ImpactReview.Decision.REVOKE and certificate.state == certificate.State.ISSUED:
        reason_text = _("Reference %(code)s out of tolerance since %(d)s: %(r)s") % {
            "code": standard.code,
            "d": standard.out_of_tolerance_since.isoformat(),
            "r": reason.strip(),
        }
        with transaction.atomic():
            certificate_revoke(
                certificate=certificate, actor=reviewer, password=password, reason=reason_text
            )
            return _review_save(standard, certificate, decision, reason, reviewer)
    with transaction.atomic():
        return _review_save(standard, certificate, decision, reason, reviewer)


def _review_save(standard, certificate, decision, reason, reviewer) -> ImpactReview:
    if ImpactReview.objects.filter(
        standard=standard,
        certificate=certificate,
        out_of_tolerance_since=standard.out_of_tolerance_since,
    ).exists():
        raise ValidationError(
            _("This certificate has already been reviewed."), code="already_reviewed"
        )
    review = ImpactReview(
        standard=standard,
        certificate=certificate,
        out_of_tolerance_since=standard.out_of_tolerance_since,
        decision=decision,
        reason=reason.strip(),
        reviewer=reviewer,
        signed_name=reviewer.get_full_name() or reviewer.get_username(),
        signed_at=timezone.now(),
    )
    with audit_context(actor=reviewer, reason=reason.strip()):
        review.full_clean()
        review.save()
        audit_event(
            certificate,
            "impact review signed",
            actor=reviewer,
            decision=decision,
            standard=standard.code,
            out_of_tolerance_since=standard.out_of_tolerance_since.isoformat(),
        )
    return review
