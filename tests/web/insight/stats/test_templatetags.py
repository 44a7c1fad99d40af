"""Number formatting of the statistics pages."""

import pytest
from django.utils import translation

from dynerr_web.insight.templatetags.stats_ui import num, percent


@pytest.mark.parametrize(
    ("value", "digits", "text"),
    [
        (0.36, 3, "0.360"),
        (0.0123456, 3, "0.0123"),
        (1.2, 3, "1.20"),
        (0.99961, 3, "1.00"),
        (123.456, 3, "123"),
        (-0.0456, 2, "-0.046"),
        (0.0, 3, "0.00"),
        (None, 3, "—"),
        (float("nan"), 3, "—"),
    ],
)
def test_num_keeps_significant_figures_and_trailing_zeros(value, digits, text):
    assert num(value, digits) == text


def test_percent_rounds_instead_of_cutting():
    assert percent(2 / 3) == "66.7 %"  # number_format alone would give 66.6
    assert percent(0.95555, 2) == "95.56 %"
    assert percent(None) == "—"


def test_numbers_use_the_languages_decimal_separator():
    with translation.override("ru"):
        assert num(0.36) == "0,360"
        assert percent(0.5) == "50,0 %"
