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

from dynerr_web.core.pdf_fonts import FONT, FONT_BOLD, FONT_MONO, register_fonts

__all__ = ["FONT", "METHOD_REFERENCE", "VERDICT_TEXT", "fmt", "render_certificate_pdf"]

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
    "guarded": ("принятие с защитной полосой w = U (ILAC-G8 §4.2.2)",
                "guarded acceptance, guard band w = U (ILAC-G8 §4.2.2)"),
    "non_binary": ("недвоичное правило: соответствует / условно соответствует / условно не "
                   "соответствует / не соответствует (ILAC-G8 §4.2.3)",
                   "non-binary rule: pass / conditional pass / conditional fail / fail "
                   "(ILAC-G8 §4.2.3)"),
}
_CRITERION_TEXT = {"sigma": ("k·σ", "k·σ"), "band_sigma": ("k·σ в полосе", "k·σ in band"),
                   "mean": ("|среднее|", "|mean|")}
_BAND_TEXT = {"drift": ("дрейф", "drift"), "motion": ("полоса качки", "motion band"),
              "noise": ("шум", "noise"), "band": ("заданная полоса", "given band")}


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
    if p is None:
        return "—"
    p = 100.0 * float(p)
    return "< 0.01 %" if 0 < p < 0.01 else f"{p:.2f} %"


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
            self.drawString(18 * mm, 12 * mm,
                            f"{number} · страница {self._pageNumber} из {total} / "
                            f"page {self._pageNumber} of {total}")
            self.setFont(FONT, 6.5)
            self.drawString(
                18 * mm, 9 * mm,
                "Результаты относятся только к испытанному образцу / "
                "The results relate only to the item tested")
            self.drawString(
                18 * mm, 6.2 * mm,
                "Частичное воспроизведение без разрешения лаборатории запрещено / Not to be "
                "reproduced except in full without the written approval of the laboratory")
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
    pts = [(math.log10(a), math.log10(b)) for a, b in zip(f or [], G or [], strict=False)
           if a is not None and b is not None and a > 0 and b > 0]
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
                d.add(Line(x, lp.y, x, lp.y + lp.height, strokeColor=colors.HexColor("#c2410c"),
                           strokeDashArray=[3, 2], strokeWidth=0.7))
    d.add(String(lp.x + lp.width / 2, 2 * mm, "f, Гц / Hz", fontName=FONT, fontSize=7.5,
                 textAnchor="middle"))
    d.add(String(2 * mm, height - 4 * mm,
                 "G(f), град²/Гц / deg²/Hz (односторонняя / one-sided)", fontName=FONT,
                 fontSize=7.5))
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
        self.mono = ParagraphStyle("mono", parent=base, fontName=FONT_MONO, fontSize=6.8,
                                   leading=8.6)
        self.h1 = ParagraphStyle("h1", parent=base, fontName=FONT_BOLD, fontSize=13.5,
                                 leading=17, alignment=TA_CENTER, spaceAfter=2)
        self.h1en = ParagraphStyle("h1en", parent=self.h1, fontSize=11.5, leading=14)
        self.h2 = ParagraphStyle("h2", parent=base, fontName=FONT_BOLD, fontSize=9.8,
                                 leading=12.5, spaceBefore=7, spaceAfter=3,
                                 textColor=colors.HexColor("#17324d"), keepWithNext=1)
        self.verdict = ParagraphStyle("verdict", parent=base, fontName=FONT_BOLD, fontSize=12,
                                      leading=15)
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
        t.setStyle(TableStyle([
            ("VALIGN", (0, 0), (-1, -1), "TOP"),
            ("LINEBELOW", (0, 0), (-1, -1), 0.25, colors.HexColor("#d5dbe2")),
            ("TOPPADDING", (0, 0), (-1, -1), 1.6), ("BOTTOMPADDING", (0, 0), (-1, -1), 1.6),
            ("LEFTPADDING", (0, 0), (-1, -1), 2),
        ]))
        self.story.append(t)

    def grid(self, header, rows, widths=None, style=None):
        st = style or self.small
        data = [[Paragraph(h, st) for h in header]]
        data += [[Paragraph(c, st) for c in r] for r in rows]
        t = Table(data, colWidths=widths, hAlign="LEFT", repeatRows=1)
        t.setStyle(TableStyle([
            ("GRID", (0, 0), (-1, -1), 0.3, colors.HexColor("#b9c2cc")),
            ("BACKGROUND", (0, 0), (-1, 0), colors.HexColor("#eef2f6")),
            ("VALIGN", (0, 0), (-1, -1), "TOP"),
            ("TOPPADDING", (0, 0), (-1, -1), 1.5), ("BOTTOMPADDING", (0, 0), (-1, -1), 1.5),
        ]))
        self.story.append(t)


