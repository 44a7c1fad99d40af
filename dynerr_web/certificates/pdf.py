"""The certificate as a PDF (ReportLab), with the content ISO/IEC 17025 §7.8.2.1 asks for.

Everything printed comes from the certificate's frozen ``figures`` and ``decision`` (see
:func:`dynerr_web.certificates.services.certificate_prepare`) and the signature block, so
the PDF can be rebuilt from the record. Headings are Russian and English; the text uses
DejaVu Sans (Cyrillic, Greek, superscripts), registered by :mod:`dynerr_web.core.pdf_fonts`
(shared with the devices' QR label sheets). Every page carries
the number and "page N of M"; the error PSD is a vector line plot on log–log axes.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import escape

from django.conf import settings
from reportlab.graphics.barcode.qr import QrCodeWidget
from reportlab.graphics.charts.lineplots import LinePlot
from reportlab.graphics.shapes import Drawing, Line, String
from reportlab.lib import colors
from reportlab.lib.enums import TA_CENTER
from reportlab.lib.pagesizes import A4
from reportlab.lib.styles import ParagraphStyle
from reportlab.lib.units import mm
from reportlab.pdfgen import canvas as rl_canvas
from reportlab.platypus import (
    Image,
    KeepTogether,
    Paragraph,
    SimpleDocTemplate,
    Spacer,
    Table,
    TableStyle,
)
from reportlab.platypus.flowables import Flowable

from dynerr_web.benchruns.budget import row_uncertainty
from dynerr_web.core.numbers import risk_percent
from dynerr_web.core.pdf_fonts import FONT, FONT_BOLD, FONT_MONO, register_fonts

from .decision import RISK_MODELS_V2
from .figures import (
    Accreditation,
    CertificateFigures,
    Environment,
    EnvironmentRow,
    ToleranceFigures,
    Uncertainty,
)

__all__ = ["FONT", "METHOD_REFERENCE", "SECTIONS", "VERDICT_TEXT", "fmt", "render_certificate_pdf"]

METHOD_REFERENCE = (
    "Gryazin D. G., Belova O. O. Method of estimating the error of navigation devices using "
    "laboratory benches under conditions close to operation on board a ship. Gyroscopy and "
    "Navigation, 2025, vol. 33, no. 2 (129), pp. 131–141 (formulas 1 and 2)"
)

VERDICT_TEXT = {
    "pass": ("Соответствует", "Pass"),
    "conditional_pass": ("Условно соответствует", "Conditional pass"),
    "conditional_fail": ("Условно не соответствует", "Conditional fail"),
    "fail": ("Не соответствует", "Fail"),
}
RULE_TEXT = {
    "simple": ("простое принятие (ILAC-G8 §4.2.1)", "simple acceptance (ILAC-G8 §4.2.1)"),
    "guarded": (
        "принятие с защитной полосой w = U (ILAC-G8 §4.2.2)",
        "guarded acceptance, guard band w = U (ILAC-G8 §4.2.2)",
    ),
    "non_binary": (
        "недвоичное правило: соответствует / условно соответствует / условно не "
        "соответствует / не соответствует (ILAC-G8 §4.2.3)",
        "non-binary rule: pass / conditional pass / conditional fail / fail (ILAC-G8 §4.2.3)",
    ),
}
_CRITERION_TEXT = {
    "sigma": ("k·σ", "k·σ"),
    "band_sigma": ("k·σ в полосе", "k·σ in band"),
    "mean": ("|среднее|", "|mean|"),
}
_BAND_TEXT = {
    "drift": ("дрейф", "drift"),
    "motion": ("полоса качки", "motion band"),
    "noise": ("шум", "noise"),
    "band": ("заданная полоса", "given band"),
}


def fmt(value, digits: int = 3) -> str:
    """A value to ``digits`` significant figures, trailing zeros kept ("0.360"); "—" if None."""
    if value is None:
        return "—"
    v = float(value)
    if not math.isfinite(v):
        return "—"
    if v == 0:
        return "0"
    if 1e-4 <= abs(v) < 1e6:
        places = max(0, digits - 1 - math.floor(math.log10(abs(v))))
        text = f"{v:.{places}f}"
        # Rounding can carry into the next decade (0.9996 → "1.000"): redo on the rounded value.
        r = float(text)
        if r != 0 and math.floor(math.log10(abs(r))) != math.floor(math.log10(abs(v))):
            places = max(0, digits - 1 - math.floor(math.log10(abs(r))))
            text = f"{r:.{places}f}"
        return text
    return f"{v:.{digits - 1}e}"


def _pct(p) -> str:
    # The one formatter of a risk (the web's ``risk`` filter calls it too).
    return risk_percent(p)


def _when(iso: str | None) -> str:
    if not iso:
        return "—"
    return iso.replace("T", " ")[:19] + (" UTC" if iso.endswith(("+00:00", "Z")) else "")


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


def render_certificate_pdf(
    *,
    number: str,
    figures: CertificateFigures | dict,
    decision: dict,
    signature: dict,
    verify_url: str,
    supersedes: dict | None = None,
) -> bytes:
    """Render the (unsigned) certificate PDF, one function per section (:data:`SECTIONS`).

    Parameters
    ----------
    number : str
        ``DE-YYYY-NNNNNN``.
    figures : CertificateFigures or dict
        The certificate's frozen figures (services.certificate_prepare); a stored dict is
        read with :meth:`CertificateFigures.from_dict`.
    decision : dict
        :meth:`dynerr_web.certificates.decision.Decision.to_dict` of the certificate.
    signature : dict
        ``prepared_by``, ``prepared_at``, ``signed_name``, ``signed_at`` (ISO), ``meaning``,
        ``record_sha256``, ``issued_on`` (ISO date), ``function``.
    verify_url : str
        The public verification page of this certificate.
    supersedes : dict, optional
        ``number``, ``revoked_at``, ``reason`` of the certificate this one replaces.

    Returns
    -------
    bytes
    """
    if not isinstance(figures, CertificateFigures):
        figures = CertificateFigures.from_dict(figures)
    register_fonts()
    cert = _Certificate(
        number=number,
        figures=figures,
        decision=decision,
        signature=signature,
        verify_url=verify_url,
        supersedes=supersedes,
    )
    doc = _Doc()
    for section in SECTIONS:
        section(doc, cert)
    dev = figures.device
    buf = io.BytesIO()
    pdf = SimpleDocTemplate(
        buf,
        pagesize=A4,
        leftMargin=18 * mm,
        rightMargin=18 * mm,
        topMargin=19 * mm,
        bottomMargin=21 * mm,
        title=f"Certificate {number}",
        author=settings.LAB_NAME,
        subject=f"Dynamic-mode error of {dev.model} #{dev.serial}",
        creator="dynerr",
        keywords=number,
    )
    pdf.build(doc.story, canvasmaker=_canvas_maker(number))
    return buf.getvalue()


# ---- the sections, in the order they are printed -------------------------------------------


def _title(doc: _Doc, c: _Certificate) -> None:
    """Title, number and issue date, the laboratory, its accreditation, what it replaces."""
    fg = c.figures
    doc.p("СЕРТИФИКАТ ИСПЫТАНИЙ ПОГРЕШНОСТИ В ДИНАМИЧЕСКОМ РЕЖИМЕ", doc.h1)
    doc.p("Dynamic-mode error test certificate", doc.h1en)
    doc.p(
        f"<b>№ / No. {escape(c.number)}</b> &nbsp;·&nbsp; дата выдачи / issued "
        f"{escape(c.signature.get('issued_on') or '—')}",
        ParagraphStyle("c", parent=doc.body, alignment=TA_CENTER, fontSize=10, leading=13),
    )
    doc.p(
        f"{escape(fg.lab.name)}, {escape(fg.lab.address)}",
        ParagraphStyle("c2", parent=doc.small, alignment=TA_CENTER),
    )
    _accreditation(doc, fg.accreditation)
    doc.story.append(Spacer(1, 3 * mm))
    sup = c.supersedes
    if sup:
        doc.p(
            f"<b>Заменяет сертификат / Supersedes certificate {escape(sup['number'])}"
            f"</b>, отозванный / revoked {escape(_when(sup.get('revoked_at')))}: "
            f"{escape(sup.get('reason') or '')}"
        )


def _accreditation(doc: _Doc, acc: Accreditation | None) -> None:
    """The accreditation body, number and mark (settings ``LAB_ACCREDITATION_*``), if any."""
    if not acc or not (acc.body or acc.number):
        return
    text = Paragraph(
        "Аккредитация / Accreditation: "
        f"<b>{escape(acc.body or '—')}</b>, № / No. <b>{escape(acc.number or '—')}"
        "</b>",
        ParagraphStyle("acc", parent=doc.small, alignment=TA_CENTER),
    )
    if acc.mark and Path(acc.mark).is_file():
        img = Image(acc.mark)
        scale = min(16 * mm / img.imageHeight, 40 * mm / img.imageWidth)
        img.drawHeight, img.drawWidth = img.imageHeight * scale, img.imageWidth * scale
        t = Table([[img, text]], colWidths=[44 * mm, 130 * mm], hAlign="CENTER")
        t.setStyle(TableStyle([("VALIGN", (0, 0), (-1, -1), "MIDDLE")]))
        doc.story.append(t)
    else:
        doc.story.append(text)


def _customer(doc: _Doc, c: _Certificate) -> None:
    """The customer and the order (ISO/IEC 17025 §7.8.2.1 e)."""
    cu = c.figures.customer
    if not cu:
        return
    doc.heading("Заказчик", "Customer")
    rows = [("Наименование / Name", f"<b>{escape(cu.name or '—')}</b>")]
    if cu.address:
        rows.append(("Адрес / Address", escape(cu.address).replace("\n", "<br/>")))
    if cu.contact:
        rows.append(("Контакт / Contact", escape(cu.contact)))
    rows.append(("Заказ / Order reference", escape(cu.order_reference or "—")))
    doc.kv(rows)


def _item(doc: _Doc, c: _Certificate) -> None:
    """The item tested (§7.8.2.1 f)."""
    dev = c.figures.device
    doc.heading("Объект испытаний", "Item tested")
    doc.kv(
        [
            ("Тип / Device type", escape(dev.type)),
            (
                "Изготовитель, модель / Manufacturer, model",
                f"{escape(dev.manufacturer)} {escape(dev.model)}",
            ),
            ("Заводской номер / Serial number", f"<b>{escape(dev.serial)}</b>"),
            ("Встроенное ПО / Firmware", escape(dev.firmware or "—")),
            ("Партия / Production batch", escape(dev.batch or "—")),
            ("Измеряемая величина / Quantity", escape(dev.quantity or "—")),
        ]
    )


def _dates(doc: _Doc, c: _Certificate) -> None:
    """Receipt, test and issue (§7.8.2.1 h, i)."""
    doc.heading("Даты", "Dates")
    doc.kv(
        [
            ("Получение / Receipt of the item", escape(c.figures.device.received_on or "—")),
            ("Испытание / Test", escape(_when(c.figures.run.tested_at))),
            ("Выдача / Issue", escape(_when(c.signature.get("signed_at")))),
        ]
    )


def _method(doc: _Doc, c: _Certificate) -> None:
    """The method, the analysis version and the spectral estimator's parameters."""
    m = c.figures.method
    lag = m.max_lag_s
    doc.heading("Метод", "Method")
    doc.kv(
        [
            ("Методика / Method", escape(METHOD_REFERENCE)),
            ("Версия анализа / Analysis version", escape(str(m.analysis_version))),
            (
                "Оценка спектра / Spectral estimator",
                escape(
                    f"{m.estimator}, window {m.window}"
                    + (f", max lag {fmt(lag)} s" if lag else "")
                    + (f", segment {m.nperseg} samples" if m.nperseg else "")
                ),
            ),
            (
                "Разрешение, число степеней свободы / Resolution, degrees of freedom",
                escape(
                    f"{fmt(m.resolution_hz)} Hz; ν(PSD) = {fmt(m.dof)}, ν(σ²) = {fmt(m.dof_sigma)}"
                ),
            ),
            (
                "Полоса качки / Motion band",
                escape(f"{fmt(m.motion_band_hz[0])} – {fmt(m.motion_band_hz[1])} Hz")
                if m.motion_band_hz
                else "—",
            ),
            ("Задержка / Latency", escape(m.latency_text or "—")),
        ]
    )


