"""Magnetic compass: swirl at 6°/s over 180°, card settling after 90°, friction error.

Truth: swirl — a card dragged by its liquid, d = k·ω_l with T_l·ω̇_l = ω_b − ω_l, so after
180° at ω from rest (a near-instant start) d = k·ω·(1 − e^{−(180/ω)/T_l}) (analytic);
card settling — the second-order release θ(t) = D e^{−ζω_n t}(cos ω_d t + ζ/√(1−ζ²)
sin ω_d t), the last time |θ| = 1° found by a plain scan and bisection on that function.
"""

import math

import numpy as np
import pytest

from analysis.simulate_typetests import card_release, course_change_program, swirl_compass
from analysis.typetests import TypeTestError, card_settling, friction_error, swirl

FS = 20.0


@pytest.mark.parametrize(("k", "tl"), [(0.5, 20.0), (0.3, 8.0), (1.0, 60.0)])
def test_swirl_deflection_after_180_degrees(k, tl):
    prog = course_change_program(
        turn_deg=180.0, rate_dps=6.0, accel_dps2=600.0, before_s=20.0, after_s=60.0, start_deg=350.0
    )
    _, x, y = swirl_compass(prog, FS, drag_s=k, liquid_time_constant_s=tl)
    r = swirl(x, y, FS, field_ut=18.0)
    truth = k * 6.0 * (1 - math.exp(-30.0 / tl))
    assert r.swirl_error_deg == pytest.approx(truth, rel=0.01)
    assert r.max_deflection_deg == pytest.approx(truth, rel=0.01)
    assert r.rate_dps == pytest.approx(6.0, rel=1e-3)
    assert r.check.limit == pytest.approx(108.0 / 18.0)
    assert r.verdict == ("pass" if truth <= 6.0 else "fail")


def test_swirl_refuses_a_wrong_rate_or_a_short_turn():
    prog = course_change_program(turn_deg=180.0, rate_dps=3.0)
    _, x, y = swirl_compass(prog, FS)
    with pytest.raises(TypeTestError) as err:
        swirl(x, y, FS, field_ut=18.0)
    assert err.value.code == "rate_not_reached"
    _, x, y = swirl_compass(course_change_program(turn_deg=90.0, rate_dps=6.0), FS)
    with pytest.raises(TypeTestError) as err:
        swirl(x, y, FS, field_ut=18.0)
    assert err.value.code == "no_course_change"
    _, x, y = swirl_compass(course_change_program(rate_dps=6.0), FS)
    with pytest.raises(TypeTestError) as err:
        swirl(x, y, FS, field_ut=0.0)
    assert err.value.code == "field_required"


def _theta(t, d, tn, z):
    wn = 2 * math.pi / tn
    wd = wn * math.sqrt(1 - z * z)
    return (
        d * math.exp(-z * wn * t) * (math.cos(wd * t) + z / math.sqrt(1 - z * z) * math.sin(wd * t))
    )


def _last_crossing(d, tn, z, band=1.0, horizon=200.0):
    step = 0.001
    last = 0.0
    s = 0.0
    while s < horizon:
        if abs(_theta(s, d, tn, z)) > band:
            last = s
        s += step
    lo, hi = last, last + step
    for _ in range(60):
        mid = (lo + hi) / 2
        if abs(_theta(mid, d, tn, z)) > band:
            lo = mid
        else:
            hi = mid
    return (lo + hi) / 2


@pytest.mark.parametrize(("tn", "z"), [(20.0, 0.5), (12.0, 0.7), (30.0, 0.3)])
def test_card_settling_time_of_a_damped_card(tn, z):
    _, left = card_release(240.0, FS, deflection_deg=90.0, natural_period_s=tn, damping=z)
    _, right = card_release(240.0, FS, deflection_deg=-90.0, natural_period_s=tn, damping=z)
    r = card_settling([left, right], FS, limit_s=60.0)
    truth = _last_crossing(90.0, tn, z)
    assert r.times_s[0] == pytest.approx(truth, rel=0.01)
    assert r.times_s[1] == pytest.approx(truth, rel=0.01)
    assert r.settling_time_s == pytest.approx(truth, rel=0.01)
    assert r.deflection_deg == pytest.approx((90.0, -90.0), abs=1e-3)
    assert r.verdict == ("pass" if truth <= 60.0 else "fail")


def test_card_settling_refusals():
    _, h = card_release(240.0, FS)
    with pytest.raises(TypeTestError) as err:
        card_settling(h, FS)
    assert err.value.code == "limit_unknown"
    _, small = card_release(240.0, FS, deflection_deg=20.0)
    with pytest.raises(TypeTestError) as err:
        card_settling(small, FS, limit_s=30.0)
    assert err.value.code == "no_deflection"
    _, slow = card_release(60.0, FS, natural_period_s=60.0, damping=0.1)
    with pytest.raises(TypeTestError) as err:
        card_settling(slow, FS, limit_s=30.0)
    assert err.value.code == "not_settled"


def test_friction_error_class_limits():
    r = friction_error([0.12, -0.1], 0.0, field_ut=20.0)
    assert r.friction_error_deg == pytest.approx(0.12)
    assert r.check.limit == pytest.approx(3.0 / 20.0)
    assert r.verdict == "pass"
    r = friction_error([359.7, 0.2], 0.0, field_ut=20.0)  # across north: −0.3°
    assert r.returns_deg[0] == pytest.approx(-0.3, abs=1e-9)
    assert r.verdict == "fail"
    assert friction_error([359.7, 0.2], 0.0, field_ut=20.0, preset="iso25862-b").verdict == ("pass")
    with pytest.raises(TypeTestError) as err:
        friction_error([0.1], 0.0, field_ut=20.0)
    assert err.value.code == "too_few_releases"
    assert np.isfinite(r.check.limit)
