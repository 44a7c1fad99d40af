"""Preparing a draft (conditions, integrity, frozen figures and decision), updating, discarding."""

from __future__ import annotations

from django.core.exceptions import ValidationError
from django.db import transaction
from django.utils.translation import gettext as _

from dynerr_web.certification import decision as rules
from dynerr_web.certification.models import (
    Certificate,
    ImmutableCertificateError,
    Tolerance,
)
from dynerr_web.certification.selectors import certification_conditions
from dynerr_web.core.audit import audit_context
from dynerr_web.core.events import notify
from dynerr_web.testing.benchruns import integrity
from dynerr_web.testing.benchruns.models import BenchRun

from .common import PREPARE_ROLES, CertificationError, _require
from .freezing import _freeze_figures

# ---- prepare -------------------------------------------------------------------------------


def _check(run: BenchRun, tolerance: Tolerance, draft: Certificate | None = None) -> None:
    conditions = certification_conditions(run=run, tolerance=tolerance, draft=draft)
    if not all(c.ok for c in conditions):
        raise CertificationError(conditions)


def _integrity_gate(
    run: BenchRun, tolerance: Tolerance | None, draft: Certificate | None = None
) -> None:
    """Refuse a run whose result or raw files fail their hash, *before* the transaction.

    The failure's audit entry is written here, outside the service's transaction, so the
    refusal (which rolls that transaction back) does not take the entry with it.
    """
    run = (
        BenchRun.objects.select_related("result", "bench", "device")
        .prefetch_related("file_links__raw_file")
        .get(pk=run.pk)
    )
    if integrity.check_run(run):
        raise CertificationError(
            certification_conditions(run=run, tolerance=tolerance, draft=draft)
        )


def certificate_prepare(
    *,
    run: BenchRun,
    tolerance: Tolerance,
    prepared_by,
    remarks: str = "",
    supersedes: Certificate | None = None,
) -> Certificate:
    """Prepare a draft certificate (see :func:`_prepare`); a tampered run is refused first."""
    _require(prepared_by, PREPARE_ROLES, _("prepare certificates"))
    _integrity_gate(run, tolerance)
    return _prepare(
        run=run,
        tolerance=tolerance,
        prepared_by=prepared_by,
        remarks=remarks,
        supersedes=supersedes,
    )


@transaction.atomic
def _prepare(
    *,
    run: BenchRun,
    tolerance: Tolerance,
    prepared_by,
    remarks: str = "",
    supersedes: Certificate | None = None,
) -> Certificate:
    """Prepare a draft certificate: conditions checked, figures and decision frozen.

    Parameters
    ----------
    run : BenchRun
        A finished run.
    tolerance : Tolerance
        Of the run's device model and profile, fixed before the run was recorded.
    prepared_by : User
        A QA operator or lead.
    remarks : str
        Printed nowhere; kept with the draft for the reviewer.
    supersedes : Certificate, optional
        A revoked certificate this one replaces (of the same device, not yet replaced).

    Raises
    ------
    CertificationError
        A condition fails (the exception lists them).
    PermissionDenied
        ``prepared_by`` holds no QA role.
    """
    _require(prepared_by, PREPARE_ROLES, _("prepare certificates"))
    run = BenchRun.objects.select_for_update().get(pk=run.pk)  # one draft per run at a time
    run = (
        BenchRun.objects.select_related(
            "device__device_model__device_type",
            "device__batch",
            "bench",
            "program__profile",
            "profile",
            "operator",
            "result",
        )
        .prefetch_related("file_links__raw_file")
        .get(pk=run.pk)
    )
    if supersedes is not None:
        supersedes = Certificate.objects.select_for_update().get(pk=supersedes.pk)
        if supersedes.state != Certificate.State.REVOKED:
            raise ValidationError(
                _("Only a revoked certificate can be replaced; revoke %(n)s first.")
                % {"n": supersedes.number},
                code="not_revoked",
            )
        if (
            Certificate.objects.filter(supersedes=supersedes)
            .exclude(state=Certificate.State.DISCARDED)
            .exists()
        ):
            raise ValidationError(
                _("Certificate %(n)s already has a replacement.") % {"n": supersedes.number},
                code="already_replaced",
            )
        if supersedes.run.device_id != run.device_id:
            raise ValidationError(
                _("A replacement must be for the same device as %(n)s.") % {"n": supersedes.number},
                code="replacement_other_device",
            )
        # A discarded replacement draft keeps the one-to-one link: free it for the new one.
        for old in Certificate.objects.filter(
            supersedes=supersedes, state=Certificate.State.DISCARDED
        ):
            old.supersedes = None
            with audit_context(actor=prepared_by, reason=_("replacement prepared anew")):
                old.save(update_fields=["supersedes"])
    _check(run, tolerance)
    result = run.result
    figures = _freeze_figures(run, tolerance, result).to_dict()
    decision = rules.decide_frozen(tolerance, result, figures)
    cert = Certificate(
        run=run,
        tolerance=tolerance,
        state=Certificate.State.DRAFT,
        verdict=decision["verdict"],
        decision=decision,
        figures=figures,
        remarks=remarks,
        prepared_by=prepared_by,
        supersedes=supersedes,
    )
    cert.full_clean()
    with audit_context(actor=prepared_by, reason=_("certificate prepared")):
        cert.save()
    notify("certificate.draft", cert)
    return cert


@transaction.atomic
def certificate_update(*, certificate: Certificate, actor, remarks: str) -> Certificate:
    """Change a draft's remarks. An issued or revoked certificate is refused."""
    cert = Certificate.objects.select_for_update().get(pk=certificate.pk)
    if cert.state != Certificate.State.DRAFT:
        raise ImmutableCertificateError(
            _(
                "Certificate %(n)s is %(s)s and cannot be changed; revoke it and issue a "
                "replacement."
            )
            % {"n": cert.number or cert.pk, "s": cert.get_state_display()}
        )
    _require(actor, PREPARE_ROLES, _("edit certificates"))
    cert.remarks = remarks
    cert.full_clean()
    with audit_context(actor=actor):
        cert.save(update_fields=["remarks"])
    return cert


@transaction.atomic
def certificate_discard(*, certificate: Certificate, actor, reason: str) -> Certificate:
    """Set a draft aside (it never had a number, so numbering stays gap-free)."""
    _require(actor, PREPARE_ROLES, _("discard drafts"))
    cert = Certificate.objects.select_for_update().get(pk=certificate.pk)
    if cert.state != Certificate.State.DRAFT:
        raise ImmutableCertificateError(
            _("Only a draft can be discarded; %(n)s is %(s)s.")
            % {"n": cert.number or cert.pk, "s": cert.get_state_display()}
        )
    if not reason.strip():
        raise ValidationError(_("Say why the draft is discarded."), code="reason_required")
    cert.state = Certificate.State.DISCARDED
    with audit_context(actor=actor, reason=reason):
        cert.save(update_fields=["state"])
    return cert
