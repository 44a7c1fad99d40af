"""Run rules on seeded series whose signals are known by construction."""

import numpy as np
import pytest

from analysis.control import RULE_SETS, run_rules, sigma_from_moving_range
from analysis.errors import AnalysisError

# A quiet cycle (in σ, centre 0): sides + - + + - -, no 3 monotone points, no 4 alternating,
# never 2 beyond 2σ, at most 2 in a row within or beyond 1σ; every value at least 0.1σ from a
# zone edge and successive values at least 0.4σ apart, so a ±0.05σ jitter changes nothing.
CYCLE = np.array([0.3, -0.4, 1.2, 0.8, -1.1, -0.2])


def quiet(n=36, seed=0):
    rng = np.random.default_rng(seed)
    return np.resize(CYCLE, n) + rng.uniform(-0.05, 0.05, n)


def signals(x, rule_set, rule):
    return [
        (s.start, s.stop, s.points)
        for s in run_rules(x, centre=0.0, sigma=1.0, rule_set=rule_set).signals
        if s.rule == rule
    ]


@pytest.mark.parametrize("rule_set", ["western_electric", "nelson"])
def test_quiet_series_has_no_signal(rule_set):
    # truth: the cycle is built to break every pattern
    for seed in range(5):
        assert run_rules(quiet(seed=seed), centre=0.0, sigma=1.0, rule_set=rule_set).signals == ()


@pytest.mark.parametrize("rule_set,rule", [("western_electric", "WE1"), ("nelson", "N1")])
def test_one_point_beyond_three_sigma_fires_rule_1_at_that_point(rule_set, rule):
    x = quiet()
    x[10] = -3.4  # truth: the only point beyond 3σ
    assert signals(x, rule_set, rule) == [(10, 10, (10,))]


def test_a_point_exactly_on_three_sigma_is_not_beyond():
    x = quiet()
    x[10] = 3.0  # truth: "beyond" is strict
    assert signals(x, "western_electric", "WE1") == []


@pytest.mark.parametrize("rule_set,rule", [("western_electric", "WE2"), ("nelson", "N5")])
def test_two_of_three_beyond_two_sigma_same_side(rule_set, rule):
    x = quiet()
    x[12], x[14] = 2.3, 2.6  # truth: points 12 and 14 beyond +2σ, 13 between them (-0.4)
    assert signals(x, rule_set, rule) == [(12, 14, (12, 14))]


def test_two_beyond_two_sigma_on_opposite_sides_do_not_fire():
    x = quiet()
    x[12], x[14] = 2.3, -2.6  # truth: the rule needs the same side
    assert signals(x, "western_electric", "WE2") == []


@pytest.mark.parametrize("rule_set,rule", [("western_electric", "WE3"), ("nelson", "N6")])
def test_four_of_five_beyond_one_sigma_same_side(rule_set, rule):
    x = quiet()
    x[18:23] = [1.5, 1.3, 0.2, 1.6, 1.4]  # truth: 4 of the 5 points 18..22 beyond +1σ
    assert signals(x, rule_set, rule) == [(18, 22, (18, 19, 21, 22))]


def test_eight_in_a_row_on_one_side_fires_western_electric_4_not_nelson_2():
    x = quiet()
    # truth: 8 below at 4..11; the cycle has x[3] = 0.8 and x[12] = 0.3 above
    x[4:12] = -np.array([0.3, 0.6, 0.2, 0.7, 0.4, 0.5, 0.25, 0.65])
    assert signals(x, "western_electric", "WE4") == [(4, 11, tuple(range(4, 12)))]
    assert signals(x, "nelson", "N2") == []  # Nelson asks for nine


def test_nine_in_a_row_on_one_side_fires_nelson_2():
    x = quiet()
    x[6:15] = [0.3, 0.6, 0.2, 0.7, 0.4, 0.5, 0.25, 0.65, 0.35]  # truth: 9 above
    x[5], x[15] = -0.3, -0.3  # truth: the neighbours are below
    assert signals(x, "nelson", "N2") == [(6, 14, tuple(range(6, 15)))]


