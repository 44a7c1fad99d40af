"""The type tests' refusals (:class:`analysis.typetests.TypeTestError` codes) in the user's
language. English keeps the analysis text (with its values); another language gets the
worded reason followed by that text in parentheses, so no value is lost."""

from __future__ import annotations

from django.utils.translation import get_language
from django.utils.translation import gettext_lazy as _

__all__ = ["REFUSAL_WORDS", "type_test_refusal_text"]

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
