"""Accreditation items of a certificate (ISO/IEC 17025 §7.8): the signatory's function, the
accreditation body/number/mark, the signature's time-stamp level, and the production guard
against issuing with the default ``SITE_URL`` (a QR code pointing at localhost).

What is printed is frozen in ``Certificate.figures`` at signing (``signatory``,
``accreditation``, ``signature``), so it is covered by the record hash and the PDF signature.
"""

from __future__ import annotations

from pathlib import Path
from urllib.parse import urlsplit, urlunsplit

from django.conf import settings
from django.utils.translation import gettext as _

from . import signing

__all__ = ["DEFAULT_FUNCTION", "issue_refusal", "signatory_function", "signing_figures"]

DEFAULT_FUNCTION = "Руководитель службы качества / Quality assurance lead"


def signatory_function(signer, function: str = "") -> str:
    """The function printed under the signature: the one chosen at signing, else the default
    of a QA lead (the only role that signs)."""
    text = " ".join((function or "").split())[:120]
    return text or DEFAULT_FUNCTION


def _public_url(url: str) -> str:
    """``url`` without user information (credentials are never printed)."""
    parts = urlsplit(url)
    host = parts.hostname or ""
    if parts.port:
        host = f"{host}:{parts.port}"
    return urlunsplit((parts.scheme, host, parts.path, parts.query, ""))


def signing_figures(*, function: str) -> dict:
    """The accreditation items frozen into the figures at signing."""
    mark = settings.LAB_ACCREDITATION_MARK
    return {
        "signatory": {"function": function},
        "accreditation": {
            "body": settings.LAB_ACCREDITATION_BODY,
            "number": settings.LAB_ACCREDITATION_NUMBER,
            "mark": mark if mark and Path(mark).is_file() else "",
        },
        "signature": {
            "level": signing.signature_level_planned(),
            "tsa_url": _public_url(settings.CERT_TSA_URL) if settings.CERT_TSA_URL else "",
        },
    }


def issue_refusal() -> str | None:
    """Why production must not issue now, or None.

    In production (``DYNERR_ENV=prod``) a certificate whose QR code and verification address
    would point at the default ``SITE_URL`` (``http://localhost:8000``) is refused: the lead is
    told to set ``SITE_URL``. Development and tests keep working with the default.
    """
    if settings.PROD and settings.SITE_URL.rstrip("/") == settings.SITE_URL_DEFAULT:
        return _(
            "Certificates cannot be issued while SITE_URL is the default "
            "(%(url)s): the QR code would point at this computer. Ask the administrator "
            "to set SITE_URL to the laboratory's public address."
        ) % {"url": settings.SITE_URL_DEFAULT}
    return None
