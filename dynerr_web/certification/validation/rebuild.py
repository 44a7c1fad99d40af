"""The validation report's PDF rebuilt from its stored JSON, and compared (issue 22 item 3).

An assessor checks that the signed PDF says what the JSON says: :func:`check_rebuild`
renders the stored JSON again (:func:`.pdf.render_validation_pdf`, a pure function of it)
and compares

* the text of every page (pypdf's extraction of the stored signed PDF and of the rebuilt
  one, line by line): ``same_text``, with the first lines that differ;
* the bytes: the rebuilt unsigned PDF is the signed file's first bytes (signing appends):
  ``same_bytes`` — True for reports drawn in ReportLab's invariant mode (since 2026-12-25),
  False for older ones, whose creation time and document id were not kept;
* the JSON: its SHA-256 is the one the row records, and it is the JSON embedded in the PDF.

``manage.py validate_software --rebuild VAL-…`` and the report's page run it; ``json_text``
lets a copy of the JSON (altered, for a test) be rendered in place of the stored one.
"""

from __future__ import annotations

import difflib
import hashlib
import io
import json
from dataclasses import dataclass

from pypdf import PdfReader

from dynerr_web.certification import signing
from dynerr_web.certification.models import ValidationReport

from .pdf import render_validation_pdf
from .services import validation_report_json_name

__all__ = ["RebuildCheck", "check_rebuild", "pdf_text_lines", "rebuild_pdf"]


@dataclass(frozen=True)
class RebuildCheck:
    """The comparison of a stored report's PDF with the PDF rebuilt from its JSON."""

    number: str
    same_text: bool
    same_bytes: bool
    json_sha256_ok: bool
    embedded_json_ok: bool
    differences: tuple[str, ...]
    lines: int

    @property
    def ok(self) -> bool:
        """The PDF says what the JSON says, and the JSON is the one recorded and embedded."""
        return self.same_text and self.json_sha256_ok and self.embedded_json_ok


def pdf_text_lines(data: bytes) -> list[str]:
    """The text of every page of a PDF, one entry per non-empty line, spaces collapsed."""
    out = []
    for page in PdfReader(io.BytesIO(data)).pages:
        for line in (page.extract_text() or "").splitlines():
            line = " ".join(line.split())
            if line:
                out.append(line)
    return out


def rebuild_pdf(json_text: str) -> bytes:
    """The unsigned PDF of a report's JSON text."""
    return render_validation_pdf(json.loads(json_text))


def check_rebuild(report: ValidationReport, *, json_text: str | None = None) -> RebuildCheck:
    """Rebuild ``report``'s PDF from its stored JSON (or ``json_text``) and compare it with
    the stored signed PDF (see the module's text)."""
    text = report.report_json if json_text is None else json_text
    body = text.encode()
    with report.pdf.open("rb") as fh:
        stored = fh.read()
    rebuilt = rebuild_pdf(text)
    old, new = pdf_text_lines(stored), pdf_text_lines(rebuilt)
    diff = tuple(
        line
        for line in difflib.unified_diff(
            old, new, "stored PDF", "rebuilt from JSON", n=0, lineterm=""
        )
        if not line.startswith(("---", "+++", "@@"))
    )[:20]
    embedded = signing.attachments_of(stored).get(validation_report_json_name(report.number))
    return RebuildCheck(
        number=report.number,
        same_text=old == new,
        same_bytes=stored[: len(rebuilt)] == rebuilt,
        json_sha256_ok=hashlib.sha256(body).hexdigest() == report.json_sha256,
        embedded_json_ok=embedded == body,
        differences=diff,
        lines=len(old),
    )