def _test_conditions(doc: _Doc, c: _Certificate) -> None:
    """Bench, its calibration, the profile and program, the record, the environment."""
    fg = c.figures
    b, prof, prog, res, mc = fg.bench, fg.profile, fg.program, fg.result, fg.motion_check
    doc.heading("Условия испытаний", "Test conditions")
    cal = (
        f"{b.calibration_certificate or '—'}, {b.calibrated_on or '—'} … {b.calibration_due or '—'}"
    )
    rows = [
        ("Стенд / Motion bench", escape(f"{b.code} — {b.name}, axis {b.axis}")),
        ("Эталонный датчик / Reference sensor", escape(b.reference_sensor or "—")),
        (
            "Поверка стенда / Bench calibration",
            escape(cal)
            + (
                " — действительна на дату испытания / valid on the test date"
                if b.in_calibration
                else ""
            ),
        ),
        (
            "Профиль волнения / Sea-state profile",
            escape(
                f"{prof.name} v{prof.version} ({prof.source}), band "
                f"{fmt(prof.band_hz[0])} – {fmt(prof.band_hz[1])} Hz, σ of motion "
                f"{fmt(prof.sigma_deg)}°"
            ),
        ),
    ]
    if prog:
        rows.append(
            (
                "Программа стенда / Bench program",
                escape(
                    f"{prog.code}, seed {prog.seed}, {prog.n_components} "
                    f"components, {fmt(prog.duration_s)} s, scale {fmt(prog.scale)}"
                ),
            )
        )
    rows += [
        (
            "Длительность, частота / Duration, sample rate",
            escape(f"{fmt(res.duration_s, 4)} s, {fmt(res.fs_hz, 4)} Hz, N = {res.n}"),
        ),
        (
            "Воспроизведение движения / Bench motion check",
            escape(f"{mc.status}: {mc.message or ''}") if mc else "—",
        ),
        *_environment_rows(fg.environment),
    ]
    doc.kv(rows)


