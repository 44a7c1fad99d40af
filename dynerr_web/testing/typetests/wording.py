"""The type tests' refusals (:class:`analysis.typetests.TypeTestError` codes) in the user's
language. English keeps the analysis text (with its values); another language gets the
worded reason followed by that text in parentheses, so no value is lost."""

from __future__ import annotations

from django.utils.translation import get_language
from django.utils.translation import gettext as _g
from django.utils.translation import gettext_lazy as _

__all__ = [
    "REFUSAL_WORDS",
    "rate_band_text",
    "type_test_refusal_message",
    "type_test_refusal_text",
]

REFUSAL_WORDS = {
    "rate_not_reached": _("the turntable never held the plateau rate long enough"),
    "rate_out_of_range": _("the rate asked for is outside the limits' rate bands"),
    "no_course_change": _("no turn of at least 170° was found in the record"),
    "too_few_headings": _("too few static holds were found (at least 4 are needed)"),
    "not_equidistant": _("the headings held are not equidistant, as the preset requires"),
    "record_too_short": _("the record is too short for this test"),
    "not_settled": _("the compass did not settle within the record"),
    "no_deflection": _("the card was not deflected in the record"),
    "too_few_releases": _("too few releases of the card (one to each side is needed)"),
    "no_original": _(
        "the record does not start with the card at rest at its original position "
        "(at least 5 s before the deflection)"
    ),
    "latitude_required": _("the plan item gives no latitude"),
    "field_required": _("the plan item gives no horizontal field H"),
    "limit_unknown": _("the preset holds no number for this limit: the lab sets it"),
    "parameter_required": _("the plan item lacks a parameter the test needs"),
    "band_above_nyquist": _("the band edge is above half the sample rate"),
    "not_same_length": _("the records have different lengths"),
    "not_finite": _("the record holds values that are not finite"),
    "not_increasing": _("the times do not increase"),
    "bad_rate": _("the sample rate is not a positive number"),
}


def type_test_refusal_text(err) -> str:
    """`err` worded in the active language (the English text itself in English)."""
    word = REFUSAL_WORDS.get(getattr(err, "code", "") or "")
    if word is None or (get_language() or "en").split("-")[0] == "en":
        return str(err)
    text = str(word)
    return f"{text[:1].upper()}{text[1:]} ({err})"


def type_test_refusal_message(err) -> str:
    """The upload's words for a record the test cannot use: the worded reason and its code
    (``too_few_headings``…), as :func:`dynerr_web.core.refusals.refusal_error` puts them on
    the coded error."""
    code = str(getattr(err, "code", "") or "log_refused")
    return _g("%(reason)s [code: %(code)s]") % {"reason": type_test_refusal_text(err), "code": code}


def rate_band_text(check: dict) -> str:
    """The rate band a check was judged in: ``"≤ 10°/s"`` (a band from rest) or
    ``"10–20°/s"``; ``""`` for a check without one (every test but the follow-up, and
    results stored before the band was kept)."""
    band = check.get("rate_band_dps")
    if not band:
        return ""
    lo, hi = float(band[0]), float(band[1])
    if lo == 0:
        return f"≤ {hi:g}°/s"
    return f"{lo:g}–{hi:g}°/s"
