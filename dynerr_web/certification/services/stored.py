"""Reading the stored PDF and its DCC, and the integrity of a certificate's record and
standing (MACs)."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

from django.core.exceptions import ValidationError
from django.utils.translation import gettext as _

from dynerr_web.certification import dcc, signing
from dynerr_web.certification.models import (
    Certificate,
)
from dynerr_web.core.audit import audit_event
from dynerr_web.rawfiles.integrity import MESSAGES, IntegrityCheck, IntegrityFailure, audit_failure

from .sign import _signature_hash, dcc_filename, record_hash

# ---- reading the stored PDF ----------------------------------------------------------------


def certificate_pdf_open(*, certificate: Certificate, user, via: str = "web"):
    """Open the issued PDF (binary) and record the download in the audit trail.

    Raises
    ------
    IntegrityFailure
        The certificate's record does not match its MAC (``certificate_mac_mismatch``: it
        was rewritten without the key), or its standing does not match its state MAC
        (``certificate_state_mac_mismatch``: revoked, un-revoked or its reason rewritten
        without the key); nothing is served and the failure is audited.
    """
    if not certificate.is_final or not certificate.pdf:
        raise ValidationError(_("A draft has no PDF yet."), code="no_pdf")
    check = certificate_mac_failure(certificate)
    if check is not None:
        raise IntegrityFailure(check)
    fh = certificate.pdf.open("rb")
    audit_event(certificate, "download", actor=user, via=via, sha256=certificate.pdf_sha256)
    return fh


def certificate_dcc(*, certificate: Certificate, user, via: str = "web") -> bytes:
    """The certificate's DCC (XML), and the download recorded in the audit trail.

    The DCC embedded in the signed PDF when it has one (the bytes the signature covers; the
    stored PDF must match its SHA-256), else — a certificate issued before DCCs were
    embedded — one built from its frozen record (:func:`..dcc.dcc_xml`).

    Raises
    ------
    ValidationError
        ``no_pdf``: a draft.
    IntegrityFailure
        As :func:`certificate_pdf_open` (the record or standing MAC fails), or the stored
        PDF no longer matches its SHA-256 (``certificate_hash_mismatch``).
    """
    if not certificate.is_final or not certificate.pdf:
        raise ValidationError(_("A draft has no DCC yet."), code="no_pdf")
    check = certificate_mac_failure(certificate)
    if check is not None:
        raise IntegrityFailure(check)
    with certificate.pdf.open("rb") as fh:
        pdf = fh.read()
    if hashlib.sha256(pdf).hexdigest() != certificate.pdf_sha256:
        check = IntegrityCheck(
            False,
            CERTIFICATE_HASH_MISMATCH,
            "certificates.certificate",
            str(certificate.pk),
            expected=certificate.pdf_sha256,
            actual="pdf",
            text=f"certificate {certificate.number} ({certificate.pk}): the stored PDF does "
            "not match its SHA-256",
        )
        audit_failure(certificate, check)
        raise IntegrityFailure(check)
    data = signing.attachments_of(pdf).get(dcc_filename(certificate.number or ""))
    embedded = data is not None
    if data is None:
        data = dcc.dcc_xml(certificate)
    audit_event(
        certificate,
        "download",
        actor=user,
        via=via,
        what="dcc",
        embedded=embedded,
        sha256=hashlib.sha256(data).hexdigest(),
    )
    return data


CERTIFICATE_MAC_MISMATCH = "certificate_mac_mismatch"
CERTIFICATE_HASH_MISMATCH = "certificate_hash_mismatch"
CERTIFICATE_STATE_MAC_MISMATCH = "certificate_state_mac_mismatch"


def _certificate_label(check: IntegrityCheck) -> str:
    """The certificate's number as its reader knows it (``DE-2026-000123``), else its record key."""
    number = (
        Certificate.objects.filter(pk=check.object_pk).values_list("number", flat=True).first()
        if str(check.object_pk).isdigit()
        else None
    )
    return number or _("record %(pk)s") % {"pk": check.object_pk}


def _certificate_mac_changed(check: IntegrityCheck) -> str:
    return _(
        "Certificate %(n)s was changed in the database: its record, PDF and signature "
        "hashes do not carry the lab's key (rewritten with recomputed hashes). Do not rely "
        "on it; tell the quality manager."
    ) % {"n": _certificate_label(check)}


def _certificate_hash_changed(check: IntegrityCheck) -> str:
    return _(
        "Certificate %(n)s no longer matches its hashes (%(what)s). Do not rely on it; "
        "tell the quality manager."
    ) % {"n": _certificate_label(check), "what": check.actual}