_ENV_TEXT = {
    "temperature": "Температура окружающей среды / Ambient temperature",
    "humidity": "Относительная влажность / Relative humidity",
    "supply_voltage": "Напряжение питания / Supply voltage",
}


def _environment_rows(env: Environment | None) -> list[tuple[str, str]]:
    """The environmental conditions of the run (ISO/IEC 17025 §7.8.3.1 a) and their limits."""
    if not env:
        return []
    rows = [
        (_ENV_TEXT.get(i.name, i.name), escape(_environment_value(i)))
        for i in env.items
        if not (i.value is None and i.status == "not_recorded")
    ]
    if not rows:
        rows.append(
            ("Условия окружающей среды / Environmental conditions", "не записаны / not recorded")
        )
    return rows


def _environment_value(i: EnvironmentRow) -> str:
    value = "не записано / not recorded" if i.value is None else f"{i.value:g} {i.unit}"
    if i.column and i.min is not None:
        value += f" (столбец журнала / log column {i.column}: {i.min:g} … {i.max:g} {i.unit})"
    if i.low is not None or i.high is not None:
        value += (
            f" (допуск / limits {'—' if i.low is None else f'{i.low:g}'} … "
            f"{'—' if i.high is None else f'{i.high:g}'} {i.unit})"
        )
    return value


