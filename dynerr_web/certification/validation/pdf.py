"""The validation report as a PDF (ReportLab, DejaVu Sans): every case, expected, obtained,
tolerance and pass; the software and the installation; the installation checks.

A pure function of the report's JSON (:func:`render_validation_pdf`): nothing else is read
(no clock, no settings, no database), and ReportLab writes in its invariant mode (no creation
time, no random document id), so the same JSON gives the same bytes. :mod:`.services` signs
it with the lab's key and embeds the JSON (an incremental update: the unsigned bytes stay the
signed file's first bytes); :mod:`.rebuild` re-renders a stored report from its stored JSON
and compares.
"""

from __future__ import annotations

import io
from xml.sax.saxutils import escape

from reportlab.lib import colors
from reportlab.lib.pagesizes import A4
from reportlab.lib.styles import ParagraphStyle
from reportlab.lib.units import mm
from reportlab.platypus import Paragraph, SimpleDocTemplate, Spacer, Table, TableStyle

from dynerr_web.core.pdf_fonts import FONT, FONT_BOLD, FONT_MONO, register_fonts

__all__ = ["render_validation_pdf"]

_STATUS = {
    "pass": "ПРОЙДЕНА / PASSED",
    "fail": "НЕ ПРОЙДЕНА / FAILED",
    "incomplete": "НЕ ПОЛНАЯ / INCOMPLETE (cases skipped)",
}


class _Styles:
    def __init__(self) -> None:
        self.body = ParagraphStyle("body", fontName=FONT, fontSize=8.4, leading=10.8)
        self.small = ParagraphStyle("small", parent=self.body, fontSize=6.8, leading=8.4)
        self.mono = ParagraphStyle(
            "mono", parent=self.body, fontName=FONT_MONO, fontSize=6.4, leading=8
        )
        self.h1 = ParagraphStyle(
            "h1", parent=self.body, fontName=FONT_BOLD, fontSize=13, leading=16, spaceAfter=4
        )
        self.h2 = ParagraphStyle(
            "h2",
            parent=self.body,
            fontName=FONT_BOLD,
            fontSize=9.6,
            leading=12,
            spaceBefore=6,
            spaceAfter=3,
            keepWithNext=1,
        )


def _table(rows, widths, *, header: bool = True) -> Table:
    t = Table(rows, colWidths=widths, repeatRows=1 if header else 0)
    style = [
        ("GRID", (0, 0), (-1, -1), 0.3, colors.grey),
        ("VALIGN", (0, 0), (-1, -1), "TOP"),
        ("LEFTPADDING", (0, 0), (-1, -1), 2),
        ("RIGHTPADDING", (0, 0), (-1, -1), 2),
    ]
    if header:
        style.append(("BACKGROUND", (0, 0), (-1, 0), colors.HexColor("#e8eef4")))
    t.setStyle(TableStyle(style))
    return t


def _kv(s: _Styles, items: dict) -> Table:
    rows = [
        [Paragraph(escape(str(k)), s.small), Paragraph(escape(str(v)), s.mono)]
        for k, v in items.items()
    ]
    return _table(rows, [45 * mm, 135 * mm], header=False)


def _checks_table(s: _Styles, cases: list[dict]) -> Table:
    rows = [
        [
            Paragraph(h, s.small)
            for h in (
                "Случай / Case",
                "Величина / Quantity",
                "Ожидается ± допуск / Expected ± tolerance",
                "Получено / Obtained",
                "Итог / Result",
            )
        ]
    ]
    for case in cases:
        if not case["checks"]:
            rows.append(
                [
                    Paragraph(escape(case["id"]), s.small),
                    Paragraph("—", s.small),
                    Paragraph(escape(case.get("reason") or ""), s.small),
                    Paragraph("", s.small),
                    Paragraph(escape(case["status"]), s.small),
                ]
            )
        for c in case["checks"]:
            got = "—" if c["obtained"] is None else f"{c['obtained']:.10g}"
            rows.append(
                [
                    Paragraph(escape(case["id"]), s.small),
                    Paragraph(escape(c["quantity"]), s.mono),
                    Paragraph(escape(c["expected"]), s.mono),
                    Paragraph(escape(got), s.mono),
                    Paragraph("pass" if c["pass"] else "<b>FAIL</b>", s.small),
                ]
            )
    return _table(rows, [38 * mm, 38 * mm, 48 * mm, 36 * mm, 20 * mm])


def _story(s: _Styles, report: dict) -> list:
    pack = report["pack"]
    story: list = [
        Paragraph(
            escape(f"Отчёт о валидации ПО / Software validation report {report['number']}"), s.h1
        ),
        Paragraph(escape(report["installation"].get("lab", "")), s.body),
        Spacer(1, 3 * mm),
        _kv(
            s,
            {
                "Итог / Result": _STATUS.get(report["status"], report["status"]),
                "Выполнено / Ran at (UTC)": report["ran_at"],
                "Кем / By": report.get("ran_by") or "—",
                "Вариант / Variant": pack["variant"],
                "Длительность / Duration": f"{report['seconds']:.1f} s",
                "Случаи / Cases": ", ".join(f"{k} {v}" for k, v in pack["counts"].items()),
                "SHA-256 ПО / Software identity": report["software_sha256"],
                "SHA-256 случаев / Cases": pack["cases_sha256"],
            },
        ),
        Paragraph("Программное обеспечение / Software", s.h2),
        _kv(s, report["software"]),
        Paragraph("Установка / Installation", s.h2),
        _kv(s, report["installation"]),
        Paragraph("Проверки установки / Installation checks", s.h2),
        _kv(
            s,
            {
                c["name"]: ("pass" if c["pass"] else "FAIL") + f" — {c['detail']}"
                for c in report["installation_checks"]
            },
        ),
        Paragraph("Эталонные случаи / Reference cases", s.h2),
        Paragraph(
            "ISO/IEC 17025 §7.11.2; EUROLAB TR 2/2006; GAMP 5. Формат случаев / Case format: "
            "dynerr-reference-case/1 (docs/validation/reference-cases.md).",
            s.small,
        ),
        Spacer(1, 2 * mm),
        _checks_table(s, pack["cases"]),
    ]
    return story


def render_validation_pdf(report: dict) -> bytes:
    """The unsigned PDF of a validation report's JSON (``dynerr-installation-validation/1``)."""
    register_fonts()
    buf = io.BytesIO()
    doc = SimpleDocTemplate(
        buf,
        pagesize=A4,
        leftMargin=15 * mm,
        rightMargin=15 * mm,
        topMargin=14 * mm,
        bottomMargin=14 * mm,
        title=f"Software validation report {report['number']}",
        author=report["installation"].get("lab", ""),
        creator="dynerr",
        producer="dynerr (ReportLab)",
        invariant=True,
    )
    doc.build(_story(_Styles(), report))
    return buf.getvalue()
