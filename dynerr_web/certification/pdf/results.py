"""Sections: the results, the PSD figure, the uncertainty budget, deterministic and sea trials."""

from __future__ import annotations

from collections.abc import Sequence
from xml.sax.saxutils import escape

from reportlab.lib.units import mm
from reportlab.platypus import (
    KeepTogether,
    Paragraph,
    Spacer,
)

from dynerr_web.certification.figures import (
    Uncertainty,
)
from dynerr_web.testing.benchruns.budget import row_uncertainty

from .document import _Certificate, _deg, _Doc
from .furniture import _Psd, psd_drawing
from .text import _BAND_TEXT, fmt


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
    b = _budget_of(unc)
    if b is None:
        reason = (unc.reason if unc else None) or "no uncertainty budget"
        doc.p(
            escape(
                "Бюджет неопределённости не рассчитан; U — только выборочная составляющая "
                f"(U = σ_hi − σ) / No uncertainty budget: {reason}"
            ),
            doc.small,
        )
        return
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
    periods: Sequence[float] = det.periods_s or []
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