def _mean_interval_text(res) -> str:
    """The mean's 95 % interval from the long-run variance, or why there is none."""
    ci = getattr(res, "mean_ci95_deg", None)
    if not ci:
        return escape("не указан: результат старше / none: the result predates it")
    return escape(
        f"[{fmt(ci[0])}°, {fmt(ci[1])}°] (долговременная дисперсия / long-run variance: "
        f"u = {fmt(res.mean_u_deg)}°, ν = {fmt(res.mean_dof)})"
    )


def _results(doc: _Doc, c: _Certificate) -> None:
    """σ, its 95 % interval, σ from the time series, the mean and RMS; σ per band."""
    res = c.figures.result
    ci = res.sigma_ci95_deg or (None, None)
    unc = c.figures.uncertainty
    budget = unc.budget if unc is not None and unc.basis == "budget" else None
    if budget and budget.get("interval_deg"):
        # One interval: the budget's, which the decision uses (issue 17 item 5).
        lo, hi = budget["interval_deg"]
        interval = (
            "95 % интервал σ (бюджет неопределённости) / 95 % interval of σ (uncertainty budget)",
            f"[{_deg(lo)}, {_deg(hi)}]",
        )
    else:
        interval = (
            "95 % интервал σ, только выборка (χ²) / 95 % interval of σ, sampling only (χ²)",
            f"[{_deg(ci[0])}, {_deg(ci[1])}]",
        )
    doc.heading("Результаты", "Results")
    doc.kv(
        [
            (
                "СКО погрешности (спектральное) / Error σ (spectral, formula 1)",
                f"<b>σ = {_deg(res.sigma_deg)}</b>",
            ),
            interval,
            ("СКО по времени / σ from the time series", _deg(res.sigma_time_deg)),
            ("Среднее (систематическая) / Mean (systematic error)", _deg(res.mean_deg)),
            ("95 % интервал среднего / 95 % interval of the mean", _mean_interval_text(res)),
            ("СКП / RMS = √(mean² + σ²)", _deg(res.rms_deg)),
        ]
    )
    bands = [*res.bands, res.band] if res.band else list(res.bands)
    if not bands:
        return
    doc.story.append(Spacer(1, 2 * mm))
    doc.grid(
        ["Полоса / Band", "f₁ – f₂, Hz", "σ, °", "95 % σ, °", "доля / share"],
        [
            [
                escape(" / ".join(_BAND_TEXT.get(b["name"], (b["name"], b["name"])))),
                f"{fmt(b.get('f1_hz'))} – {fmt(b.get('f2_hz'))}",
                fmt(b.get("sigma_deg")),
                (
                    f"{fmt((b.get('ci95_deg') or [None])[0])} – "
                    f"{fmt((b.get('ci95_deg') or [None, None])[1])}"
                ),
                f"{100 * b.get('fraction', 0):.1f} %",
            ]
            for b in bands
        ],
        widths=[46 * mm, 34 * mm, 24 * mm, 36 * mm, 24 * mm],
    )


def _psd_figure(doc: _Doc, c: _Certificate) -> None:
    """The error PSD (formula 1) on log–log axes, the motion band dashed."""
    psd = c.figures.psd
    drawing = psd_drawing(
        psd.f_hz if psd else None,
        psd.G if psd else None,
        motion_band=c.figures.method.motion_band_hz,
    )
    if drawing is None:
        return
    doc.story.append(
        KeepTogether(
            [
                Paragraph(
                    "Спектральная плотность погрешности (формула 1) / Error power spectral "
                    "density (formula 1); штрихи — границы полосы качки / dashed: motion band",
                    doc.small,
                ),
                _Psd(drawing),
            ]
        )
    )