def test_six_steadily_increasing_fires_nelson_3_and_five_do_not():
    x = quiet()
    x[20:26] = [-0.9, -0.5, -0.1, 0.2, 0.5, 0.9]  # truth: 6 increasing
    x[19], x[26] = 0.0, 0.3  # truth: 19 > 20 breaks the trend before, 26 < 25 after
    assert signals(x, "nelson", "N3") == [(20, 25, tuple(range(20, 26)))]
    x[25] = 0.4  # truth: now 24 > 25, so only 5 increase
    assert signals(x, "nelson", "N3") == []


def test_fourteen_alternating_fires_nelson_4_and_thirteen_do_not():
    x = quiet()
    x[10:24] = [0.2, 0.6] * 7  # truth: 14 points 10..23, 13 differences alternating in sign
    x[9], x[24] = 0.1, 0.9  # truth: 9→10 and 23→24 go up like 10→11 and 22→23: both break
    assert signals(x, "nelson", "N4") == [(10, 23, tuple(range(10, 24)))]
    x[23] = 0.1  # truth: 22→23 now goes down like 21→22: only 10..22, 13 points, alternate
    assert signals(x, "nelson", "N4") == []


def test_fifteen_within_one_sigma_fires_nelson_7():
    x = quiet()
    x[3:18] = np.resize([0.3, -0.4, 0.5, 0.2, -0.6, -0.1], 15)  # truth: 15 inside ±1σ
    x[2], x[18] = 1.2, -1.3
    assert signals(x, "nelson", "N7") == [(3, 17, tuple(range(3, 18)))]


def test_eight_beyond_one_sigma_on_both_sides_fires_nelson_8():
    x = quiet()
    x[20:28] = [1.5, 1.3, -1.6, -1.4, 1.2, 1.8, -1.3, -1.5]  # truth: 8 outside ±1σ, both sides
    x[19], x[28] = 0.4, -0.3
    assert signals(x, "nelson", "N8") == [(20, 27, tuple(range(20, 28)))]
    x[20:28] = np.abs(x[20:28])  # truth: all on one side is not N8 (it is a run, N2/WE4)
    assert signals(x, "nelson", "N8") == []


def test_a_long_run_is_one_signal_from_first_to_last_point():
    x = quiet()
    x[4:16] = 0.5  # truth: 12 in a row above: one WE4 signal 4..15, not five windows
    x[3], x[16] = -0.3, -0.3
    assert signals(x, "western_electric", "WE4") == [(4, 15, tuple(range(4, 16)))]


def test_warning_and_control_limits_are_two_and_three_sigma():
    r = run_rules(quiet(), centre=10.0, sigma=0.5, rule_set="none")
    # truth: c ± 2σ and c ± 3σ
    assert (r.lower_control, r.lower_warning, r.upper_warning, r.upper_control) == pytest.approx(
        (8.5, 9.0, 11.0, 11.5), abs=1e-12
    )
    assert r.signals == () and RULE_SETS["none"] == ()


def test_zones_scale_with_centre_and_sigma():
    x = quiet()
    x[10] = -3.4
    # truth: the same pattern in another unit signals identically
    r = run_rules(5.0 + 0.2 * x, centre=5.0, sigma=0.2, rule_set="nelson")
    assert [(s.rule, s.points) for s in r.signals] == [("N1", (10,))]
    assert r.to_dict()["signals"][0] == {
        "rule": "N1",
        "text": "One point beyond 3 sigma.",
        "start": 10,
        "stop": 10,
        "points": [10],
    }


def test_sigma_from_moving_range_matches_monte_carlo():
    # truth: for iid normal data E[|x_i - x_{i-1}|] = d2·σ, d2 = 2/√π = 1.128
    x = np.random.default_rng(7).normal(3.0, 2.0, 40_000)
    assert sigma_from_moving_range(x) == pytest.approx(2.0, rel=0.015)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"centre": 0.0, "sigma": 0.0},
        {"centre": np.nan, "sigma": 1.0},
        {"centre": 0.0, "sigma": 1.0, "rule_set": "iso"},
    ],
)
def test_bad_zones_or_rule_set_are_refused(kwargs):
    with pytest.raises(AnalysisError):
        run_rules(quiet(), **kwargs)


def test_non_finite_individual_is_refused_with_its_index():
    x = quiet()
    x[4] = np.nan
    with pytest.raises(AnalysisError, match="individual 4"):
        run_rules(x, centre=0.0, sigma=1.0)