def _deg(v, digits=3) -> str:
    return "—" if v is None else f"{fmt(v, digits)}°"


def render_certificate_pdf(*, number: str, figures: dict, decision: dict, signature: dict,
                           verify_url: str, supersedes: dict | None = None) -> bytes:
    """Render the (unsigned) certificate PDF.

    Parameters
    ----------
    number : str
        ``DE-YYYY-NNNNNN``.
    figures : dict
        The certificate's frozen figures (services.certificate_prepare).
    decision : dict
        :meth:`dynerr_web.certificates.decision.Decision.to_dict` of the certificate.
    signature : dict
        ``prepared_by``, ``prepared_at``, ``signed_name``, ``signed_at`` (ISO), ``meaning``,
        ``record_sha256``, ``issued_on`` (ISO date).
    verify_url : str
        The public verification page of this certificate.
    supersedes : dict, optional
        ``number``, ``revoked_at``, ``reason`` of the certificate this one replaces.

    Returns
    -------
    bytes
    """
    register_fonts()
    doc = _Doc()
    fg = figures
    dev, run, bench = fg["device"], fg["run"], fg["bench"]
    prof, prog, meth, res = fg["profile"], fg.get("program"), fg["method"], fg["result"]
    tol = fg["tolerance"]

    doc.p("СЕРТИФИКАТ ИСПЫТАНИЙ ПОГРЕШНОСТИ В ДИНАМИЧЕСКОМ РЕЖИМЕ", doc.h1)
    doc.p("Dynamic-mode error test certificate", doc.h1en)
    doc.p(f"<b>№ / No. {escape(number)}</b> &nbsp;·&nbsp; дата выдачи / issued "
          f"{escape(signature.get('issued_on') or '—')}", ParagraphStyle(
              "c", parent=doc.body, alignment=TA_CENTER, fontSize=10, leading=13))
    doc.p(f"{escape(fg['lab']['name'])}, {escape(fg['lab']['address'])}",
          ParagraphStyle("c2", parent=doc.small, alignment=TA_CENTER))
    _accreditation(doc, fg.get("accreditation"))
    doc.story.append(Spacer(1, 3 * mm))
    if supersedes:
        doc.p(f"<b>Заменяет сертификат / Supersedes certificate {escape(supersedes['number'])}"
              f"</b>, отозванный / revoked {escape(_when(supersedes.get('revoked_at')))}: "
              f"{escape(supersedes.get('reason') or '')}")

    _customer(doc, fg.get("customer"))

    doc.heading("Объект испытаний", "Item tested")
    doc.kv([
        ("Тип / Device type", escape(dev["type"])),
        ("Изготовитель, модель / Manufacturer, model",
         f"{escape(dev['manufacturer'])} {escape(dev['model'])}"),
        ("Заводской номер / Serial number", f"<b>{escape(dev['serial'])}</b>"),
        ("Встроенное ПО / Firmware", escape(dev.get("firmware") or "—")),
        ("Партия / Production batch", escape(dev.get("batch") or "—")),
        ("Измеряемая величина / Quantity", escape(dev.get("quantity") or "—")),
    ])

    doc.heading("Даты", "Dates")
    doc.kv([
        ("Получение / Receipt of the item", escape(dev.get("received_on") or "—")),
        ("Испытание / Test", escape(_when(run["tested_at"]))),
        ("Выдача / Issue", escape(_when(signature.get("signed_at")))),
    ])

    doc.heading("Метод", "Method")
    lag = meth.get("max_lag_s")
    doc.kv([
        ("Методика / Method", escape(METHOD_REFERENCE)),
        ("Версия анализа / Analysis version", escape(str(meth.get("analysis_version")))),
        ("Оценка спектра / Spectral estimator",
         escape(f"{meth.get('estimator')}, window {meth.get('window')}"
                + (f", max lag {fmt(lag)} s" if lag else "")
                + (f", segment {meth.get('nperseg')} samples" if meth.get("nperseg") else ""))),
        ("Разрешение, число степеней свободы / Resolution, degrees of freedom",
         escape(f"{fmt(meth.get('resolution_hz'))} Hz; ν(PSD) = {fmt(meth.get('dof'))}, "
                f"ν(σ²) = {fmt(meth.get('dof_sigma'))}")),
        ("Полоса качки / Motion band",
         escape(f"{fmt(meth['motion_band_hz'][0])} – {fmt(meth['motion_band_hz'][1])} Hz")
         if meth.get("motion_band_hz") else "—"),
        ("Задержка / Latency", escape(meth.get("latency_text") or "—")),
    ])

    doc.heading("Условия испытаний", "Test conditions")
    cal = (f"{bench.get('calibration_certificate') or '—'}, "
           f"{bench.get('calibrated_on') or '—'} … {bench.get('calibration_due') or '—'}")
    rows = [
        ("Стенд / Motion bench", escape(f"{bench['code']} — {bench['name']}, axis "
                                        f"{bench['axis']}")),
        ("Эталонный датчик / Reference sensor", escape(bench.get("reference_sensor") or "—")),
        ("Поверка стенда / Bench calibration",
         escape(cal) + (" — действительна на дату испытания / valid on the test date"
                        if bench.get("in_calibration") else "")),
        ("Профиль волнения / Sea-state profile",
         escape(f"{prof['name']} v{prof['version']} ({prof.get('source')}), band "
                f"{fmt(prof['band_hz'][0])} – {fmt(prof['band_hz'][1])} Hz, σ of motion "
                f"{fmt(prof.get('sigma_deg'))}°")),
    ]
    if prog:
        rows.append(("Программа стенда / Bench program",
                     escape(f"{prog['code']}, seed {prog['seed']}, {prog['n_components']} "
                            f"components, {fmt(prog['duration_s'])} s, scale "
                            f"{fmt(prog.get('scale'))}")))
    mc = fg.get("motion_check")
    rows += [
        ("Длительность, частота / Duration, sample rate",
         escape(f"{fmt(res['duration_s'], 4)} s, {fmt(res['fs_hz'], 4)} Hz, "
                f"N = {res['n']}")),
        ("Воспроизведение движения / Bench motion check",
         escape(f"{mc.get('status')}: {mc.get('message') or ''}") if mc else "—"),
        *_environment_rows(fg.get("environment")),
    ]
    doc.kv(rows)

    doc.heading("Результаты", "Results")
    ci = res.get("sigma_ci95_deg") or [None, None]
    doc.kv([
        ("СКО погрешности (спектральное) / Error σ (spectral, formula 1)",
         f"<b>σ = {_deg(res['sigma_deg'])}</b>"),
        ("95 % интервал σ / 95 % interval of σ", f"[{_deg(ci[0])}, {_deg(ci[1])}]"),
        ("СКО по времени / σ from the time series", _deg(res.get("sigma_time_deg"))),
        ("Среднее (систематическая) / Mean (systematic error)", _deg(res.get("mean_deg"))),
        ("СКП / RMS = √(mean² + σ²)", _deg(res.get("rms_deg"))),
    ])
    bands = res.get("bands") or []
    if res.get("band"):
        bands = [*bands, res["band"]]
    if bands:
        doc.story.append(Spacer(1, 2 * mm))
        doc.grid(
            ["Полоса / Band", "f₁ – f₂, Hz", "σ, °", "95 % σ, °", "доля / share"],
            [[escape(" / ".join(_BAND_TEXT.get(b["name"], (b["name"], b["name"])))),
              f"{fmt(b.get('f1_hz'))} – {fmt(b.get('f2_hz'))}", fmt(b.get("sigma_deg")),
              (f"{fmt((b.get('ci95_deg') or [None])[0])} – "
               f"{fmt((b.get('ci95_deg') or [None, None])[1])}"),
              f"{100 * b.get('fraction', 0):.1f} %"] for b in bands],
            widths=[46 * mm, 34 * mm, 24 * mm, 36 * mm, 24 * mm])
    drawing = psd_drawing((fg.get("psd") or {}).get("f_hz"), (fg.get("psd") or {}).get("G"),
                          motion_band=meth.get("motion_band_hz"))
    if drawing is not None:
        doc.story.append(KeepTogether([
            Paragraph("Спектральная плотность погрешности (формула 1) / Error power spectral "
                      "density (formula 1); штрихи — границы полосы качки / dashed: motion band",
                      doc.small),
            _Psd(drawing)]))

    _budget(doc, fg.get("uncertainty"))

    det = fg.get("deterministic")
    if det and det.get("rms_deg"):
        doc.heading("Детерминированные испытания", "Deterministic (harmonic) test")
        periods = det.get("periods_s") or []
        doc.grid(["A, ° \\ T, s"] + [fmt(p) for p in periods],
                 [[f"±{fmt(a)}"] + [fmt(v) for v in row]
                  for a, row in zip(det.get("amplitudes_deg") or [], det["rms_deg"],
                                    strict=False)])
        doc.p("СКП погрешности при гармоническом движении, ° / RMS error under sinusoidal "
              "motion, deg", doc.small)
    trials = fg.get("sea_trials") or []
    if trials:
        doc.heading("Морские испытания", "Sea trials")
        doc.grid(["Испытание / Trial", "Судно / Vessel", "Дата / Date",
                  "Эталон / Reference", "σ, °"],
                 [[escape(t["name"]), escape(t.get("vessel") or ""), escape(t.get("date") or ""),
                   escape(t.get("reference_instrument") or ""), fmt(t.get("sigma_deg"))]
                  for t in trials], widths=[44 * mm, 36 * mm, 22 * mm, 50 * mm, 20 * mm])

    _conformity(doc, tol, decision, fg.get("uncertainty"))
    _signatures(doc, signature)
    _time_stamp(doc, fg.get("signature"))

    doc.heading("Исходные данные", "Raw data (SHA-256)")
    doc.grid(["Файл / File", "Роль / Role", "Байт / Bytes", "SHA-256"],
             [[escape(r["name"]), escape(r.get("role") or ""), str(r.get("size", "")),
               f"<font name='{FONT_MONO}'>{r['sha256']}</font>"]
              for r in fg.get("raw_files") or []],
             widths=[42 * mm, 24 * mm, 16 * mm, 92 * mm])
    doc.p(escape(f"Analysis result content hash (SHA-256): {res.get('content_sha256', '')}"),
          doc.mono)
    head = fg.get("audit_head")
    if head:
        doc.p(escape(f"Журнал аудита / Audit trail head at signing: #{head['seq']} "
                     f"{head['hash']}"), doc.mono)

    doc.heading("Проверка подлинности", "Verification")
    qr = qr_drawing(verify_url)
    t = Table([[_Psd(qr), Paragraph(
        f"Проверить сертификат и его электронную подпись / Verify this certificate and its "
        f"signature:<br/><font name='{FONT_MONO}'>{escape(verify_url)}</font><br/>"
        "Страница показывает, действителен ли сертификат или отозван, и проверяет "
        "загруженный PDF / The page shows whether it is valid or revoked and checks an "
        "uploaded PDF.", doc.body)]], colWidths=[34 * mm, 140 * mm], hAlign="LEFT")
    t.setStyle(TableStyle([("VALIGN", (0, 0), (-1, -1), "MIDDLE")]))
    doc.story.append(t)
    doc.story.append(Spacer(1, 4 * mm))
    doc.p("<b>Конец сертификата / End of certificate</b>",
          ParagraphStyle("end", parent=doc.body, alignment=TA_CENTER))

    buf = io.BytesIO()
    pdf = SimpleDocTemplate(
        buf, pagesize=A4, leftMargin=18 * mm, rightMargin=18 * mm, topMargin=19 * mm,
        bottomMargin=21 * mm, title=f"Certificate {number}", author=settings.LAB_NAME,
        subject=f"Dynamic-mode error of {dev['model']} #{dev['serial']}",
        creator="dynerr", keywords=number,
    )
    pdf.build(doc.story, canvasmaker=_canvas_maker(number))
    return buf.getvalue()