_BUDGET_ROW_TEXT = {
    "sampling": ("выборочная оценка σ (конечная запись)", "sampling of σ (finite record)"),
    "reference": ("случайная погрешность эталона", "reference's random error"),
    "scale": ("погрешность масштаба эталона", "reference's scale error"),
    "timing": ("сдвиг времени эталон – прибор", "time offset reference – device"),
    "resolution": ("разрешение прибора", "device resolution"),
    "reference_noise": ("заявленный белый шум эталона", "reference's stated white noise"),
}
_DISTRIBUTION_TEXT = {
    "t": "Student t",
    "normal": "normal",
    "rectangular": "rectangular",
    "triangular": "triangular",
    "one-sided rectangular": "one-sided rect.",
    "stated": "stated",
    "in σ as read": "in σ as read",
}
_UNIT_TEXT = {"deg": "°", "deg²": " deg²", "s": " s", "1": ""}


def _dof_text(v) -> str:
    return "∞" if v is None else fmt(v)


def _budget_of(unc: Uncertainty | None) -> dict | None:
    """The GUM budget the certificate decided with, or None (χ² interval only)."""
    return unc.budget if unc is not None and unc.basis == "budget" else None


def _budget(doc: _Doc, c: _Certificate) -> None:
    """The uncertainty budget table (GUM / EA-4/02), or why there is none."""
    unc = c.figures.uncertainty
    doc.heading("Бюджет неопределённости σ", "Uncertainty budget of σ")
    if _budget_of(unc) is None:
        reason = (unc.reason if unc else None) or "no uncertainty budget"
        doc.p(
            escape(
                "Бюджет неопределённости не рассчитан; U — только выборочная составляющая "
                f"(U = σ_hi − σ) / No uncertainty budget: {reason}"
            ),
            doc.small,
        )
        return
    b = unc.budget
    rows = b.get("rows") or []
    shown = [row_uncertainty(r) for r in rows]
    variances = any(u["u_variance_deg2"] is not None for u in shown)
    doc.grid(
        [
            "Составляющая / Contribution",
            "Тип / Type",
            "Распределение / Distribution",
            "u(xᵢ)",
            *(["u(vᵢ), deg²"] if variances else []),
            "cᵢ",
            "uᵢ(σ), °",
            "νᵢ",
        ],
        [
            [
                escape(" / ".join(_BUDGET_ROW_TEXT.get(r["key"], (r["name"], r["name"])))),
                r["source"],
                escape(_DISTRIBUTION_TEXT.get(r["distribution"], r["distribution"])),
                escape(f"{fmt(u['u'])}{_UNIT_TEXT.get(u['unit'], ' ' + u['unit'])}".strip()),
                *([fmt(u["u_variance_deg2"])] if variances else []),
                fmt(r["c"]),
                fmt(r["u_sigma_deg"]),
                _dof_text(r.get("dof")),
            ]
            for r, u in zip(rows, shown, strict=True)
        ],
        widths=(
            [42 * mm, 12 * mm, 28 * mm, 20 * mm, 18 * mm, 16 * mm, 20 * mm, 16 * mm]
            if variances
            else [50 * mm, 12 * mm, 28 * mm, 24 * mm, 20 * mm, 20 * mm, 18 * mm]
        ),
    )
    if variances:
        doc.p(
            escape(
                "Случайная погрешность эталона и разрешение прибора входят в σ как дисперсии: "
                "u(xᵢ) — стандартная неопределённость угла, °; cᵢ умножается на u(vᵢ) / "
                "The reference's random error and the device's resolution enter σ as "
                "variances: u(xᵢ) is the angle's standard uncertainty, °; cᵢ multiplies u(vᵢ)."
            ),
            doc.small,
        )
    doc.kv(_budget_rows(b))
    doc.p(
        "JCGM 100:2008 (GUM), EA-4/02 M:2022; составляющие независимы / the inputs are "
        "independent; ν = ∞ for a stated limit.",
        doc.small,
    )


def _budget_rows(b: dict) -> list[tuple[str, str]]:
    p = b.get("coverage") or 0.95
    k_how = (
        "по свёртке распределений / from the convolved distributions"
        if b.get("k_method") == "convolution"
        else "по распределению Стьюдента / Student's t"
    )
    lo, hi = b.get("interval_deg") or [None, None]
    return [
        (
            "Суммарная стандартная неопределённость / Combined standard uncertainty",
            f"u<sub>c</sub> = {_deg(b.get('u_c_deg'))}",
        ),
        (
            "Эффективное число степеней свободы / Effective degrees of freedom",
            escape(f"ν_eff = {_dof_text(b.get('dof_eff'))} (Welch–Satterthwaite)"),
        ),
        (
            "Коэффициент охвата / Coverage factor",
            escape(f"k = {fmt(b.get('k'))}, {k_how}; P = {100 * p:.0f} %"),
        ),
        (
            "Расширенная неопределённость / Expanded uncertainty",
            f"<b>U = k·u<sub>c</sub> = {_deg(b.get('U_deg'))}</b> "
            + escape(f"(P = {100 * p:.0f} %)"),
        ),
        (
            "Интервал охвата σ / Coverage interval of σ",
            escape(
                f"[{fmt(lo)}°, {fmt(hi)}°], P = {100 * p:.0f} %; σ не исправлено / σ not "
                f"corrected (mean shift {fmt(b.get('shift_deg'))}°)"
            ),
        ),
        ("Данные эталона / Reference data", escape(_reference_text(b.get("reference") or {}))),
    ]


