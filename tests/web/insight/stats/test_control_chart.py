"""I-MR control chart: limits and flags against a direct numpy computation."""

import datetime as dt

import numpy as np
import pytest

from dynerr_web.insight.stats.filters import StatsFilter
from dynerr_web.insight.stats.selectors import control_chart

from .world import T0, seed_group


def _imr(x):
    """Reference I-MR limits (Montgomery §6.4): X̄ ± 2.66·MR̄, UCL_MR = 3.267·MR̄."""
    mr = np.abs(np.diff(x))
    xbar, mrbar = x.mean(), mr.mean()
    ucl, lcl = xbar + 2.66 * mrbar, xbar - 2.66 * mrbar
    return xbar, mrbar, ucl, lcl, 3.267 * mrbar, mr


@pytest.fixture
def series(world):
    x = np.random.default_rng(3).normal(0.35, 0.02, 60)
    x[20] = 0.48  # a shift the chart must flag
    x[41] = 0.22
    seed_group(world, x)
    return x


def test_the_limits_are_xbar_plus_minus_2_66_mrbar(series):
    c = control_chart(StatsFilter())
    xbar, mrbar, ucl, lcl, ucl_mr, _mr = _imr(series)
    assert c.n == 60
    assert c.xbar == pytest.approx(xbar, rel=1e-12)
    assert c.mr_bar == pytest.approx(mrbar, rel=1e-9)
    assert c.ucl_x == pytest.approx(ucl, rel=1e-9)
    assert c.lcl_x == pytest.approx(lcl, rel=1e-9)
    assert c.ucl_mr == pytest.approx(ucl_mr, rel=1e-9)


def test_points_beyond_the_limits_are_counted_and_marked(series):
    c = control_chart(StatsFilter())
    _xbar, _mrbar, ucl, lcl, ucl_mr, mr = _imr(series)
    beyond_x = (series > ucl) | (series < lcl)
    beyond_mr = mr > ucl_mr
    assert beyond_x.sum() >= 2  # the two planted points
    assert c.beyond_x == beyond_x.sum()
    assert c.beyond_mr == beyond_mr.sum()
    assert [p.beyond_x for p in c.points] == beyond_x.tolist()
    assert [p.beyond_mr for p in c.points] == [False, *beyond_mr.tolist()]


def test_points_are_in_test_order_whatever_the_creation_order(world):
    b = world.batch("R")
    for hours, s in ((3, 0.33), (1, 0.31), (2, 0.32)):
        world.run(world.device(b), s, at=T0 + dt.timedelta(hours=hours))
    c = control_chart(StatsFilter())
    assert [p.sigma for p in c.points] == [0.31, 0.32, 0.33]
    assert [p.seq for p in c.points] == [1, 2, 3]


def test_only_the_last_points_are_drawn_but_limits_use_all(series):
    c = control_chart(StatsFilter(), points=10)
    xbar, mrbar, *_ = _imr(series)
    assert len(c.points) == 10
    assert [p.seq for p in c.points] == list(range(51, 61))
    assert [p.sigma for p in c.points] == pytest.approx(series[-10:].tolist(), rel=1e-12)
    # The first drawn point's moving range is to its predecessor, which is not drawn.
    assert c.points[0].moving_range == pytest.approx(abs(series[50] - series[49]), rel=1e-9)
    assert c.xbar == pytest.approx(xbar, rel=1e-12)
    assert c.mr_bar == pytest.approx(mrbar, rel=1e-9)


def test_one_device_has_a_centre_but_no_limits(world):
    seed_group(world, [0.3])
    c = control_chart(StatsFilter())
    assert (c.n, c.xbar, c.mr_bar, c.ucl_x) == (1, 0.3, None, None)
    assert c.points[0].beyond_x is False
