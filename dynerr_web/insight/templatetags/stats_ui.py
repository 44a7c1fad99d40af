"""Template helpers of the statistics pages. Load with ``{% load stats_ui %}``."""

from __future__ import annotations

import math

from django import template
from django.urls import NoReverseMatch, reverse
from django.utils.formats import get_format
from django.utils.html import format_html
from django.utils.translation import gettext as _
from django.utils.translation import pgettext

from dynerr_web.insight.stats.plots import limit_texts

__all__ = ["group_limit", "num", "optional_url", "percent", "verdict_badge"]

register = template.Library()

_VERDICTS = {
    # One device's verdict: singular, unlike the "passed"/"failed" column headings.
    "pass": ("pass", lambda: pgettext("device verdict", "passed")),
    "fail": ("fail", lambda: pgettext("device verdict", "failed")),
    "no_tolerance": ("neutral", lambda: _("no tolerance")),
    "conditional_pass": ("conditional_pass", lambda: _("conditional pass")),
    "conditional_fail": ("conditional_fail", lambda: _("conditional fail")),
}


@register.simple_tag
def optional_url(name: str, *args) -> str:
    """``reverse(name, args)``, or "" when that page does not exist (another app's optional
    page), so a link degrades to plain text instead of breaking the page."""
    if any(a in (None, "") for a in args):
        return ""
    try:
        return reverse(name, args=args)
    except NoReverseMatch:
        return ""


@register.simple_tag
def group_limit(g):
    """A group's tolerance as the certificate writes it, over the σ limit it implies:
    "k·σ ≤ 1.00° (k = 2.00)" then "σ limit = L/k = 0.500°" ("—" without a tolerance)."""
    tolerance, sigma_text = limit_texts(g.limit_deg, g.sigma_factor, g.sigma_limit)
    if not sigma_text:
        return "—"
    if not tolerance:
        return sigma_text
    return format_html('{}<br><span class="small muted">{}</span>', tolerance, sigma_text)


@register.simple_tag
def verdict_badge(verdict: str | None):
    """A coloured badge for pass / fail / no tolerance / pending (None)."""
    if not verdict:
        return format_html('<span class="badge queued">{}</span>', _("pending"))
    css, label = _VERDICTS.get(verdict, ("neutral", lambda: verdict))
    return format_html('<span class="badge {}" data-verdict="{}">{}</span>', css, verdict, label())


def _places(v: float, digits: int) -> int:
    if v == 0 or not math.isfinite(v):
        return digits - 1
    return max(0, digits - 1 - math.floor(math.log10(abs(v))))


def _local(text: str) -> str:
    sep = get_format("DECIMAL_SEPARATOR")
    return text if sep == "." else text.replace(".", sep)


@register.filter
def num(value, digits: int = 3) -> str:
    """A measured value to ``digits`` significant figures, trailing zeros kept ("—" for None).

    The same output as ``dynerr_ui.sig`` without thousands grouping, at a tenth of the cost:
    the statistics tables format a few thousand numbers per page.
    """
    if value is None or value == "":
        return "—"
    try:
        v = float(value)
    except (TypeError, ValueError):
        return str(value)
    if not math.isfinite(v):
        return "—" if math.isnan(v) else ("∞" if v > 0 else "−∞")
    digits = int(digits)
    places = _places(v, digits)
    r = round(v, places)
    if r != 0:
        places = _places(r, digits)  # 0.9996 rounds into the next decade: 1.00
    return _local(f"{round(v, places):.{places}f}")


@register.filter
def percent(fraction, places: int = 1) -> str:
    """A fraction 0…1 as a percentage rounded to ``places`` decimals ("—" for None).

    Rounded, not cut: 2/3 shows as 66.7 %.
    """
    if fraction is None or fraction == "":
        return "—"
    return _local(f"{100.0 * float(fraction):.{int(places)}f}") + " %"