def _reference_text(ref: dict) -> str:
    return (
        f"{ref.get('source') or '—'}: U_ref = {fmt(ref.get('ref_uncertainty_deg'))}° "
        f"(k = {fmt(ref.get('ref_k'))}), scale ±{fmt(ref.get('scale_error'))}, "
        f"timing ±{fmt(ref.get('timing_s'))} s, resolution {fmt(ref.get('resolution_deg'))}°"
    )


def _deterministic(doc: _Doc, c: _Certificate) -> None:
    """The RMS error table of the device's deterministic (harmonic) series, if any."""
    det = c.figures.deterministic
    if not det or not det.rms_deg:
        return
    doc.heading("Детерминированные испытания", "Deterministic (harmonic) test")
    periods = det.periods_s or []
    doc.grid(
        ["A, ° \\ T, s"] + [fmt(p) for p in periods],
        [
            [f"±{fmt(a)}"] + [fmt(v) for v in row]
            for a, row in zip(det.amplitudes_deg or [], det.rms_deg, strict=False)
        ],
    )
    doc.p(
        "СКП погрешности при гармоническом движении, ° / RMS error under sinusoidal motion, deg",
        doc.small,
    )


def _sea_trials(doc: _Doc, c: _Certificate) -> None:
    """The sea trials of the device model under the profile, if any."""
    trials = c.figures.sea_trials
    if not trials:
        return
    doc.heading("Морские испытания", "Sea trials")
    doc.grid(
        ["Испытание / Trial", "Судно / Vessel", "Дата / Date", "Эталон / Reference", "σ, °"],
        [
            [
                escape(t.name),
                escape(t.vessel or ""),
                escape(t.date or ""),
                escape(t.reference_instrument or ""),
                fmt(t.sigma_deg),
            ]
            for t in trials
        ],
        widths=[44 * mm, 36 * mm, 22 * mm, 50 * mm, 20 * mm],
    )


def _k_text(k: float) -> tuple[str, str]:
    if math.isclose(k, 2.0):
        return (
            "k = 2: граница 95 % гауссовой погрешности",
            "k = 2: 95 % bound of a Gaussian error",
        )
    if math.isclose(k, math.sqrt(2.0)):
        return (
            "k = √2: амплитуда синусоидальной погрешности",
            "k = √2: amplitude of a sinusoidal error",
        )
    if math.isclose(k, 1.0):
        return ("k = 1: предел для σ", "k = 1: the limit is on σ")
    return (f"k = {fmt(k)}", f"k = {fmt(k)}")


def _conformity(doc: _Doc, c: _Certificate) -> None:
    """Statement of conformity: the tolerance and rule, the criteria, the verdict (ILAC-G8)."""
    doc.heading("Заключение о соответствии", "Statement of conformity")
    doc.kv(_conformity_rows(c.figures.tolerance, c.decision, c.figures.uncertainty))
    doc.story.append(Spacer(1, 2 * mm))
    _criteria(doc, c.decision)
    _verdict(doc, c.figures.tolerance, c.decision)


def _limits_text(tol: ToleranceFigures) -> str:
    band = tol.band_hz
    return (
        f"k·σ ≤ {fmt(tol.limit_deg)}°"
        + (
            f"; k·σ in {fmt(band[0])} – "
            f"{fmt(band[1]) if band[1] is not None else 'fs/2'} Hz ≤ "
            f"{fmt(tol.band_limit_deg)}°"
            if band and tol.band_limit_deg
            else ""
        )
        + (f"; |mean| ≤ {fmt(tol.mean_limit_deg)}°" if tol.mean_limit_deg else "")
    )


def _conformity_rows(
    tol: ToleranceFigures, decision: dict, unc: Uncertainty | None
) -> list[tuple[str, str]]:
    rule = decision["rule"]
    k_ru, k_en = _k_text(tol.k)
    rows = [
        ("Допуск / Tolerance", escape(tol.name)),
        ("Источник / Source clause", escape(tol.source_clause or "—")),
        (
            "Сравнение σ с пределом / How σ is compared",
            escape(f"{k_ru}; {k_en}. {tol.comparison_note or ''}"),
        ),
        ("Пределы / Limits", escape(_limits_text(tol))),
        (
            "Правило принятия решения / Decision rule",
            escape(" / ".join(RULE_TEXT[rule]))
            + escape(f" — fixed {_when(tol.fixed_at)}, before the test run was recorded"),
        ),
    ]
    budget = _budget_of(unc)
    rows.append(
        (
            "Шум эталона / Reference noise",
            escape(_noise_text(budget) if budget is not None else "")
            or escape("не оценивался: нет бюджета неопределённости / not assessed: no budget"),
        )
    )
    if rule != "simple":
        rows.append(("Неопределённость / Uncertainty", _uncertainty_text(budget, unc)))
    rows.append(
        (
            "Риск ложного принятия / False-accept risk",
            _risk_text(budget, decision.get("risk_false_accept"), decision.get("risk_model")),
        )
    )
    return rows


