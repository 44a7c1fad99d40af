"""One set of estimator names: canonical names, aliases and the normaliser, used everywhere.

Truth: the estimators the method offers (Blackman–Tukey and Welch, ``analysis.spectral``'s
docstring) and the short name ``bt`` the command line has always accepted.
"""

import numpy as np
import pytest

from analysis import cli, spectral
from analysis.errors import AnalysisError
from analysis.estimators import (
    DEFAULT_ESTIMATOR,
    ESTIMATOR_ALIASES,
    ESTIMATORS,
    method_name,
)
from analysis.response import frequency_response


def test_the_canonical_names_and_the_default():
    assert ESTIMATORS == ("blackman-tukey", "welch")
    assert ESTIMATORS[0] == DEFAULT_ESTIMATOR
    assert set(ESTIMATOR_ALIASES.values()) <= set(ESTIMATORS)


@pytest.mark.parametrize(
    ("given", "name"),
    [
        ("blackman-tukey", "blackman-tukey"),
        ("Blackman_Tukey", "blackman-tukey"),
        ("bt", "blackman-tukey"),
        ("BT", "blackman-tukey"),
        ("welch", "welch"),
        ("WELCH", "welch"),
    ],
)
def test_method_name_maps_names_and_aliases_to_the_canonical_name(given, name):
    assert method_name(given) == name


def test_an_unknown_method_names_what_is_accepted():
    with pytest.raises(AnalysisError) as exc:
        method_name("periodogram")
    assert str(exc.value) == (
        "unknown method 'periodogram' (expected 'blackman-tukey', 'bt' or 'welch')"
    )


def test_spectral_re_exports_the_one_definition():
    assert spectral.ESTIMATORS is ESTIMATORS
    assert spectral.method_name is method_name


def test_the_cli_offers_every_name_and_alias():
    action = next(
        a
        for a in cli.build_parser()._subparsers._group_actions[0].choices["evaluate"]._actions
        if "--method" in a.option_strings
    )
    assert sorted(action.choices) == sorted((*ESTIMATORS, *ESTIMATOR_ALIASES))


@pytest.mark.parametrize("given", ["bt", "Welch"])
def test_evaluate_and_the_response_report_the_canonical_name(given):
    t = np.arange(2000) / 10.0
    x = 5.0 * np.sin(2 * np.pi * 0.1 * t)
    y = x + 0.1 * np.random.default_rng(0).standard_normal(t.size)
    name = method_name(given)
    assert spectral.evaluate(x, y, 10.0, method=given).method == name
    assert frequency_response(x, y, 10.0, method=given).method == name
