"""A complete type test of one simulated gyro-compass and one magnetic compass.

Truth: the parameters the simulator was given (`GYRO`, `COMPASS`): latency τ → ω·τ,
settling time constant → the analytic settling time, deviation coefficients, output step,
rate and jitter, swirl k·ω(1 − e^{−t/T_l}), the card's release (with friction f, the card
rests f short of the meridian: the truth is a scan of D·θ(t) − f·e^{−ζω_n t}).
"""

import math

import pytest

from analysis.simulate_typetests import COMPASS, GYRO, type_test_records, write_type_test
from analysis.typetests import (
    card_settling,
    course_change,
    follow_up,
    friction_error,
    output_check,
    read_output_log,
    settling,
    static_error,
    swirl,
)


def test_records_are_deterministic_given_the_seed():
    a = type_test_records("compass", seed=3)["records"]["static"]["device"]
    b = type_test_records("compass", seed=3)["records"]["static"]["device"]
    c = type_test_records("compass", seed=4)["records"]["static"]["device"]
    assert (a == b).all() and not (a == c).all()


def test_gyro_compass_type_test(tmp_path):
    g = GYRO
    recs = type_test_records("gyro", seed=1)["records"]
    r = recs["ramps"]
    for rate in (5.0, 10.0, 15.0, 20.0):
        fu = follow_up(
            r["reference"],
            r["device"],
            r["fs"],
            rate_dps=rate,
            resolution_ref_deg=0.0,
            resolution_dev_deg=g["resolution_deg"],
        )
        assert fu.lag_s == pytest.approx(g["latency_s"], rel=0.01)
        assert fu.follow_up_error_deg == pytest.approx(rate * g["latency_s"], abs=0.05)
        assert fu.verdict == "pass"
    r = recs["course_change"]
    cc = course_change(r["reference"], r["device"], r["fs"])
    assert cc.transient_error_deg == pytest.approx(20.0 * g["latency_s"], abs=0.05)
    assert cc.verdict == "pass"
    r = recs["settling"]
    st = settling(
        r["device"], r["fs"], latitude_deg=g["latitude_deg"], true_heading_deg=g["true_heading_deg"]
    )
    tc, e0 = g["settle_time_constant_s"], g["initial_error_deg"]
    truth = tc * math.log(e0 * (1 - math.exp(-3600 / tc)) / 0.7) + 3600
    assert st.settling_time_s == pytest.approx(truth, rel=0.01)
    ts = st.settling_time_s
    spe = (
        g["settle_point_error_deg"]
        + sum(e0 * math.exp(-(ts + 1200 * k) / tc) for k in range(10)) / 10
    )
    assert st.settle_point_error_deg == pytest.approx(spe, abs=0.02)
    assert st.verdict == "pass"
    r = recs["static"]
    se = static_error(r["reference"], r["device"], r["fs"])
    for k, v in zip("ABCDE", g["static_coefficients"], strict=True):
        assert se.fit.coefficients_deg[k] == pytest.approx(v, abs=0.02)
    paths = {p.stem: p for p in write_type_test("gyro", tmp_path, seed=1)}
    out = output_check(
        read_output_log(paths["output"]), power_cut_s=g["power_cut_s"], preset="a821-hsc"
    )
    assert out.step_deg == pytest.approx(g["output_step_deg"], rel=0.01)
    assert out.mean_rate_hz == pytest.approx(g["output_rate_hz"], rel=0.01)
    assert out.jitter_s == pytest.approx(g["output_jitter_s"], rel=0.05)
    assert out.verdict == "pass"


def test_magnetic_compass_type_test():
    c = COMPASS
    recs = type_test_records("compass", seed=1)["records"]
    r = recs["ramps"]
    fu = follow_up(r["reference"], r["device"], r["fs"], rate_dps=20.0, preset="iso22090-2")
    assert fu.lag_s == pytest.approx(c["latency_s"], rel=0.01)
    r = recs["static"]
    se = static_error(r["reference"], r["device"], r["fs"], preset="iso25862-b")
    for k, v in zip("ABCDE", c["static_coefficients"], strict=True):
        assert se.fit.coefficients_deg[k] == pytest.approx(v, abs=0.02)
    r = recs["swirl"]
    sw = swirl(r["reference"], r["device"], r["fs"], field_ut=c["field_ut"])
    k, tl = c["swirl_drag_s"], c["swirl_liquid_time_constant_s"]
    assert sw.swirl_error_deg == pytest.approx(k * 6.0 * (1 - math.exp(-30.0 / tl)), rel=0.01)
    cs = card_settling(
        [recs["card_left"]["device"], recs["card_right"]["device"]], 20.0, limit_s=60.0
    )
    wn = 2 * math.pi / c["card_natural_period_s"]
    z, f = c["card_damping"], c["friction_deg"]
    wd = wn * math.sqrt(1 - z * z)
    last, s = 0.0, 0.0
    while s < 200.0:
        th = (
            90.0
            * math.exp(-z * wn * s)
            * (math.cos(wd * s) + z / math.sqrt(1 - z * z) * math.sin(wd * s))
        )
        if abs(th - f * math.exp(-z * wn * s)) > 1.0:
            last = s
        s += 0.001
    assert cs.settling_time_s == pytest.approx(last, rel=0.01)
    fr = friction_error(cs.rest_deg, c["heading_deg"], field_ut=c["field_ut"])
    assert fr.friction_error_deg == pytest.approx(f, abs=0.005)
    assert fr.verdict == "pass"  # 0.1° < 3/18 = 0.167°
