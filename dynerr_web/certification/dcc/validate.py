"""A certificate's DCC checked against the vendored schema (``core.dcc``) before it is issued."""

from __future__ import annotations

from django.core.exceptions import ValidationError
from django.utils.translation import gettext as _

from dynerr_web.core.dcc.schema import DCC_VERSION, schema_errors

__all__ = ["DCC_INVALID", "validate_dcc"]

#: The error code of a DCC the schema refuses (the certificate is not issued).
DCC_INVALID = "dcc_invalid"


def validate_dcc(data: bytes, *, number: str = "") -> None:
    """Raise ``ValidationError(code="dcc_invalid")`` naming the schema's first complaints.

    Raises
    ------
    ValidationError
        ``data`` is not a valid DCC 3.3.0 document.
    """
    errors = schema_errors(data)
    if errors:
        raise ValidationError(
            _(
                "The digital calibration certificate (DCC %(v)s) of %(n)s does not validate "
                "against the DCC schema, so the certificate is not issued: %(e)s"
            )
            % {"v": DCC_VERSION, "n": number or _("this certificate"), "e": "; ".join(errors)},
            code=DCC_INVALID,
        )
