"""Reverse traceability (ISO/IEC 17025 §7.10): mark a reference standard out of tolerance and
record the signed impact review of each certificate it supported."""

from __future__ import annotations

import datetime as dt

from django.contrib.auth import authenticate
from django.core.exceptions import PermissionDenied, ValidationError
from django.db import transaction
from django.utils import timezone
from django.utils.translation import gettext as _

from dynerr_web.core import roles
from dynerr_web.core.audit import audit_context, audit_event
from dynerr_web.core.lockout import is_locked, lockout_message
from dynerr_web.lab.standards.models import ReferenceStandard
from dynerr_web.lab.standards.services import MANAGE_ROLES

from ..impact import impact_of
from ..models import ImpactReview
from .revoke import certificate_revoke

__all__ = ["REVIEW_ROLES", "impact_review_record", "standard_mark_out_of_tolerance"]

REVIEW_ROLES = (roles.QA_LEAD,)


def _require(user, allowed, what: str) -> None:
    if not roles.has_role(user, allowed):
        raise PermissionDenied(_("Your role does not allow you to %(what)s.") % {"what": what})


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