def _k_text(k: float) -> tuple[str, str]:
    if math.isclose(k, 2.0):
        return ("k = 2: граница 95 % гауссовой погрешности", "k = 2: 95 % bound of a Gaussian "
                                                            "error")
    if math.isclose(k, math.sqrt(2.0)):
        return ("k = √2: амплитуда синусоидальной погрешности",
                "k = √2: amplitude of a sinusoidal error")
    if math.isclose(k, 1.0):
        return ("k = 1: предел для σ", "k = 1: the limit is on σ")
    return (f"k = {fmt(k)}", f"k = {fmt(k)}")


_BUDGET_ROW_TEXT = {
    "sampling": ("выборочная оценка σ (конечная запись)", "sampling of σ (finite record)"),
    "reference": ("случайная погрешность эталона", "reference's random error"),
    "scale": ("погрешность масштаба эталона", "reference's scale error"),
    "timing": ("сдвиг времени эталон – прибор", "time offset reference – device"),
    "resolution": ("разрешение прибора", "device resolution"),
}
_DISTRIBUTION_TEXT = {
    "t": "Student t", "normal": "normal", "rectangular": "rectangular",
    "triangular": "triangular", "one-sided rectangular": "one-sided rect.",
}
_UNIT_TEXT = {"deg": "°", "deg²": "deg²", "s": "s", "1": ""}


