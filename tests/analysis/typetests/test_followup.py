"""Follow-up error and rapid course change on simulated turntables.

Truth: a device whose output is its input delayed by τ has, on a plateau at ω, the error
−ω·τ (analytic; the simulator evaluates the program at t − τ exactly).
"""

import numpy as np
import pytest

from analysis.simulate_typetests import course_change_program, latency_device, turntable_ramps
from analysis.typetests import TypeTestError, course_change, follow_up

FS = 50.0


@pytest.mark.parametrize("rate", [5.0, 10.0, 15.0, 20.0])
@pytest.mark.parametrize("tau", [0.02, 0.05])
def test_latency_device_has_follow_up_error_omega_tau(rate, tau):
    _, x, y = latency_device(turntable_ramps([5.0, 10.0, 15.0, 20.0]), FS, latency_s=tau)
    r = follow_up(x, y, FS, rate_dps=rate)
    assert r.follow_up_error_deg == pytest.approx(rate * tau, rel=0.01)
    assert r.lag_s == pytest.approx(tau, rel=0.01)
    # the device lags: on the plateau its mean error is opposite to the rate, |·| ≤ ω·τ
    assert 0.9 * rate * tau < abs(r.mean_error_deg) <= rate * tau * 1.0001


def test_limit_depends_on_the_rate_band():
    _, x, y = latency_device(turntable_ramps([10.0, 15.0]), FS, latency_s=0.06)
    at10 = follow_up(x, y, FS, rate_dps=10.0)  # 0.6° > 0.5° up to 10°/s
    at15 = follow_up(x, y, FS, rate_dps=15.0)  # 0.9° < 1.5° at 10–20°/s
    assert (at10.check.limit, at10.verdict) == (0.5, "fail")
    assert (at15.check.limit, at15.verdict) == (1.5, "pass")
    assert "5.3.4" in at10.check.source


def test_offset_is_removed_and_noise_enters_U():
    prog = turntable_ramps([10.0], hold_s=60.0)
    _, x, y = latency_device(prog, FS, latency_s=0.03, offset_deg=0.7, noise_deg=0.01, seed=3)
    r = follow_up(x, y, FS, rate_dps=10.0, resolution_dev_deg=0.1)
    assert r.offset_deg == pytest.approx(0.7, abs=0.002)
    # max of |−0.3 + noise| over 3000 samples: 0.3 plus at most ~4σ
    assert 0.3 < r.follow_up_error_deg < 0.3 + 0.05
    assert r.U_deg == pytest.approx(2 * np.sqrt(0.1**2 / 12 + 0.01**2), rel=0.05)


@pytest.mark.parametrize("tau", [0.040, 0.046])
def test_guarded_rule_accepts_below_the_guard_band(tau):
    # Truth: ILAC-G8 guarded acceptance with a normal state of knowledge, u = U/2:
    # accept when q ≤ L − z₀.₉₇₅·u (JCGM 106 §8.3.2), z₀.₉₇₅ = 1.95996.
    _, x, y = latency_device(turntable_ramps([10.0]), FS, latency_s=tau, noise_deg=0.005)
    simple = follow_up(x, y, FS, rate_dps=10.0, rule="simple")
    guarded = follow_up(x, y, FS, rate_dps=10.0, rule="guarded")
    acc = 0.5 - 1.959964 * guarded.U_deg / 2
    assert guarded.check.acceptance_limit == pytest.approx(acc, rel=1e-3)
    assert simple.verdict == ("pass" if simple.check.value <= 0.5 else "fail")
    assert guarded.verdict == ("pass" if guarded.check.value <= acc else "fail")


def test_a_ramp_that_never_reaches_the_rate_is_refused():
    _, x, y = latency_device(turntable_ramps([5.0]), FS, latency_s=0.02)
    with pytest.raises(TypeTestError) as err:
        follow_up(x, y, FS, rate_dps=10.0)
    assert err.value.code == "rate_not_reached"
    assert err.value.params["max_rate_dps"] == pytest.approx(5.0, rel=1e-6)


def test_a_rate_beyond_the_preset_is_refused():
    _, x, y = latency_device(turntable_ramps([25.0]), FS, latency_s=0.02)
    with pytest.raises(TypeTestError) as err:
        follow_up(x, y, FS, rate_dps=25.0)
    assert err.value.code == "rate_out_of_range"


def test_bad_input_is_refused_with_codes():
    with pytest.raises(TypeTestError) as err:
        follow_up([0, 1, 2], [0, 1], FS, rate_dps=1.0)
    assert err.value.code == "not_same_length"
    with pytest.raises(TypeTestError) as err:
        follow_up([0, np.nan, 2], [0, 1, 2], FS, rate_dps=1.0)
    assert err.value.code == "not_finite"
    with pytest.raises(TypeTestError) as err:
        follow_up([0, 1, 2], [0, 1, 2], 0.0, rate_dps=1.0)
    assert err.value.code == "bad_rate"
    with pytest.raises(TypeTestError) as err:
        follow_up([0, 1, 2], [0, 1, 2], FS, rate_dps=1.0, preset="nope")
    assert err.value.code == "unknown_preset"


@pytest.mark.parametrize(("preset", "limit"), [("iso22090-1", 4.5), ("a821-hsc", 3.0)])
def test_course_change_transient_of_a_delayed_device(preset, limit):
    tau = 0.18  # 20°/s · 0.18 s = 3.6°: within ISO's 4.5°, beyond A.821's 3°
    prog = course_change_program(turn_deg=180.0, rate_dps=20.0, start_deg=300.0)
    _, x, y = latency_device(prog, FS, latency_s=tau)
    r = course_change(x, y, FS, preset=preset)
    assert r.turn_deg == pytest.approx(180.0, abs=0.01)
    assert r.peak_rate_dps == pytest.approx(20.0, rel=1e-6)
    assert r.transient_error_deg == pytest.approx(20.0 * tau, rel=0.01)
    assert abs(r.residual_deg) < 1e-6
    assert r.checks[0].limit == limit
    assert r.verdict == ("pass" if limit >= 3.6 else "fail")


def test_a_turn_too_fast_for_the_test_fails_the_rate_check():
    _, x, y = latency_device(course_change_program(rate_dps=25.0), FS, latency_s=0.01)
    r = course_change(x, y, FS)
    assert r.checks[1].name == "turn_rate" and r.checks[1].verdict == "fail"


def test_no_course_change_is_refused():
    _, x, y = latency_device(course_change_program(turn_deg=90.0), FS, latency_s=0.01)
    with pytest.raises(TypeTestError) as err:
        course_change(x, y, FS)
    assert err.value.code == "no_course_change"
