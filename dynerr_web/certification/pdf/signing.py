"""Sections: signatures, time stamp, raw data and verification."""

from __future__ import annotations

from xml.sax.saxutils import escape

from reportlab.lib.enums import TA_CENTER
from reportlab.lib.styles import ParagraphStyle
from reportlab.lib.units import mm
from reportlab.platypus import (
    Paragraph,
    Spacer,
    Table,
    TableStyle,
)

from dynerr_web.core.pdf_fonts import FONT_MONO

from .document import _Certificate, _Doc
from .furniture import _Psd, qr_drawing
from .text import _when


def _signatures(doc: _Doc, c: _Certificate) -> None:
    """Prepared by, approved by (electronic signature), function, record hash."""
    s = c.signature
    doc.heading("Подписи", "Signatures")
    doc.kv(
        [
            (
                "Подготовил / Prepared by",
                escape(f"{s.get('prepared_by')}, {_when(s.get('prepared_at'))}"),
            ),
            (
                "Утвердил (электронная подпись) / Approved by (electronic signature)",
                f"<b>{escape(s.get('signed_name') or '')}</b>, "
                f"{escape(_when(s.get('signed_at')))}; "
                f"значение подписи / meaning: «утверждено» / “{escape(s.get('meaning') or '')}”",
            ),
            ("Должность / Function", escape(s.get("function") or "—")),
            (
                "Хеш записи / Record hash (SHA-256)",
                f"<font name='{FONT_MONO}' size='7'>{escape(s.get('record_sha256') or '')}</font>",
            ),
        ]
    )
    doc.p(
        "Подпись поставлена повторным вводом пароля утверждающего; хеш записи связывает "
        "номер, испытание, результаты, решение, подписанта и время. PDF подписан ключом "
        "лаборатории (PAdES, SHA-256). / Signed by the approver re-entering their password; "
        "the record hash binds the number, run, results, decision, signer and time. The PDF "
        "carries the laboratory's digital signature (PAdES, SHA-256).",
        doc.small,
    )


def _time_stamp(doc: _Doc, c: _Certificate) -> None:
    """Whether the signing time is a trusted RFC 3161 time-stamp or the signer's claim."""
    sig = c.figures.signature
    if sig is not None and sig.level in {"B-T", "B-LT"}:
        doc.p(
            "Время подписи удостоверено меткой времени RFC 3161 службы / The signing time is "
            "certified by an RFC 3161 time-stamp of the time-stamping authority "
            f"<font name='{FONT_MONO}'>{escape(sig.tsa_url or '')}</font> "
            "(PAdES B-T); проверка: / check it at the verification address below.",
            doc.small,
        )
    else:
        doc.p(
            "Подпись PAdES B-B без доверенной метки времени: время подписи заявлено "
            "подписантом. / PAdES B-B signature without a trusted time-stamp: the signing "
            "time is the signer's claim.",
            doc.small,
        )


def _raw_data(doc: _Doc, c: _Certificate) -> None:
    """The raw files' SHA-256, the result's content hash, the audit trail's head."""
    fg = c.figures
    doc.heading("Исходные данные", "Raw data (SHA-256)")
    doc.grid(
        ["Файл / File", "Роль / Role", "Байт / Bytes", "SHA-256"],
        [
            [
                escape(r.name),
                escape(r.role or ""),
                str(r.size),
                f"<font name='{FONT_MONO}'>{r.sha256}</font>",
            ]
            for r in fg.raw_files
        ],
        widths=[42 * mm, 24 * mm, 16 * mm, 92 * mm],
    )
    doc.p(escape(f"Analysis result content hash (SHA-256): {fg.result.content_sha256}"), doc.mono)
    head = fg.audit_head
    if head:
        doc.p(
            escape(f"Журнал аудита / Audit trail head at signing: #{head['seq']} {head['hash']}"),
            doc.mono,
        )


def _verification(doc: _Doc, c: _Certificate) -> None:
    """The QR code and address of the public verification page; the end of the certificate."""
    doc.heading("Проверка подлинности", "Verification")
    qr = qr_drawing(c.verify_url)
    t = Table(
        [
            [
                _Psd(qr),
                Paragraph(
                    "Проверить сертификат и его электронную подпись / Verify this certificate "
                    f"and its signature:<br/><font name='{FONT_MONO}'>"
                    f"{escape(c.verify_url)}</font><br/>"
                    "Страница показывает, действителен ли сертификат или отозван, и проверяет "
                    "загруженный PDF / The page shows whether it is valid or revoked and checks an "
                    "uploaded PDF.",
                    doc.body,
                ),
            ]
        ],
        colWidths=[34 * mm, 140 * mm],
        hAlign="LEFT",
    )
    t.setStyle(TableStyle([("VALIGN", (0, 0), (-1, -1), "MIDDLE")]))
    doc.story.append(t)
    doc.story.append(Spacer(1, 4 * mm))
    doc.p(
        "<b>Конец сертификата / End of certificate</b>",
        ParagraphStyle("end", parent=doc.body, alignment=TA_CENTER),
    )


#: The sections in the order they are printed; each adds its flowables to the document.