def _dof_text(v) -> str:
    return "∞" if v is None else fmt(v)


def _budget(doc: _Doc, unc: dict | None) -> None:
    """The uncertainty budget table (GUM / EA-4/02), or why there is none."""
    doc.heading("Бюджет неопределённости σ", "Uncertainty budget of σ")
    if not unc or unc.get("basis") != "budget":
        reason = (unc or {}).get("reason") or "no uncertainty budget"
        doc.p(escape("Бюджет неопределённости не рассчитан; U — только выборочная составляющая "
                     f"(U = σ_hi − σ) / No uncertainty budget: {reason}"), doc.small)
        return
    b = unc["budget"]
    doc.grid(
        ["Составляющая / Contribution", "Тип / Type", "Распределение / Distribution",
         "u(xᵢ)", "cᵢ", "uᵢ(σ), °", "νᵢ"],
        [[escape(" / ".join(_BUDGET_ROW_TEXT.get(r["key"], (r["name"], r["name"])))),
          r["source"], escape(_DISTRIBUTION_TEXT.get(r["distribution"], r["distribution"])),
          escape(f"{fmt(r['u_x'])} {_UNIT_TEXT.get(r['unit'], r['unit'])}".strip()),
          fmt(r["c"]), fmt(r["u_sigma_deg"]), _dof_text(r.get("dof"))]
         for r in b.get("rows") or []],
        widths=[50 * mm, 12 * mm, 28 * mm, 24 * mm, 20 * mm, 20 * mm, 18 * mm])
    p = b.get("coverage") or 0.95
    k_how = ("по свёртке распределений / from the convolved distributions"
             if b.get("k_method") == "convolution"
             else "по распределению Стьюдента / Student's t")
    lo, hi = b.get("interval_deg") or [None, None]
    doc.kv([
        ("Суммарная стандартная неопределённость / Combined standard uncertainty",
         f"u<sub>c</sub> = {_deg(b.get('u_c_deg'))}"),
        ("Эффективное число степеней свободы / Effective degrees of freedom",
         escape(f"ν_eff = {_dof_text(b.get('dof_eff'))} (Welch–Satterthwaite)")),
        ("Коэффициент охвата / Coverage factor",
         escape(f"k = {fmt(b.get('k'))}, {k_how}; P = {100 * p:.0f} %")),
        ("Расширенная неопределённость / Expanded uncertainty",
         f"<b>U = k·u<sub>c</sub> = {_deg(b.get('U_deg'))}</b> "
         + escape(f"(P = {100 * p:.0f} %)")),
        ("Интервал охвата σ / Coverage interval of σ",
         escape(f"[{fmt(lo)}°, {fmt(hi)}°], P = {100 * p:.0f} %; σ не исправлено / σ not "
                f"corrected (mean shift {fmt(b.get('shift_deg'))}°)")),
        ("Данные эталона / Reference data",
         escape(_reference_text(b.get("reference") or {}))),
    ])
    doc.p("JCGM 100:2008 (GUM), EA-4/02 M:2022; составляющие независимы / the inputs are "
          "independent; ν = ∞ for a stated limit.", doc.small)


