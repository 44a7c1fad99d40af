"""Sections: title, accreditation, customer, item, dates, method and test conditions."""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import escape

from reportlab.lib.enums import TA_CENTER
from reportlab.lib.styles import ParagraphStyle
from reportlab.lib.units import mm
from reportlab.platypus import (
    Image,
    Paragraph,
    Spacer,
    Table,
    TableStyle,
)

from dynerr_web.certification.figures import (
    Accreditation,
    Environment,
    EnvironmentRow,
)

from .document import _Certificate, _Doc
from .text import METHOD_REFERENCE, _when, fmt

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


def _validation_row(c: _Certificate) -> list[tuple[str, str]]:
    """The software validation report in force at signing (certificates signed since issue
    22 item 3 store it; earlier ones print nothing)."""
    v = c.figures.validation
    if v is None:
        return []
    text = (
        f"{v.number}, SHA-256 {v.sha256}"
        if v.number
        else "нет действующего отчёта / no validation report in force"
    )
    return [("Валидация ПО / Software validation", escape(text))]


def _sequential_rows(c: _Certificate) -> list[tuple[str, str]]:
    """The stopping rule of a run streamed live with a tolerance (issue 21 item 5): the
    design, fixed before the run, and where it stopped; other certificates print nothing."""
    s = c.figures.sequential
    if s is None:
        return []
    looks = ", ".join(fmt(t) for t in s.looks_s)
    design = (
        f"{s.name} ({s.reference}); α = {fmt(s.alpha)} per side; looks at {looks} s of a "
        f"{fmt(s.duration_s)} s run; none before {fmt(s.min_duration_s)} s or ν < "
        f"{fmt(s.min_dof)}; rule fixed when the run was opened, {_when(s.fixed_at)} "
        f"(design SHA-256 {s.fingerprint})"
    )
    if s.stop_s is None:
        stop = (
            "не остановлено досрочно: решение по всей записи / not stopped early: "
            "the fixed-length rule decided"
        )
    else:
        word = {"pass": "соответствует / pass", "fail": "не соответствует / fail"}.get(
            s.state, s.state
        )
        stop = (
            f"{word} — certain at {fmt(s.stop_s)} s; α spent {fmt(s.alpha_spent)}, "
            f"look level {fmt(s.nominal_alpha)}"
            + (f"; stopped by {s.stopped_by}" if s.stopped_by else "")
            + (f" ({s.stop_reason})" if s.stop_reason else "")
        )
    return [
        ("Правило остановки / Stopping rule", escape(design)),
        ("Остановка / Stop", escape(stop)),
    ]


def _method(doc: _Doc, c: _Certificate) -> None:
    """The method, the analysis version and the spectral estimator's parameters."""
    m = c.figures.method
    lag = m.max_lag_s
    doc.heading("Метод", "Method")
    doc.kv(
        [
            ("Методика / Method", escape(METHOD_REFERENCE)),
            ("Версия анализа / Analysis version", escape(str(m.analysis_version))),
            *_validation_row(c),
            *_sequential_rows(c),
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
