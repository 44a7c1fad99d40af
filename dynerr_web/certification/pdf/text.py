"""The certificate's fixed wording and number formatting."""

from __future__ import annotations

import math

from dynerr_web.core.numbers import risk_percent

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
