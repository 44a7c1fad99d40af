"""Revoking an issued certificate with a reason (ISO/IEC 17025 §7.8.8)."""

from __future__ import annotations

from django.core.exceptions import ValidationError
from django.db import transaction
from django.utils import timezone
from django.utils.translation import gettext as _

from dynerr_web.certification.models import (
    Certificate,
    ImmutableCertificateError,
)
from dynerr_web.core.audit import audit_context, audit_event
from dynerr_web.core.events import notify

from .common import REVOKE_ROLES, _require
from .prepare import certificate_prepare
from .sign import _check_password

# ---- revoke --------------------------------------------------------------------------------


def certificate_revoke(
    *,
    certificate: Certificate,
    actor,
    password: str,
    reason: str,
    prepare_replacement: bool = False,
    replacement_tolerance=None,
    replacement_run=None,
) -> tuple[Certificate, Certificate | None]:
    """Revoke an issued certificate (QA lead, password re-entered, reason required).

    With ``prepare_replacement`` a draft naming it is prepared in the same transaction, for
    ``replacement_run`` (default: the same run) against ``replacement_tolerance`` (default:
    the same tolerance); it is signed like any draft and gets a new number.

    Returns
    -------
    (revoked, replacement draft or None)
    """
    _require(actor, REVOKE_ROLES, _("revoke certificates"))
    if not (reason or "").strip():
        raise ValidationError(_("A revocation needs its reason."), code="reason_required")
    _check_password(actor, password, certificate=certificate, what="revocation")
    return _revoke(
        certificate_id=certificate.pk,
        actor=actor,
        reason=reason.strip(),
        prepare_replacement=prepare_replacement,
        replacement_tolerance=replacement_tolerance,
        replacement_run=replacement_run,
    )


@transaction.atomic
def _revoke(
    *, certificate_id, actor, reason, prepare_replacement, replacement_tolerance, replacement_run
):
    cert = Certificate.objects.select_for_update().get(pk=certificate_id)
    if cert.state != Certificate.State.ISSUED:
        raise ImmutableCertificateError(
            _("Only an issued certificate can be revoked; %(n)s is %(s)s.")
            % {"n": cert.number or cert.pk, "s": cert.get_state_display()}
        )
    cert.state = Certificate.State.REVOKED
    cert.revoked_at = timezone.now()
    cert.revoked_by = actor
    cert.revoke_reason = reason
    # The new standing under the key (the triggers let a revocation change only these).
    cert.state_mac = cert.expected_state_mac()
    with audit_context(actor=actor, reason=reason):
        cert.save(update_fields=["state", "revoked_at", "revoked_by", "revoke_reason", "state_mac"])
        audit_event(cert, "revoked", actor=actor, number=cert.number)
        notify("certificate.revoked", cert)
    replacement = None
    if prepare_replacement:
        replacement = certificate_prepare(
            run=replacement_run or cert.run,
            tolerance=replacement_tolerance or cert.tolerance,
            prepared_by=actor,
            supersedes=cert,
            remarks=_("Replaces %(n)s: %(r)s") % {"n": cert.number, "r": reason},
        )
    return cert, replacement