def _reference_text(ref: dict) -> str:
    return (f"{ref.get('source') or '—'}: U_ref = {fmt(ref.get('ref_uncertainty_deg'))}° "
            f"(k = {fmt(ref.get('ref_k'))}), scale ±{fmt(ref.get('scale_error'))}, "
            f"timing ±{fmt(ref.get('timing_s'))} s, resolution {fmt(ref.get('resolution_deg'))}°")


def _conformity(doc: _Doc, tol: dict, decision: dict, unc: dict | None = None) -> None:
    doc.heading("Заключение о соответствии", "Statement of conformity")
    rule = decision["rule"]
    k_ru, k_en = _k_text(tol["k"])
    band = tol.get("band_hz")
    rows = [
        ("Допуск / Tolerance", escape(tol["name"])),
        ("Источник / Source clause", escape(tol.get("source_clause") or "—")),
        ("Сравнение σ с пределом / How σ is compared",
         escape(f"{k_ru}; {k_en}. {tol.get('comparison_note') or ''}")),
        ("Пределы / Limits",
         escape(f"k·σ ≤ {fmt(tol['limit_deg'])}°"
                + (f"; k·σ in {fmt(band[0])} – "
                   f"{fmt(band[1]) if band[1] is not None else 'fs/2'} Hz ≤ "
                   f"{fmt(tol['band_limit_deg'])}°" if band and tol.get("band_limit_deg")
                   else "")
                + (f"; |mean| ≤ {fmt(tol['mean_limit_deg'])}°" if tol.get("mean_limit_deg")
                   else ""))),
        ("Правило принятия решения / Decision rule",
         escape(" / ".join(RULE_TEXT[rule]))
         + escape(f" — fixed {_when(tol.get('fixed_at'))}, before the test run was recorded")),
    ]
    budget = (unc or {}).get("budget") if (unc or {}).get("basis") == "budget" else None
    if rule != "simple" and budget is not None:
        p = budget.get("coverage") or 0.95
        rows.append(("Неопределённость / Uncertainty",
                     escape(f"из бюджета неопределённости: U = k·u_c = {fmt(budget['U_deg'])}°, "
                            f"k = {fmt(budget['k'])}, P = {100 * p:.0f} %; U₊ = σ_hi − σ "
                            f"по интервалу охвата / from the uncertainty budget: U = k·u_c = "
                            f"{fmt(budget['U_deg'])}°, k = {fmt(budget['k'])}, coverage "
                            f"probability {100 * p:.0f} %; U₊ = σ_hi − σ of the coverage "
                            f"interval; guard band w = k·U₊")))
    elif rule != "simple":
        rows.append(("Неопределённость / Uncertainty",
                     escape("U = σ_hi − σ: верхняя сторона 95 % интервала σ (он несимметричен; "
                            "для верхнего предела только заниженное σ ведёт к ложному "
                            "принятию) / U = σ_hi − σ: the upper side of the 95 % interval of σ "
                            "(the interval is asymmetric, and for an upper limit only an "
                            "understated σ leads to a false acceptance); guard band w = k·U"
                            + (f". {(unc or {}).get('reason')}" if (unc or {}).get("reason")
                               else ""))))
    if budget is not None:
        rows.append(("Риск ложного принятия / False-accept risk",
                     escape("P(σ > L/k) при σ ~ σ̂ + s + u_c·t(ν_eff) / with σ ~ σ̂ + s + "
                            "u_c·t(ν_eff); сумма по принятым критериям / summed over the "
                            "accepted criteria: " + _pct(decision.get("risk_false_accept")))))
    else:
        rows.append(("Риск ложного принятия / False-accept risk",
                     escape("P(σ > L/k | σ̂) = F_χ²(ν·σ̂²·k²/L²), ν = ν(σ²); сумма по принятым "
                            "критериям / summed over the accepted criteria: "
                            + _pct(decision.get("risk_false_accept")))))
    doc.kv(rows)
    doc.story.append(Spacer(1, 2 * mm))
    doc.grid(
        ["Критерий / Criterion", "Измерено / Measured", "L", "U₊ / U₋", "w",
         "Предел принятия / Acceptance limit", "Решение / Verdict", "Риск / Risk"],
        [[escape(" / ".join(_CRITERION_TEXT.get(c["name"], (c["name"], c["name"])))
                 + ("" if c["rule"] == rule else " (simple)")),
          f"{fmt(c['quantity'])}°", f"{fmt(c['limit'])}°",
          ("—" if c["u_plus"] is None else f"{fmt(c['k'] * c['u_plus'])} / "
                                           f"{fmt(c['k'] * c['u_minus'])}°"),
          f"{fmt(c['guard_band'])}°", f"{fmt(c['acceptance_limit'])}°",
          escape(" / ".join(VERDICT_TEXT[c["verdict"]])),
          ("PFA " + _pct(c["risk_false_accept"])) if c["risk_false_accept"] is not None
          else ("PFR " + _pct(c["risk_false_reject"])) if c["risk_false_reject"] is not None
          else "—"]
         for c in decision["criteria"]],
        widths=[28 * mm, 20 * mm, 15 * mm, 22 * mm, 15 * mm, 24 * mm, 30 * mm, 20 * mm])
    if any(c["name"] == "mean" for c in decision["criteria"]):
        doc.p("|mean| сравнивается по правилу простого принятия: анализ не даёт его "
              "неопределённости / |mean| is decided by simple acceptance: the analysis gives no "
              "uncertainty for it.", doc.small)
    ru, en = VERDICT_TEXT[decision["verdict"]]
    sig = next(c for c in decision["criteria"] if c["name"] == "sigma")
    doc.story.append(Spacer(1, 2 * mm))
    doc.p(f"Решение / Verdict: {escape(ru)} / {escape(en)}", doc.verdict)
    doc.p(escape(
        f"Прибор {_STATEMENT[decision['verdict']][0]} допуску «{tol['name']}» по правилу "
        f"«{RULE_TEXT[rule][0]}»: k·σ = {fmt(sig['quantity'])}° при пределе "
        f"{fmt(sig['limit'])}° (предел принятия {fmt(sig['acceptance_limit'])}°).")
        + "<br/>" + escape(
        f"The device {_STATEMENT[decision['verdict']][1]} the tolerance “{tol['name']}” under "
        f"{RULE_TEXT[rule][1]}: k·σ = {fmt(sig['quantity'])}° against the limit "
        f"{fmt(sig['limit'])}° (acceptance limit {fmt(sig['acceptance_limit'])}°)."))


