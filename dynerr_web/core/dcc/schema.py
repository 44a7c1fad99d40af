"""The vendored DCC 3.3.0 schema (with D-SI 2.2.1 and XML-DSig) and validation against it.

The schemas are read from ``schemas/`` only: ``dcc.xsd`` imports D-SI and XML-DSig by their
PTB addresses (and D-SI imports its QUDT quantity kinds), which :data:`LOCAL_COPIES` maps to
the local files; ``allow="sandbox"`` refuses any other file and every remote address, so a
missing copy fails loudly instead of being fetched. ``schemas/README.md`` names each file's
version, origin and licence.

A document is parsed by :func:`parse_xml` (expat, no DTD, no entities, every element with its
``sourceline``), so the schema's complaints name the line as well as the element's path.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from xml.parsers import expat

import xmlschema
from django.utils.translation import gettext as _

__all__ = [
    "DCC_NAMESPACE",
    "DCC_VERSION",
    "LOCAL_COPIES",
    "SCHEMA_DIR",
    "SI_NAMESPACE",
    "NotXml",
    "SchemaProblem",
    "dcc_schema",
    "parse_xml",
    "schema_errors",
    "schema_problems",
]

SCHEMA_DIR = Path(__file__).resolve().parent / "schemas"
DCC_VERSION = "3.3.0"
DCC_NAMESPACE = "https://ptb.de/dcc"
SI_NAMESPACE = "https://ptb.de/si"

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


class NotXml(ValueError):
    """``data`` is not well-formed XML, or declares a DTD or entity; ``line`` is where."""

    def __init__(self, reason: str, line: int | None) -> None:
        self.reason, self.line = reason, line
        super().__init__(reason)

    def __str__(self) -> str:
        if self.line is None:
            return _("invalid XML: %(r)s") % {"r": self.reason}
        return _("invalid XML: %(r)s (line %(n)s)") % {"r": self.reason, "n": self.line}


class _Element(ET.Element):
    """An ElementTree element that knows its line (``xmlschema`` reads ``sourceline``); the
    root also keeps the document's prefixes (``nsmap``, URI -> prefix)."""

    sourceline: int | None = None
    nsmap: dict[str, str] | None = None


def parse_xml(data: bytes) -> ET.Element:
    """The root of ``data``, each element carrying ``sourceline``.

    Expat with namespaces resolved to ElementTree's ``{uri}local`` names; a DOCTYPE or an
    entity declaration is refused (an uploaded file must not expand or fetch anything).

    Raises
    ------
    NotXml
        Not well-formed, empty, or with a DTD.
    """
    parser = expat.ParserCreate(namespace_separator=" ")
    stack: list[_Element] = []
    root: list[_Element] = []
    last: list[_Element | None] = [None]  # the element whose tail the next text extends
    prefixes: dict[str, str] = {}

    def name(raw: str) -> str:
        uri, _sep, local = raw.rpartition(" ")
        return f"{{{uri}}}{local}" if uri else local

    def start(tag: str, attrs: dict[str, str]) -> None:
        el = _Element(name(tag), {name(k): v for k, v in attrs.items()})
        el.sourceline = parser.CurrentLineNumber
        if stack:
            stack[-1].append(el)
        else:
            root.append(el)
        stack.append(el)
        last[0] = None

    def end(_tag: str) -> None:
        last[0] = stack.pop()

    def text(data: str) -> None:
        if last[0] is not None:
            last[0].tail = (last[0].tail or "") + data
        elif stack:
            stack[-1].text = (stack[-1].text or "") + data

    def namespace(prefix: str | None, uri: str) -> None:
        prefixes.setdefault(uri, prefix or "")

    def no_dtd(*_args) -> None:
        raise NotXml(_("a DTD or entity declaration is not accepted"), parser.CurrentLineNumber)

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = text
    parser.StartNamespaceDeclHandler = namespace
    parser.StartDoctypeDeclHandler = no_dtd
    parser.EntityDeclHandler = no_dtd
    try:
        parser.Parse(data, True)
    except expat.ExpatError as exc:
        raise NotXml(expat.ErrorString(exc.code), exc.lineno) from None
    if not root:
        raise NotXml(_("no element"), None)
    root[0].nsmap = prefixes
    return root[0]


def _prefixed(path: str, nsmap: dict[str, str]) -> str:
    """``/{https://ptb.de/dcc}x`` -> ``/dcc:x`` with the document's own prefixes."""
    for uri, prefix in nsmap.items():
        path = path.replace(f"{{{uri}}}", f"{prefix}:" if prefix else "")
    return path


@dataclass(frozen=True)
class SchemaProblem:
    """One complaint of the schema: its own words (``reason``, English, as ``xmlschema``
    writes them), the line and the element's path with the document's prefixes, and the
    value it refused (``""`` when it is not a value)."""

    reason: str
    line: int | None
    path: str
    value: str

    def __str__(self) -> str:
        text = self.reason
        if self.value:
            text = _("%(reason)s, not %(value)r") % {"reason": text, "value": self.value}
        where = []
        if self.line is not None:
            where.append(_("line %(n)s") % {"n": self.line})
        if self.path:
            where.append(self.path)
        return text + (f" ({', '.join(where)})" if where else "")


def schema_problems(root: ET.Element, *, limit: int = 5) -> list[SchemaProblem]:
    """The schema's complaints about the parsed document ``root`` (at most ``limit``); empty
    when it validates."""
    out = []
    nsmap = getattr(root, "nsmap", None) or {}
    for err in dcc_schema().iter_errors(xmlschema.XMLResource(root)):
        out.append(
            SchemaProblem(
                reason=str(err.reason or err.message),
                line=err.sourceline,
                path=_prefixed(err.path, nsmap) if err.path else "",
                value=err.obj[:80] if isinstance(err.obj, str) else "",
            )
        )
        if len(out) >= limit:
            break
    return out


def schema_errors(data: bytes | ET.Element, *, limit: int = 5) -> list[str]:
    """The schema's complaints about ``data`` (at most ``limit``), each "reason (line N,
    path)"; empty when it validates. A document that is not XML gives one complaint starting
    "invalid XML"."""
    try:
        root = data if isinstance(data, ET.Element) else parse_xml(data)
    except NotXml as exc:
        return [str(exc)]
    return [str(p) for p in schema_problems(root, limit=limit)]
