"""The document being built: its styles, tables and the certificate it prints."""

from __future__ import annotations

from dataclasses import dataclass
from xml.sax.saxutils import escape

from reportlab.lib import colors
from reportlab.lib.enums import TA_CENTER
from reportlab.lib.styles import ParagraphStyle
from reportlab.lib.units import mm
from reportlab.platypus import (
    Paragraph,
    Table,
    TableStyle,
)

from dynerr_web.certification.figures import (
    CertificateFigures,
)
from dynerr_web.core.pdf_fonts import FONT, FONT_BOLD, FONT_MONO

from .text import fmt

# ---- the document --------------------------------------------------------------------------


class _Doc:
    def __init__(self):
        base = ParagraphStyle("base", fontName=FONT, fontSize=8.6, leading=11.2)
        self.body = base
        self.small = ParagraphStyle("small", parent=base, fontSize=7.4, leading=9.4)
        self.mono = ParagraphStyle(
            "mono", parent=base, fontName=FONT_MONO, fontSize=6.8, leading=8.6
        )
        self.h1 = ParagraphStyle(
            "h1",
            parent=base,
            fontName=FONT_BOLD,
            fontSize=13.5,
            leading=17,
            alignment=TA_CENTER,
            spaceAfter=2,
        )
        self.h1en = ParagraphStyle("h1en", parent=self.h1, fontSize=11.5, leading=14)
        self.h2 = ParagraphStyle(
            "h2",
            parent=base,
            fontName=FONT_BOLD,
            fontSize=9.8,
            leading=12.5,
            spaceBefore=7,
            spaceAfter=3,
            textColor=colors.HexColor("#17324d"),
            keepWithNext=1,
        )
        self.verdict = ParagraphStyle(
            "verdict", parent=base, fontName=FONT_BOLD, fontSize=12, leading=15
        )
        self.story: list = []
        self.section = 0

    def p(self, text: str, style=None):
        self.story.append(Paragraph(text, style or self.body))

    def heading(self, ru: str, en: str):
        self.section += 1
        self.story.append(Paragraph(f"{self.section}. {escape(ru)} / {escape(en)}", self.h2))

    def kv(self, rows, widths=(62 * mm, 112 * mm)):
        data = [[Paragraph(escape(k), self.small), Paragraph(v, self.body)] for k, v in rows]
        t = Table(data, colWidths=widths, hAlign="LEFT")
        t.setStyle(
            TableStyle(
                [
                    ("VALIGN", (0, 0), (-1, -1), "TOP"),
                    ("LINEBELOW", (0, 0), (-1, -1), 0.25, colors.HexColor("#d5dbe2")),
                    ("TOPPADDING", (0, 0), (-1, -1), 1.6),
                    ("BOTTOMPADDING", (0, 0), (-1, -1), 1.6),
                    ("LEFTPADDING", (0, 0), (-1, -1), 2),
                ]
            )
        )
        self.story.append(t)

    def grid(self, header, rows, widths=None, style=None):
        st = style or self.small
        data = [[Paragraph(h, st) for h in header]]
        data += [[Paragraph(c, st) for c in r] for r in rows]
        t = Table(data, colWidths=widths, hAlign="LEFT", repeatRows=1)
        t.setStyle(
            TableStyle(
                [
                    ("GRID", (0, 0), (-1, -1), 0.3, colors.HexColor("#b9c2cc")),
                    ("BACKGROUND", (0, 0), (-1, 0), colors.HexColor("#eef2f6")),
                    ("VALIGN", (0, 0), (-1, -1), "TOP"),
                    ("TOPPADDING", (0, 0), (-1, -1), 1.5),
                    ("BOTTOMPADDING", (0, 0), (-1, -1), 1.5),
                ]
            )
        )
        self.story.append(t)


def _deg(v, digits=3) -> str:
    return "—" if v is None else f"{fmt(v, digits)}°"


@dataclass(frozen=True)
class _Certificate:
    """What one rendering prints: the frozen figures and decision, and the signature block."""

    number: str
    figures: CertificateFigures
    decision: dict
    signature: dict
    verify_url: str
    supersedes: dict | None