_STATEMENT = {
    "pass": ("соответствует", "conforms to"),
    "conditional_pass": ("условно соответствует (измеренное значение в пределе, но его 95 % "
                         "интервал выходит за предел)",
                         "conditionally conforms (the measured value is within the limit but "
                         "its 95 % interval crosses it) to"),
    "conditional_fail": ("условно не соответствует (измеренное значение вне предела, но его "
                         "95 % интервал заходит в предел)",
                         "conditionally does not conform (the measured value exceeds the limit "
                         "but its 95 % interval reaches into it) to"),
    "fail": ("не соответствует", "does not conform to"),
}


def _signatures(doc: _Doc, s: dict) -> None:
    doc.heading("Подписи", "Signatures")
    doc.kv([
        ("Подготовил / Prepared by", escape(f"{s.get('prepared_by')}, "
                                            f"{_when(s.get('prepared_at'))}")),
        ("Утвердил (электронная подпись) / Approved by (electronic signature)",
         f"<b>{escape(s.get('signed_name') or '')}</b>, {escape(_when(s.get('signed_at')))}; "
         f"значение подписи / meaning: «утверждено» / “{escape(s.get('meaning') or '')}”"),
        ("Должность / Function", escape(s.get("function") or "—")),
        ("Хеш записи / Record hash (SHA-256)",
         f"<font name='{FONT_MONO}' size='7'>{escape(s.get('record_sha256') or '')}</font>"),
    ])
    doc.p("Подпись поставлена повторным вводом пароля утверждающего; хеш записи связывает "
          "номер, испытание, результаты, решение, подписанта и время. PDF подписан ключом "
          "лаборатории (PAdES, SHA-256). / Signed by the approver re-entering their password; "
          "the record hash binds the number, run, results, decision, signer and time. The PDF "
          "carries the laboratory's digital signature (PAdES, SHA-256).", doc.small)


