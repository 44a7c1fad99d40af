"""QR sticker sheets: one label per device of a batch, each QR code pointing at the device's
page, on A4 sheets of 3 × 8 labels (70 × 37 mm, the common self-adhesive sheet)."""

from __future__ import annotations

import io

import qrcode
from reportlab.lib.pagesizes import A4
from reportlab.lib.units import mm
from reportlab.pdfgen import canvas

from dynerr_web.core.pdf_fonts import FONT, FONT_BOLD, register_fonts

__all__ = ["COLS", "ROWS", "render_labels_pdf"]

COLS, ROWS = 3, 8
LABEL_W, LABEL_H = 70 * mm, 37 * mm
QR_SIZE = 30 * mm


def _qr_matrix(text: str) -> list[list[bool]]:
    qr = qrcode.QRCode(error_correction=qrcode.constants.ERROR_CORRECT_M, border=2)
    qr.add_data(text)
    qr.make(fit=True)
    return qr.get_matrix()


def _draw_qr(c: canvas.Canvas, text: str, x: float, y: float, size: float) -> None:
    matrix = _qr_matrix(text)
    n = len(matrix)
    cell = size / n
    c.setFillColorRGB(0, 0, 0)
    for r, row in enumerate(matrix):
        for col, dark in enumerate(row):
            if dark:
                c.rect(x + col * cell, y + size - (r + 1) * cell, cell, cell, stroke=0, fill=1)


def render_labels_pdf(*, labels: list[dict], title: str) -> bytes:
    """A PDF of sticker labels.

    Parameters
    ----------
    labels : list of dict
        ``{"url": absolute URL of the device page, "serial": str, "model": str,
        "batch": str}`` per label, in print order; optionally ``"certificate"``,
        ``"calibrated_on"`` and ``"due_on"`` (ISO dates, ``devices.selectors.label_calibrations``):
        the latest issued certificate, printed when a calibration date is given.
    title : str
        The PDF's title (metadata).
    """
    register_fonts()
    font, bold = FONT, FONT_BOLD
    buf = io.BytesIO()
    c = canvas.Canvas(buf, pagesize=A4)
    c.setTitle(title)
    page_w, page_h = A4
    margin_x = (page_w - COLS * LABEL_W) / 2
    margin_y = (page_h - ROWS * LABEL_H) / 2
    per_page = COLS * ROWS
    for i, label in enumerate(labels):
        if i and i % per_page == 0:
            c.showPage()
        slot = i % per_page
        col, row = slot % COLS, slot // COLS
        x0 = margin_x + col * LABEL_W
        y0 = page_h - margin_y - (row + 1) * LABEL_H
        _draw_qr(c, label["url"], x0 + 2 * mm, y0 + (LABEL_H - QR_SIZE) / 2, QR_SIZE)
        tx = x0 + QR_SIZE + 5 * mm
        c.setFont(bold, 11)
        c.drawString(tx, y0 + LABEL_H - 10 * mm, label["serial"])
        c.setFont(font, 7)
        c.drawString(tx, y0 + LABEL_H - 15 * mm, label["model"][:40])
        if label.get("batch"):
            c.drawString(tx, y0 + LABEL_H - 19 * mm, label["batch"][:40])
        if label.get("calibrated_on"):
            # The latest issued certificate: calibration date and next test due (bilingual,
            # like the certificate).
            c.drawString(tx, y0 + LABEL_H - 22 * mm, f"№ {label.get('certificate', '')}"[:40])
            c.drawString(
                tx, y0 + LABEL_H - 25.5 * mm, f"Калибр. / Cal.: {label['calibrated_on']}"[:40]
            )
            c.drawString(
                tx,
                y0 + LABEL_H - 29 * mm,
                f"След. / Due: {label.get('due_on') or '—'}"[:40],
            )
        c.setFont(font, 5)
        c.drawString(tx, y0 + 5 * mm, label["url"][-48:])
    if not labels:
        c.setFont(font, 10)
        c.drawString(20 * mm, page_h - 20 * mm, title)
    c.showPage()
    c.save()
    return buf.getvalue()
