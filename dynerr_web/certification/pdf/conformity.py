"""Sections: the statement of conformity (rule, criteria, risk) and the verdict."""

from __future__ import annotations

import math
from xml.sax.saxutils import escape

from reportlab.lib.units import mm
from reportlab.platypus import (
    Spacer,
)

from dynerr_web.certification.decision import RISK_MODELS_V2
from dynerr_web.certification.figures import (
    ToleranceFigures,
    Uncertainty,
)

from .document import _Certificate, _Doc
from .results import _budget_of
from .text import _CRITERION_TEXT, RULE_TEXT, VERDICT_TEXT, _pct, _when, fmt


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
