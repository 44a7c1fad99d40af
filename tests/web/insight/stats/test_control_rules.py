"""Run rules on the I chart: the model's rule set, 2σ warning limits, signals in the API and
on the figure, against a series whose signals are known by construction."""

import numpy as np
import pytest
from django.urls import reverse

from dynerr_web.insight.stats.filters import StatsFilter
from dynerr_web.insight.stats.plots import dashboard_plot_data
from dynerr_web.insight.stats.selectors import control_chart, dashboard

from .world import seed_group

# The quiet cycle of tests/analysis/test_control.py (sides + - + + - -), 1/100 of a degree,
# around 0.35°, with one device 0.2° above it at test position 21 (seq 21).
CYCLE = np.array([0.3, -0.4, 1.2, 0.8, -1.1, -0.2])
OUTLIER = 20


def _series():
    x = 0.35 + 0.01 * np.resize(CYCLE, 40)
    x[OUTLIER] += 0.2
    return x


def _zones(x):
    """Centre and σ̂ = MR̄ / 1.128 computed directly (Montgomery §6.4)."""
    return x.mean(), np.abs(np.diff(x)).mean() / 1.128


@pytest.fixture
def series(world):
    x = _series()
    seed_group(world, x)
    c, s = _zones(x)
    z = (x - c) / s
    # The construction: only the outlier is beyond 1σ (it is beyond 3σ), and no 8 in a row
    # on one side; so Western Electric finds rule 1 there and nothing else.
    assert z[OUTLIER] > 3 and np.all(np.abs(np.delete(z, OUTLIER)) < 1)
    return x


def _rules(c):
    return [(g.rule, g.first_seq, g.last_seq) for g in c.signals]


def test_a_model_defaults_to_western_electric_and_the_outlier_fires_rule_1(world, series):
    c = control_chart(StatsFilter())
    assert c.rule_set == "western_electric"
    assert _rules(c) == [("WE1", OUTLIER + 1, OUTLIER + 1)]  # truth: the planted outlier
    assert [p.seq for p in c.points if p.rules] == [OUTLIER + 1]
    assert c.signals[0].run_ids == (c.points[OUTLIER].run_id,)


def test_warning_limits_are_centre_plus_minus_two_sigma_from_the_moving_range(world, series):
    c = control_chart(StatsFilter())
    centre, sigma = _zones(series)  # truth: numpy on the seeded σ
    assert c.sigma == pytest.approx(sigma, rel=1e-9)
    assert c.ucl_warning == pytest.approx(centre + 2 * sigma, rel=1e-9)
    assert c.lcl_warning == pytest.approx(centre - 2 * sigma, rel=1e-9)


def test_nelson_adds_fifteen_within_one_sigma_on_each_side_of_the_outlier(world, series):
    world.model.control_rules = "nelson"
    world.model.save()
    c = control_chart(StatsFilter())
    # truth: 20 points before the outlier and 19 after, all within 1σ (the fixture's check)
    assert _rules(c) == [("N1", 21, 21), ("N7", 1, 20), ("N7", 22, 40)]
    assert c.points[0].rules == ("N7",) and c.points[OUTLIER].rules == ("N1",)


def test_no_rules_keeps_the_warning_limits_but_signals_nothing(world, series):
    world.model.control_rules = "none"
    world.model.save()
    c = control_chart(StatsFilter())
    assert c.signals == () and all(p.rules == () for p in c.points)
    assert c.ucl_warning is not None


def test_the_api_exposes_the_rule_set_warning_limits_and_signals(manager_client, series):
    c = manager_client.get(reverse("stats-api-control-chart")).json()
    centre, sigma = _zones(series)
    assert c["rule_set"] == "western_electric"
    assert c["ucl_warning"] == pytest.approx(centre + 2 * sigma, rel=1e-9)
    assert [(g["rule"], g["seqs"]) for g in c["signals"]] == [("WE1", [OUTLIER + 1])]
    assert c["signals"][0]["text"] == "One point beyond 3 sigma."
    assert c["points"][OUTLIER]["rules"] == ["WE1"] and c["points"][0]["rules"] == []


def test_the_figure_draws_warning_lines_and_marks_the_signalling_point(world, series):
    p = dashboard_plot_data(dashboard(StatsFilter()))["control"]
    centre, sigma = _zones(series)
    assert (p["lcl_warn"], p["ucl_warn"]) == pytest.approx(
        (centre - 2 * sigma, centre + 2 * sigma), rel=1e-9
    )
    assert [i for i, s in enumerate(p["signal"]) if s] == [OUTLIER]
    assert p["signal"][OUTLIER] == "WE1"


def test_a_lead_sets_the_rule_set_through_the_model_service(world, series):
    from django.core.exceptions import ValidationError

    from dynerr_web.registry.services import device_model_update

    device_model_update(device_model=world.model, control_rules="nelson", reason="Nelson")
    assert control_chart(StatsFilter()).rule_set == "nelson"
    with pytest.raises(ValidationError) as e:
        device_model_update(device_model=world.model, control_rules="iso")
    assert "control_rules" in e.value.message_dict