def _uncertainty_text(budget: dict | None, unc: Uncertainty | None) -> str:
    if budget is not None:
        p = budget.get("coverage") or 0.95
        return escape(
            f"из бюджета неопределённости: U = k·u_c = {fmt(budget['U_deg'])}°, "
            f"k = {fmt(budget['k'])}, P = {100 * p:.0f} %; U₊ = σ_hi − σ "
            f"по интервалу охвата / from the uncertainty budget: U = k·u_c = "
            f"{fmt(budget['U_deg'])}°, k = {fmt(budget['k'])}, coverage "
            f"probability {100 * p:.0f} %; U₊ = σ_hi − σ of the coverage "
            f"interval; guard band w = k·U₊"
        )
    reason = unc.reason if unc is not None else None
    return escape(
        "U = σ_hi − σ: верхняя сторона 95 % интервала σ (он несимметричен; "
        "для верхнего предела только заниженное σ ведёт к ложному "
        "принятию) / U = σ_hi − σ: the upper side of the 95 % interval of σ "
        "(the interval is asymmetric, and for an upper limit only an "
        "understated σ leads to a false acceptance); guard band w = k·U"
        + (f". {reason}" if reason else "")
    )


def _noise_text(budget: dict) -> str:
    """How the reference's reading noise is treated (stated s, or unknown in [0, u²])."""
    how = budget.get("reference_noise")
    if how is None:  # a budget stored before issue 18 took any noise as unknown
        how = "unknown" if (budget.get("reference") or {}).get("u_ref_deg") else "none"
    if how == "stated":
        s = (budget.get("reference") or {}).get("ref_noise_deg")
        return (
            f"шум эталона задан (s = {fmt(s)}°), σ исправлена: σ² = σ̂² − s² / the "
            f"reference's noise is stated (s = {fmt(s)}°) and σ is corrected for it: "
            f"σ² = σ̂² − s². "
        )
    if how == "unknown":
        return (
            "шум эталона неизвестен: его дисперсия принята равномерной на [0, u²] / the "
            "reference's noise is unknown: its variance is taken as rectangular on [0, u²]. "
        )
    return (
        "эталон не указывает неопределённость показаний / the bench states no reading "
        "uncertainty of its reference. "
    )


def _risk_text(budget: dict | None, risk, model: str | None = None) -> str:
    """How the false-accept risk was computed, by the model stored with the decision (a
    decision stored before the model was recorded is described as it was then)."""
    if model is None:  # decisions before analysis.conformity
        if budget is not None:
            return escape(
                "P(σ > L/k) при σ ~ σ̂ + s + u_c·t(ν_eff) / with σ ~ σ̂ + s + "
                "u_c·t(ν_eff); сумма по принятым критериям / summed over the "
                "accepted criteria: " + _pct(risk)
            )
        return escape(
            "P(σ > L/k | σ̂) = F_χ²(ν·σ̂²·k²/L²), ν = ν(σ²); сумма по принятым "
            "критериям / summed over the accepted criteria: " + _pct(risk)
        )
    r2 = "10/ν" if model in RISK_MODELS_V2 else "20/ν"
    how = (
        f"P(σ > L/k | σ̂) при σ̂²·ν′/σ² ~ χ²(ν′), ν′ усреднено по оценке ν (r² = {r2})"
        + (", со строками типа B бюджета (Монте-Карло)" if budget is not None else "")
        + f" / with σ̂²·ν′/σ² ~ χ²(ν′), ν′ averaged over the estimate of ν (r² = {r2})"
        + (", with the budget's type B rows (Monte Carlo)" if budget is not None else "")
    )
    if model not in RISK_MODELS_V2:
        how += (
            "; с учётом дисперсии, удалённой центрированием; неизвестный шум эталона не "
            "вычитается / with the variance the centring removed given back; an unknown "
            "reference noise is not subtracted"
        )
    return escape(how + "; сумма по критериям / summed over the criteria: " + _pct(risk))


def _criterion_row(c: dict, rule: str) -> list[str]:
    return [
        escape(
            " / ".join(_CRITERION_TEXT.get(c["name"], (c["name"], c["name"])))
            + ("" if c["rule"] == rule else " (simple)")
        ),
        f"{fmt(c['quantity'])}°",
        f"{fmt(c['limit'])}°",
        (
            "—"
            if c["u_plus"] is None
            else f"{fmt(c['k'] * c['u_plus'])} / {fmt(c['k'] * c['u_minus'])}°"
        ),
        f"{fmt(c['guard_band'])}°",
        f"{fmt(c['acceptance_limit'])}°",
        escape(" / ".join(VERDICT_TEXT[c["verdict"]])),
        ("PFA " + _pct(c["risk_false_accept"]))
        if c["risk_false_accept"] is not None
        else ("PFR " + _pct(c["risk_false_reject"]))
        if c["risk_false_reject"] is not None
        else "—",
    ]