def _certificate_state_mac_changed(check: IntegrityCheck) -> str:
    return _(
        "Certificate %(n)s: its standing (issued or revoked, when, by whom and why) "
        "was changed in the database and does not carry the lab's key. Do not rely on it, "
        'neither on "valid" nor on "revoked"; tell the quality manager.'
    ) % {"n": _certificate_label(check)}


MESSAGES[CERTIFICATE_MAC_MISMATCH] = _certificate_mac_changed
MESSAGES[CERTIFICATE_HASH_MISMATCH] = _certificate_hash_changed
MESSAGES[CERTIFICATE_STATE_MAC_MISMATCH] = _certificate_state_mac_changed


def _mac_check(cert: Certificate) -> IntegrityCheck:
    return IntegrityCheck(
        False,
        CERTIFICATE_MAC_MISMATCH,
        "certificates.certificate",
        str(cert.pk),
        expected=cert.record_sha256,
        actual=cert.content_mac or "(no MAC)",
        text=f"certificate {cert.number} ({cert.pk}): its number and record, PDF and "
        "signature hashes do not match its MAC (rewritten without the key)",
    )


def _state_mac_check(cert: Certificate) -> IntegrityCheck:
    at = "" if cert.revoked_at is None else cert.revoked_at.isoformat()
    return IntegrityCheck(
        False,
        CERTIFICATE_STATE_MAC_MISMATCH,
        "certificates.certificate",
        str(cert.pk),
        expected=cert.state_mac or "(no MAC)",
        # The MAC the stored standing calls for: one audit event per tampered standing.
        actual=cert.expected_state_mac(),
        text=f"certificate {cert.number} ({cert.pk}): its standing (state {cert.state}, "
        f"revoked_at {at or '-'}, revoked_by {cert.revoked_by_id or '-'}, reason "
        f"{cert.revoke_reason!r}) does not match its state MAC (changed without the key)",
    )


def certificate_mac_failure(certificate: Certificate, *, audit: bool = True):
    """The first of the certificate's two MACs that fails (record, then standing), audited;
    ``None`` when both hold. Cheap (no file is read): for the public verification page and
    the PDF download."""
    if not certificate.mac_ok():
        check = _mac_check(certificate)
    elif not certificate.state_mac_ok():
        check = _state_mac_check(certificate)
    else:
        return None
    if audit:
        audit_failure(certificate, check)
    return check


@dataclass(frozen=True)
class Integrity:
    """Whether a certificate's stored record still agrees with itself and with its MAC."""

    pdf_matches: bool
    record_matches: bool
    signature_matches: bool
    mac_matches: bool = True
    state_matches: bool = True

    @property
    def ok(self) -> bool:
        return (
            self.pdf_matches
            and self.record_matches
            and self.signature_matches
            and self.mac_matches
            and self.state_matches
        )


def certificate_integrity(certificate: Certificate, *, audit: bool = True) -> Integrity:
    """Recompute the stored PDF's SHA-256, the record hash and the signature hash, and
    check the record's MAC and the standing's MAC; a failure is audited (once per
    certificate and code)."""
    if not certificate.is_final:
        return Integrity(False, False, False, False, False)
    try:
        with certificate.pdf.open("rb") as fh:
            digest = hashlib.file_digest(fh, "sha256").hexdigest()
    except (OSError, ValueError):
        digest = ""
    rec = record_hash(certificate)
    result = Integrity(
        pdf_matches=digest == certificate.pdf_sha256,
        record_matches=rec == certificate.record_sha256,
        signature_matches=_signature_hash(rec, certificate.pdf_sha256)
        == certificate.signature_hash,
        mac_matches=certificate.mac_ok(),
        state_matches=certificate.state_mac_ok(),
    )
    if audit and not result.state_matches:
        audit_failure(certificate, _state_mac_check(certificate))
    if audit and not result.mac_matches:
        audit_failure(certificate, _mac_check(certificate))
    elif audit and not (result.pdf_matches and result.record_matches and result.signature_matches):
        what = [
            name
            for name, ok in (
                ("pdf", result.pdf_matches),
                ("record", result.record_matches),
                ("signature", result.signature_matches),
            )
            if not ok
        ]
        audit_failure(
            certificate,
            IntegrityCheck(
                False,
                CERTIFICATE_HASH_MISMATCH,
                "certificates.certificate",
                str(certificate.pk),
                expected=certificate.record_sha256,
                actual=", ".join(what),
                text=f"certificate {certificate.number} ({certificate.pk}): "
                f"{', '.join(what)} hash(es) do not recompute",
            ),
        )
    return result