def _accreditation(doc: _Doc, acc: dict | None) -> None:
    """The accreditation body, number and mark (settings ``LAB_ACCREDITATION_*``), if any."""
    if not acc or not (acc.get("body") or acc.get("number")):
        return
    text = Paragraph(
        "Аккредитация / Accreditation: "
        f"<b>{escape(acc.get('body') or '—')}</b>, № / No. <b>{escape(acc.get('number') or '—')}"
        "</b>", ParagraphStyle("acc", parent=doc.small, alignment=TA_CENTER))
    mark = acc.get("mark")
    if mark and Path(mark).is_file():
        img = Image(mark)
        scale = min(16 * mm / img.imageHeight, 40 * mm / img.imageWidth)
        img.drawHeight, img.drawWidth = img.imageHeight * scale, img.imageWidth * scale
        t = Table([[img, text]], colWidths=[44 * mm, 130 * mm], hAlign="CENTER")
        t.setStyle(TableStyle([("VALIGN", (0, 0), (-1, -1), "MIDDLE")]))
        doc.story.append(t)
    else:
        doc.story.append(text)


def _time_stamp(doc: _Doc, sig: dict | None) -> None:
    """Whether the signing time is a trusted RFC 3161 time-stamp or the signer's claim."""
    sig = sig or {}
    if sig.get("level") in {"B-T", "B-LT"}:
        doc.p("Время подписи удостоверено меткой времени RFC 3161 службы / The signing time is "
              "certified by an RFC 3161 time-stamp of the time-stamping authority "
              f"<font name='{FONT_MONO}'>{escape(sig.get('tsa_url') or '')}</font> "
              "(PAdES B-T); проверка: / check it at the verification address below.", doc.small)
    else:
        doc.p("Подпись PAdES B-B без доверенной метки времени: время подписи заявлено "
              "подписантом. / PAdES B-B signature without a trusted time-stamp: the signing "
              "time is the signer's claim.", doc.small)