def _criteria(doc: _Doc, decision: dict) -> None:
    """One row per criterion: measured, L, U, guard band, acceptance limit, verdict, risk."""
    doc.grid(
        [
            "Критерий / Criterion",
            "Измерено / Measured",
            "L",
            "U₊ / U₋",
            "w",
            "Предел принятия / Acceptance limit",
            "Решение / Verdict",
            "Риск / Risk",
        ],
        [_criterion_row(c, decision["rule"]) for c in decision["criteria"]],
        widths=[28 * mm, 20 * mm, 15 * mm, 22 * mm, 15 * mm, 24 * mm, 30 * mm, 20 * mm],
    )
    if any(
        c["name"] == "mean" and c.get("uncertainty_basis") == "long-run variance"
        for c in decision["criteria"]
    ):
        doc.p(
            "|mean| решается по тому же правилу с неопределённостью среднего из долговременной "
            "дисперсии погрешности (её спектральной плотности на 0 Гц) / |mean| is decided by "
            "the same rule with the mean's uncertainty from the error's long-run variance (its "
            "spectral density at 0 Hz).",
            doc.small,
        )
    elif any(c["name"] == "mean" for c in decision["criteria"]):
        doc.p(
            "|mean| сравнивается по правилу простого принятия: анализ не даёт его "
            "неопределённости / |mean| is decided by simple acceptance: the analysis gives no "
            "uncertainty for it.",
            doc.small,
        )


_STATEMENT = {
    "pass": ("соответствует", "conforms to"),
    "conditional_pass": (
        "условно соответствует (измеренное значение в пределе, но его 95 % "
        "интервал выходит за предел)",
        "conditionally conforms (the measured value is within the limit but "
        "its 95 % interval crosses it) to",
    ),
    "conditional_fail": (
        "условно не соответствует (измеренное значение вне предела, но его "
        "95 % интервал заходит в предел)",
        "conditionally does not conform (the measured value exceeds the limit "
        "but its 95 % interval reaches into it) to",
    ),
    "fail": ("не соответствует", "does not conform to"),
}


def statement_risk_text(decision: dict) -> str:
    """The risks the decision computed, bilingual: the summed false-accept risk of an accepted
    device and each criterion's false-accept (or false-reject) risk, all through
    :func:`dynerr_web.core.numbers.risk_percent` (the web's ``risk`` filter)."""
    parts = []
    for c in decision["criteria"]:
        ru, en = _CRITERION_TEXT.get(c["name"], (c["name"], c["name"]))
        name = ru if ru == en else f"{ru} / {en}"
        if c.get("risk_false_accept") is not None:
            parts.append(f"{name}: PFA {_pct(c['risk_false_accept'])}")
        elif c.get("risk_false_reject") is not None:
            parts.append(f"{name}: PFR {_pct(c['risk_false_reject'])}")
    total = decision.get("risk_false_accept")
    head = (
        f"Риск ложного принятия / false-accept risk {_pct(total)} "
        "(сумма по критериям / summed over the criteria)"
        if total is not None
        else "Прибор не принят / the device is not accepted"
    )
    return head + ("; " + "; ".join(parts) if parts else "") + "."


def _verdict(doc: _Doc, tol: ToleranceFigures, decision: dict) -> None:
    """The verdict, and one sentence in each language stating it against the σ limit."""
    rule, verdict = decision["rule"], decision["verdict"]
    ru, en = VERDICT_TEXT[verdict]
    sig = next(c for c in decision["criteria"] if c["name"] == "sigma")
    doc.story.append(Spacer(1, 2 * mm))
    doc.p(f"Решение / Verdict: {escape(ru)} / {escape(en)}", doc.verdict)
    doc.p(
        escape(
            f"Прибор {_STATEMENT[verdict][0]} допуску «{tol.name}» по правилу "
            f"«{RULE_TEXT[rule][0]}»: k·σ = {fmt(sig['quantity'])}° при пределе "
            f"{fmt(sig['limit'])}° (предел принятия {fmt(sig['acceptance_limit'])}°)."
        )
        + "<br/>"
        + escape(
            f"The device {_STATEMENT[verdict][1]} the tolerance “{tol.name}” under "
            f"{RULE_TEXT[rule][1]}: k·σ = {fmt(sig['quantity'])}° against the limit "
            f"{fmt(sig['limit'])}° (acceptance limit {fmt(sig['acceptance_limit'])}°)."
        )
        + "<br/>"
        + escape(statement_risk_text(decision))
    )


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
SECTIONS = (
    _title,
    _customer,
    _item,
    _dates,
    _method,
    _test_conditions,
    _results,
    _psd_figure,
    _budget,
    _deterministic,
    _sea_trials,
    _conformity,
    _signatures,
    _time_stamp,
    _raw_data,
    _verification,
)
