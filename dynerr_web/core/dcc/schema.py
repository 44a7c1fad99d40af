"""The vendored DCC 3.3.0 schema (with D-SI 2.2.1 and XML-DSig) and validation against it.

The schemas are read from ``schemas/`` only: ``dcc.xsd`` imports D-SI and XML-DSig by their
PTB addresses (and D-SI imports its QUDT quantity kinds), which :data:`LOCAL_COPIES` maps to
the local files; ``allow="sandbox"`` refuses any other file and every remote address, so a
missing copy fails loudly instead of being fetched. ``schemas/README.md`` names each file's
version, origin and licence.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import xmlschema
from django.core.exceptions import ValidationError
from django.utils.translation import gettext as _

__all__ = [
    "DCC_INVALID",
    "DCC_NAMESPACE",
    "DCC_VERSION",
    "LOCAL_COPIES",
    "SCHEMA_DIR",
    "SI_NAMESPACE",
    "dcc_schema",
    "schema_errors",
    "validate_dcc",
]

SCHEMA_DIR = Path(__file__).resolve().parent / "schemas"
DCC_VERSION = "3.3.0"
DCC_NAMESPACE = "https://ptb.de/dcc"
SI_NAMESPACE = "https://ptb.de/si"
#: The error code of a DCC the schema refuses (the certificate is not issued).
DCC_INVALID = "dcc_invalid"

#: The import addresses of the official files -> the vendored copies.
LOCAL_COPIES = {
    "https://ptb.de/si/v2.2.1/SI_Format.xsd": "si/SI_Format.xsd",
    "https://www.ptb.de/si/v2.2.1/qudt/quantitykind.xsd": "si/qudt/quantitykind.xsd",
    "https://www.ptb.de/dcc/d-sig/xmldsig-core-schema.xsd": "d-sig/xmldsig-core-schema.xsd",
}


@cache
def dcc_schema() -> xmlschema.XMLSchema10:
    """The DCC schema, built once per process from the local files (about half a second)."""
    mapper = {url: (SCHEMA_DIR / rel).as_uri() for url, rel in LOCAL_COPIES.items()}
    return xmlschema.XMLSchema10(
        str(SCHEMA_DIR / "dcc.xsd"), uri_mapper=mapper, allow="sandbox", defuse="always"
    )


def schema_errors(data: bytes, *, limit: int = 5) -> list[str]:
    """The schema's complaints about ``data`` (at most ``limit``), each "reason (line, path)";
    empty when it validates."""
    out = []
    try:
        errors = dcc_schema().iter_errors(xmlschema.XMLResource(data, defuse="always"))
        for err in errors:
            where = []
            if err.sourceline is not None:
                where.append(_("line %(n)s") % {"n": err.sourceline})
            if err.path:
                where.append(err.path)
            text = str(err.reason or err.message)
            if isinstance(err.obj, str):  # a value the schema refuses: name it
                text = _("%(reason)s, not %(value)r") % {"reason": text, "value": err.obj[:80]}
            out.append(text + (f" ({', '.join(where)})" if where else ""))
            if len(out) >= limit:
                break
    except (xmlschema.XMLResourceError, SyntaxError) as exc:  # not well-formed XML
        out.append(str(exc))
    return out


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
