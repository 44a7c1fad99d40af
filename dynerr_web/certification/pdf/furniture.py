"""Page furniture (number, page N of M) and the drawings: the PSD plot and the QR code."""

from __future__ import annotations

import io
import math

from django.conf import settings
from reportlab.graphics.barcode.qr import QrCodeWidget
from reportlab.graphics.charts.lineplots import LinePlot
from reportlab.graphics.shapes import Drawing, Line, String
from reportlab.lib import colors
from reportlab.lib.pagesizes import A4
from reportlab.lib.units import mm
from reportlab.pdfgen import canvas as rl_canvas
from reportlab.platypus import SimpleDocTemplate
from reportlab.platypus.flowables import Flowable

from dynerr_web.core.pdf_fonts import FONT, FONT_BOLD

# ---- page furniture ------------------------------------------------------------------------


def _canvas_maker(number: str):
    class NumberedCanvas(rl_canvas.Canvas):
        """Defers pages to the end so that each can say "page N of M"."""

        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self._pages: list[dict] = []

        def showPage(self):
            self._pages.append(dict(self.__dict__))
            self._startPage()

        def save(self):
            total = len(self._pages)
            for state in self._pages:
                self.__dict__.update(state)
                self._furniture(total)
                super().showPage()
            super().save()

        def _furniture(self, total: int):
            w, h = A4
            self.saveState()
            self.setStrokeColor(colors.HexColor("#8a96a3"))
            self.setLineWidth(0.4)
            self.line(18 * mm, h - 14 * mm, w - 18 * mm, h - 14 * mm)
            self.line(18 * mm, 16 * mm, w - 18 * mm, 16 * mm)
            self.setFont(FONT, 7.5)
            self.setFillColor(colors.HexColor("#333d47"))
            self.drawString(18 * mm, h - 12 * mm, settings.LAB_NAME)
            self.setFont(FONT_BOLD, 8)
            self.drawRightString(w - 18 * mm, h - 12 * mm, f"№ / No. {number}")
            self.setFont(FONT_BOLD, 7.5)
            self.drawString(
                18 * mm,
                12 * mm,
                f"{number} · страница {self._pageNumber} из {total} / "
                f"page {self._pageNumber} of {total}",
            )
            self.setFont(FONT, 6.5)
            self.drawString(
                18 * mm,
                9 * mm,
                "Результаты относятся только к испытанному образцу / "
                "The results relate only to the item tested",
            )
            self.drawString(
                18 * mm,
                6.2 * mm,
                "Частичное воспроизведение без разрешения лаборатории запрещено / Not to be "
                "reproduced except in full without the written approval of the laboratory",
            )
            self.restoreState()

    return NumberedCanvas


class _Psd(Flowable):
    """A drawing that keeps its size (platypus wrapper for a graphics Drawing)."""

    def __init__(self, drawing: Drawing):
        super().__init__()
        self.drawing = drawing
        self.width, self.height = drawing.width, drawing.height

    def wrap(self, *_args):
        return self.width, self.height

    def draw(self):
        from reportlab.graphics import renderPDF

        renderPDF.draw(self.drawing, self.canv, 0, 0)


_SUP = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _decade(v: float) -> str:
    return "10" + str(round(v)).translate(_SUP)


def psd_drawing(f, G, *, motion_band=None, width=170 * mm, height=72 * mm) -> Drawing | None:
    """The error PSD on log–log axes as vector graphics.

    Points with ``f > 0`` and ``G > 0`` are plotted as ``(log10 f, log10 G)`` and the axes
    are labelled in decades (10⁻², 10⁻¹ …); the motion band edges are dashed lines.
    """
    pts = [
        (math.log10(a), math.log10(b))
        for a, b in zip(f or [], G or [], strict=False)
        if a is not None and b is not None and a > 0 and b > 0
    ]
    if len(pts) < 2:
        return None
    d = Drawing(width, height)
    lp = LinePlot()
    lp.x, lp.y = 16 * mm, 12 * mm
    lp.width, lp.height = width - 22 * mm, height - 22 * mm
    lp.data = [pts]
    lp.lines[0].strokeColor = colors.HexColor("#1f5f99")
    lp.lines[0].strokeWidth = 1.1
    xs = [p[0] for p in pts]
    ys = [p[1] for p in pts]
    xmin, xmax = math.floor(min(xs)), math.ceil(max(xs))
    ymin, ymax = math.floor(min(ys)), math.ceil(max(ys))
    if xmax == xmin:
        xmax += 1
    if ymax == ymin:
        ymax += 1
    for ax, lo, hi in ((lp.xValueAxis, xmin, xmax), (lp.yValueAxis, ymin, ymax)):
        ax.valueMin, ax.valueMax = lo, hi
        ax.valueSteps = list(range(int(lo), int(hi) + 1))
        ax.labelTextFormat = _decade
        ax.labels.fontName = FONT
        ax.labels.fontSize = 7
    lp.xValueAxis.visibleGrid = lp.yValueAxis.visibleGrid = True
    lp.xValueAxis.gridStrokeColor = lp.yValueAxis.gridStrokeColor = colors.HexColor("#dde3ea")
    lp.xValueAxis.gridStrokeWidth = lp.yValueAxis.gridStrokeWidth = 0.3
    d.add(lp)
    if motion_band:
        for edge in motion_band:
            if edge and edge > 0 and xmin <= math.log10(edge) <= xmax:
                x = lp.x + (math.log10(edge) - xmin) / (xmax - xmin) * lp.width
                d.add(
                    Line(
                        x,
                        lp.y,
                        x,
                        lp.y + lp.height,
                        strokeColor=colors.HexColor("#c2410c"),
                        strokeDashArray=[3, 2],
                        strokeWidth=0.7,
                    )
                )
    d.add(
        String(
            lp.x + lp.width / 2,
            2 * mm,
            "f, Гц / Hz",
            fontName=FONT,
            fontSize=7.5,
            textAnchor="middle",
        )
    )
    d.add(
        String(
            2 * mm,
            height - 4 * mm,
            "G(f), град²/Гц / deg²/Hz (односторонняя / one-sided)",
            fontName=FONT,
            fontSize=7.5,
        )
    )
    return d


def qr_drawing(url: str, size=30 * mm) -> Drawing:
    w = QrCodeWidget(url)
    x0, y0, x1, y1 = w.getBounds()
    d = Drawing(size, size, transform=[size / (x1 - x0), 0, 0, size / (y1 - y0), 0, 0])
    d.add(w)
    return d


def build_lab_pdf(story: list, *, number: str, title: str, subject: str) -> bytes:
    """The lab's A4 document of `story` (the certificate's margins, metadata and the
    numbered page furniture of :func:`_canvas_maker`): certificates and type-test reports."""
    buf = io.BytesIO()
    pdf = SimpleDocTemplate(
        buf,
        pagesize=A4,
        leftMargin=18 * mm,
        rightMargin=18 * mm,
        topMargin=19 * mm,
        bottomMargin=21 * mm,
        title=title,
        author=settings.LAB_NAME,
        subject=subject,
        creator="dynerr",
        keywords=number,
    )
    pdf.build(story, canvasmaker=_canvas_maker(number))
    return buf.getvalue()
