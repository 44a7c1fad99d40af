"""Numbers that appear on several pages and in the certificate PDF, formatted once.

A figure printed by two formatters drifts (a false-accept risk of 3·10⁻⁵ read "0.00 %" on the
web and "< 0.01 %" in the PDF). Templates reach these through the ``dynerr_ui`` filters
(``risk``), the PDF calls them directly, so the web page and the PDF give the same string.
"""

from __future__ import annotations

import math

__all__ = ["RISK_FLOOR_PCT", "risk_percent"]

#: Below this (in %), a positive risk reads "< 0.01 %"; above 100 − it, "> 99.99 %".
RISK_FLOOR_PCT = 0.01


def risk_percent(p: float | None, *, decimal_separator: str = ".") -> str:
    """A probability (0…1) as a percentage with two decimals, as the certificate states a risk.

    Parameters
    ----------
    p : float or None
        The probability (a false-accept or false-reject risk, ILAC-G8 / JCGM 106 §9).
    decimal_separator : str
        "." (the PDF, English) or the page's separator ("," in Russian).

    Returns
    -------
    str
        "—" for None or a non-finite value; "0.00 %" for 0; "< 0.01 %" for a positive risk
        that would round to 0.00 %; "> 99.99 %" for one below 1 that would round to 100.00 %;
        otherwise ``100·p`` rounded to two decimals, e.g. "0.40 %", "30.00 %".
    """
    if p is None:
        return "—"
    try:
        v = 100.0 * float(p)
    except (TypeError, ValueError):
        return "—"
    if not math.isfinite(v):
        return "—"
    if 0 < v < RISK_FLOOR_PCT:
        text = f"< {RISK_FLOOR_PCT:.2f} %"
    elif 100 - RISK_FLOOR_PCT < v < 100:
        text = f"> {100 - RISK_FLOOR_PCT:.2f} %"
    else:
        text = f"{v:.2f} %"
    return text if decimal_separator == "." else text.replace(".", decimal_separator)
