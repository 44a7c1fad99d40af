"""What every certificate write shares: roles, errors, the number format, hashing."""

from __future__ import annotations

import hashlib
import logging

from django.core.exceptions import PermissionDenied, ValidationError
from django.utils.translation import gettext as _

from dynerr_web.core import canonical, roles
from dynerr_web.core.canonical import canonical_json

log = logging.getLogger(__name__)

#: The meaning of the signature, printed with it (21 CFR 11.50-style manifestation).
MEANING = "approved"
PREPARE_ROLES = roles.QA
SIGN_ROLES = (roles.QA_LEAD,)
REVOKE_ROLES = (roles.QA_LEAD,)


class CertificationError(ValidationError):
    """The run cannot be certified; ``conditions`` lists those that fail."""

    def __init__(self, conditions):
        self.conditions = [c for c in conditions if not c.ok]
        super().__init__([c.message for c in self.conditions])


class SignatureRefused(ValidationError):
    """Wrong password, wrong role, or the signer prepared the draft."""


def number_format(year: int, seq: int) -> str:
    """``DE-YYYY-NNNNNN``."""
    return f"DE-{year:04d}-{seq:06d}"


def _canonical(payload) -> str:
    return canonical_json(payload, **canonical.RECORD).decode()


def _sha256_text(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def _require(user, allowed, what: str) -> None:
    if not roles.has_role(user, allowed):
        raise PermissionDenied(_("Your role does not allow you to %(w)s.") % {"w": what})