_ENV_TEXT = {
    "temperature": "Температура окружающей среды / Ambient temperature",
    "humidity": "Относительная влажность / Relative humidity",
    "supply_voltage": "Напряжение питания / Supply voltage",
}


def _environment_rows(env: dict | None) -> list[tuple[str, str]]:
    """The environmental conditions of the run (ISO/IEC 17025 §7.8.3.1 a) and their limits."""
    if not env:
        return []
    rows = []
    for i in env.get("items") or []:
        if i.get("value") is None and i.get("status") == "not_recorded":
            continue
        value = "не записано / not recorded" if i.get("value") is None else \
            f"{i['value']:g} {i['unit']}"
        if i.get("column") and i.get("min") is not None:
            value += (f" (столбец журнала / log column {i['column']}: {i['min']:g} … "
                      f"{i['max']:g} {i['unit']})")
        lo, hi = i.get("low"), i.get("high")
        if lo is not None or hi is not None:
            value += (f" (допуск / limits {'—' if lo is None else f'{lo:g}'} … "
                      f"{'—' if hi is None else f'{hi:g}'} {i['unit']})")
        rows.append((_ENV_TEXT.get(i["name"], i["name"]), escape(value)))
    if not rows:
        rows.append(("Условия окружающей среды / Environmental conditions",
                     "не записаны / not recorded"))
    return rows


def _customer(doc: _Doc, c: dict | None) -> None:
    """The customer and the order (ISO/IEC 17025 §7.8.2.1 e)."""
    if not c:
        return
    doc.heading("Заказчик", "Customer")
    rows = [("Наименование / Name", f"<b>{escape(c.get('name') or '—')}</b>")]
    if c.get("address"):
        rows.append(("Адрес / Address", escape(c["address"]).replace("\n", "<br/>")))
    if c.get("contact"):
        rows.append(("Контакт / Contact", escape(c["contact"])))
    rows.append(("Заказ / Order reference", escape(c.get("order_reference") or "—")))
    doc.kv(rows)
