"""Signing (issuing): password, the year's gap-free counter, the PAdES-signed PDF, the hashes."""

from __future__ import annotations

import hashlib

from django.conf import settings
from django.contrib.auth import authenticate
from django.core.exceptions import ValidationError
from django.core.files.base import ContentFile
from django.db import transaction
from django.utils import timezone
from django.utils.translation import gettext as _

from dynerr_web.certification import dcc, records, signing
from dynerr_web.certification import figures as fig
from dynerr_web.certification import pdf as pdf_mod
from dynerr_web.certification.models import (
    Certificate,
    CertificateCounter,
    ImmutableCertificateError,
)
from dynerr_web.certification.validation.selectors import validation_figures
from dynerr_web.core.audit import audit_context, audit_event, chain_head
from dynerr_web.core.events import notify
from dynerr_web.core.lockout import is_locked, lockout_message
from dynerr_web.rawfiles.services import stored_files_guard

from .common import (
    MEANING,
    SIGN_ROLES,
    SignatureRefused,
    _canonical,
    _require,
    _sha256_text,
    number_format,
)
from .freezing import _iso, _person
from .prepare import _check, _integrity_gate

# ---- sign ----------------------------------------------------------------------------------


def _check_password(user, password: str, *, certificate: Certificate, what: str) -> None:
    if is_locked(user.get_username()):
        audit_event(
            certificate, f"{what} refused", actor=user, reason=_("too many wrong passwords")
        )
        raise SignatureRefused(lockout_message())
    who = authenticate(username=user.get_username(), password=password or "")
    if who is None or who.pk != user.pk:
        # Outside the caller's transaction, so the refusal itself stays in the trail.
        audit_event(certificate, f"{what} refused", actor=user, reason=_("wrong password"))
        raise SignatureRefused(_("The password is not correct; nothing was signed."))


def record_hash(cert: Certificate) -> str:
    """SHA-256 over what the signature approves: number, run, result, figures, decision,
    tolerance, signer, time, meaning and the superseded number (canonical JSON)."""
    return _sha256_text(
        _canonical(
            {
                "number": cert.number,
                "certificate": cert.pk,
                "run": cert.run_id,
                "result_sha256": cert.figures.get("result", {}).get("content_sha256"),
                "figures_sha256": _sha256_text(_canonical(cert.figures)),
                "decision": cert.decision,
                "verdict": cert.verdict,
                "tolerance": cert.tolerance_id,
                "signer": {"id": cert.signed_by_id, "name": cert.signed_name},
                "signed_at": _iso(cert.signed_at),
                "meaning": cert.signature_meaning,
                "supersedes": cert.supersedes.number if cert.supersedes is not None else None,
            }
        )
    )


def dcc_filename(number: str) -> str:
    """The name of a certificate's DCC: embedded in its PDF and offered for download."""
    return f"{number}.dcc.xml"


def dcc_attachment(number: str, data: bytes) -> signing.Attachment:
    return signing.Attachment(
        name=dcc_filename(number),
        data=data,
        mime_type="application/xml",
        description=f"Digital Calibration Certificate (PTB DCC {dcc.DCC_VERSION}) of {number}",
    )


def _signature_hash(record_sha256: str, pdf_sha256: str) -> str:
    return _sha256_text(record_sha256 + pdf_sha256)


def _next_number(year: int) -> tuple[int, str]:
    """Advance the year's counter under a row lock (concurrent signers queue here)."""
    # get_or_create (its own savepoint; a concurrent first signer's row is waited for and
    # then read) rather than a bulk INSERT … ON CONFLICT: a new year's counter is saved, so it
    # is in the audit trail like every other row (core.capture finds bulk writes).
    CertificateCounter.objects.get_or_create(year=year, defaults={"last": 0})
    counter = CertificateCounter.objects.select_for_update().get(year=year)
    counter.last += 1
    counter.save(update_fields=["last"])
    return counter.last, number_format(year, counter.last)


def certificate_sign(
    *, certificate: Certificate, signer, password: str, now=None, function: str = ""
) -> Certificate:
    """Review and sign a draft: it becomes an issued certificate with a number and a PDF.

    Parameters
    ----------
    certificate : Certificate
        A draft.
    signer : User
        A QA lead who did not prepare the draft.
    password : str
        The signer's password, re-entered: the act of signing (checked with
        ``django.contrib.auth.authenticate``).
    now : datetime, optional
        Signing time (tests); default now.
    function : str
        The signatory's function printed under the signature (ISO/IEC 17025 §7.8.2.1 o);
        default the signer's role ("QA lead").

    Returns
    -------
    Certificate
        Issued, with ``number``, ``pdf``, ``pdf_sha256``, ``record_sha256`` and
        ``signature_hash``.

    Raises
    ------
    SignatureRefused
        Wrong password, or the signer prepared the draft.
    PermissionDenied
        The signer is not a QA lead.
    CertificationError
        A condition no longer holds.
    ValidationError
        ``dcc_invalid``: the certificate's DCC does not validate against the DCC schema
        (nothing is issued, the refusal is audited).
    """
    _require(signer, SIGN_ROLES, _("sign certificates"))
    _check_password(signer, password, certificate=certificate, what="signature")
    issue_refusal = records.issue_refusal()
    if issue_refusal is not None:
        raise ValidationError(issue_refusal, code="site_url_default")
    _integrity_gate(certificate.run, certificate.tolerance, draft=certificate)
    dcc.dcc_schema()  # built once per process, before the counter row is locked
    try:
        return _sign(
            certificate_id=certificate.pk,
            signer=signer,
            now=now or timezone.now(),
            function=records.signatory_function(signer, function),
        )
    except ValidationError as exc:
        if getattr(exc, "code", None) == dcc.DCC_INVALID:
            # Outside the rolled-back transaction, so the refusal stays in the trail.
            audit_event(certificate, "signature refused", actor=signer, reason=exc.messages[0])
        raise


