"""Writes for tolerances and certificates: prepare, sign (issue), revoke, discard.

* A QA operator (or lead) **prepares** a draft for a finished run against a tolerance: the
  conditions of :func:`~.selectors.certification_conditions` must hold, and every figure the
  certificate will print is frozen into the draft together with the decision
  (:mod:`.decision`). A draft has no number.
* A QA lead other than the preparer **signs** it by re-entering their password. In one
  transaction the year's counter row is locked (``SELECT … FOR UPDATE``) and advanced, the
  certificate's DCC (:mod:`..dcc`) is built from the frozen record and validated against
  the DCC schema (an invalid one stops the issue, ``dcc_invalid``), the PDF is rendered,
  the DCC embedded in it and the PDF signed with the lab's key (PAdES), stored, and
  the record hash and the signature hash (over the record hash and the PDF's SHA-256)
  written. Nothing is consumed if any step fails, so numbers ``DE-YYYY-NNNNNN`` are unique
  and gap-free per year.
* An issued certificate never changes (this module, ``Certificate.save`` and database
  triggers refuse). A correction **revokes** it with a reason (lead, password again) and
  issues a replacement that names it (ISO/IEC 17025 §7.8.8); the old PDF stays available.

One module per step: ``common``, ``tolerances``, ``freezing`` (the figures), ``prepare``,
``sign``, ``revoke``, ``stored`` (the PDF and its DCC read back and the integrity checks). Callers
import from this package.
"""

from __future__ import annotations

from .common import (
    MEANING,
    PREPARE_ROLES,
    REVOKE_ROLES,
    SIGN_ROLES,
    CertificationError,
    SignatureRefused,
    number_format,
)
from .impact import REVIEW_ROLES, impact_review_record, standard_mark_out_of_tolerance
from .prepare import certificate_discard, certificate_prepare, certificate_update
from .revoke import certificate_revoke
from .sign import certificate_sign, dcc_filename, record_hash
from .stored import (
    CERTIFICATE_HASH_MISMATCH,
    CERTIFICATE_MAC_MISMATCH,
    CERTIFICATE_STATE_MAC_MISMATCH,
    Integrity,
    certificate_dcc,
    certificate_integrity,
    certificate_mac_failure,
    certificate_pdf_open,
)
from .tolerances import tolerance_create, tolerance_create_from_preset, tolerance_update

__all__ = [
    "CERTIFICATE_HASH_MISMATCH",
    "CERTIFICATE_MAC_MISMATCH",
    "CERTIFICATE_STATE_MAC_MISMATCH",
    "MEANING",
    "PREPARE_ROLES",
    "REVIEW_ROLES",
    "REVOKE_ROLES",
    "SIGN_ROLES",
    "CertificationError",
    "Integrity",
    "SignatureRefused",
    "certificate_dcc",
    "certificate_discard",
    "certificate_integrity",
    "certificate_mac_failure",
    "certificate_pdf_open",
    "certificate_prepare",
    "certificate_revoke",
    "certificate_sign",
    "certificate_update",
    "dcc_filename",
    "impact_review_record",
    "number_format",
    "record_hash",
    "standard_mark_out_of_tolerance",
    "tolerance_create",
    "tolerance_create_from_preset",
    "tolerance_update",
]