@transaction.atomic
def _sign(*, certificate_id: int, signer, now, function: str = "") -> Certificate:
    cert = Certificate.objects.select_for_update().get(pk=certificate_id)
    if cert.state != Certificate.State.DRAFT:
        raise ImmutableCertificateError(
            _("Certificate %(n)s is %(s)s, not a draft.")
            % {"n": cert.number or cert.pk, "s": cert.get_state_display()}
        )
    if cert.prepared_by_id == signer.pk:
        raise SignatureRefused(
            _("The reviewer who signs must not be the one who prepared the certificate.")
        )
    cert = Certificate.objects.select_related(
        "run__device__device_model",
        "run__bench",
        "run__program",
        "run__profile",
        "run__result",
        "tolerance",
        "prepared_by",
        "supersedes",
    ).get(pk=certificate_id)
    _check(cert.run, cert.tolerance, draft=cert)
    year = timezone.localtime(now).year
    seq, number = _next_number(year)
    cert.number, cert.year, cert.seq = number, year, seq
    cert.signed_by, cert.signed_name = signer, _person(signer)
    cert.signed_at = cert.issued_at = now
    cert.signature_meaning = MEANING
    # The audit chain's head, printed and signed: a later truncation of the trail is found by
    # comparing with it (core.audit.published_heads).
    signing_items = records.signing_figures(function=function)
    figures = fig.CertificateFigures.from_dict(cert.figures).signed(
        audit_head=chain_head(),
        signatory=fig.Signatory.from_dict(signing_items["signatory"]),
        accreditation=fig.Accreditation.from_dict(signing_items["accreditation"]),
        signature=fig.SignatureLevel.from_dict(signing_items["signature"]),
        # The software validation report in force (number "" when none: the certificate
        # says so; issue is not blocked, ISO/IEC 17025 §7.11 is the lab's to keep).
        validation=fig.SoftwareValidation.from_dict(validation_figures()),
    )
    cert.figures = figures.to_dict()
    cert.record_sha256 = record_hash(cert)
    # The DCC, from the record just frozen: one that the schema refuses stops the issue here
    # (the transaction, and so the number, is rolled back).
    dcc_data = dcc.dcc_xml(cert)
    dcc.validate_dcc(dcc_data, number=number)
    sup = cert.supersedes
    data = pdf_mod.render_certificate_pdf(
        number=number,
        figures=figures,
        decision=cert.decision,
        signature={
            "prepared_by": _person(cert.prepared_by),
            "prepared_at": _iso(cert.prepared_at),
            "signed_name": cert.signed_name,
            "signed_at": _iso(now),
            "meaning": MEANING,
            "record_sha256": cert.record_sha256,
            "issued_on": timezone.localdate(now).isoformat(),
            "function": function,
        },
        verify_url=cert.verify_url(),
        supersedes=None
        if sup is None
        else {
            "number": sup.number,
            "revoked_at": _iso(sup.revoked_at),
            "reason": sup.revoke_reason,
        },
    )
    signed = signing.sign_pdf(
        data,
        reason=f"{number}: {MEANING} by {cert.signed_name}",
        location=settings.LAB_ADDRESS,
        name=cert.signed_name,
        attachments=(dcc_attachment(number, dcc_data),),
    )
    cert.pdf_sha256 = hashlib.sha256(signed).hexdigest()
    cert.signature_hash = _signature_hash(cert.record_sha256, cert.pdf_sha256)
    cert.signing_cert_sha256 = signing.lab_certificate_sha256()
    cert.content_mac = cert.expected_mac()
    cert.state = Certificate.State.ISSUED
    cert.state_mac = cert.expected_state_mac()
    # A failure after the file was written must not leave it behind.
    with stored_files_guard() as created:
        cert.pdf.save(f"{number}.pdf", ContentFile(signed), save=False)
        created.append(cert.pdf.name)
        cert.full_clean()
        with audit_context(actor=signer, reason=_("certificate signed: %(m)s") % {"m": MEANING}):
            cert.save()
            audit_event(
                cert,
                "signed",
                actor=signer,
                meaning=MEANING,
                number=number,
                pdf_sha256=cert.pdf_sha256,
                signature_hash=cert.signature_hash,
            )
            notify("certificate.issued", cert)
    return cert
