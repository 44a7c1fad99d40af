"""Settling of a gyro-compass with a known time constant.

Truth: for ``h = ψ + s + e₀e^{−t/T}`` the three readings at t, t + 30 min, t + 60 min
span ``e₀e^{−t/T}(1 − e^{−3600/T})``, so the first band ≤ 0.7° is at
``t* = T·ln(e₀(1 − e^{−3600/T})/0.7)`` and the settling time is t* + 3600 s (analytic). For a
damped oscillation the truth is a plain loop over candidate times on the analytic function.
"""

import math

import numpy as np
import pytest

from analysis.simulate_typetests import settling_gyro
from analysis.typetests import TypeTestError, settle_point_repeatability, settling

FS = 1.0


def _exp(t, e0, tc):
    return e0 * math.exp(-t / tc)


@pytest.mark.parametrize(("e0", "tc"), [(30.0, 3600.0), (60.0, 2400.0), (10.0, 5400.0)])
def test_aperiodic_settling_time_is_analytic(e0, tc):
    _t, h = settling_gyro(
        12 * 3600, FS, true_heading_deg=90.0, initial_error_deg=e0, time_constant_s=tc
    )
    r = settling(h, FS, latitude_deg=50.0, true_heading_deg=90.0)
    truth = tc * math.log(e0 * (1 - math.exp(-3600 / tc)) / 0.7) + 3600.0
    assert r.settled
    assert r.settling_time_s == pytest.approx(truth, abs=1.0 / FS + 1e-9)
    assert r.band_deg <= 0.7


def test_settle_point_is_the_mean_of_ten_readings_twenty_minutes_apart():
    e0, tc, spe = 30.0, 3600.0, 0.3
    _t, h = settling_gyro(
        12 * 3600,
        FS,
        true_heading_deg=359.8,
        initial_error_deg=e0,
        time_constant_s=tc,
        settle_point_error_deg=spe,
    )
    r = settling(h, FS, latitude_deg=60.0, true_heading_deg=359.8)
    ts = r.settling_time_s
    readings = [spe + _exp(ts + 1200 * k, e0, tc) for k in range(10)]  # about ψ
    mean = sum(readings) / 10
    rms = math.sqrt(sum((v - mean) ** 2 for v in readings) / 10)
    assert r.settle_point_error_deg == pytest.approx(mean, abs=0.02)
    assert r.rms_deg == pytest.approx(rms, rel=0.01)
    # limits scale with sec φ: 0.75°/cos 60° = 1.5°, 0.25°/cos 60° = 0.5°
    limits = {c.name: c.limit for c in r.checks}
    assert limits["settle_point_error"] == pytest.approx(1.5)
    assert limits["settle_rms"] == pytest.approx(0.5)
    assert r.verdict == "pass"


def test_damped_oscillation_settling_by_a_plain_loop():
    e0, tc, period = 40.0, 3000.0, 5000.0
    _t, h = settling_gyro(
        14 * 3600,
        FS,
        initial_error_deg=e0,
        time_constant_s=tc,
        damped_period_s=period,
        true_heading_deg=45.0,
    )

    def f(s):
        return e0 * math.exp(-s / tc) * math.cos(2 * math.pi * s / period)

    truth = None
    for i in range(0, 14 * 3600 - 3600):
        v = (f(i), f(i + 1800), f(i + 3600))
        if max(v) - min(v) <= 0.7:
            truth = i + 3600
            break
    r = settling(h, FS, latitude_deg=0.0, true_heading_deg=45.0)
    assert truth is not None
    assert r.settling_time_s == pytest.approx(truth, abs=1.0)


def test_slow_gyro_fails_and_short_record_is_refused():
    _, h = settling_gyro(7 * 3600, FS, initial_error_deg=60.0, time_constant_s=20000.0)
    r = settling(h, FS, latitude_deg=30.0)
    assert not r.settled and r.verdict == "fail"
    _, h = settling_gyro(3 * 3600, FS, initial_error_deg=60.0, time_constant_s=20000.0)
    with pytest.raises(TypeTestError) as err:
        settling(h, FS, latitude_deg=30.0)
    assert err.value.code == "record_too_short"
    with pytest.raises(TypeTestError) as err:
        settling(h[:3000], FS, latitude_deg=30.0)
    assert err.value.code == "record_too_short"


def test_settle_point_needs_latitude_below_the_pole():
    _, h = settling_gyro(12 * 3600, FS)
    with pytest.raises(TypeTestError) as err:
        settling(h, FS, latitude_deg=90.0)
    assert err.value.code == "latitude_required"


def test_without_time_for_ten_readings_the_settle_point_is_not_tested():
    _, h = settling_gyro(5 * 3600, FS, initial_error_deg=50.0, time_constant_s=2400.0)
    r = settling(h, FS, latitude_deg=10.0, true_heading_deg=90.0)
    assert r.settled and r.settle_point_deg is None
    assert [c.verdict for c in r.checks] == ["pass", "not tested", "not tested"]
    assert r.verdict == "pass"


def test_repeatability_of_run_ups():
    lat = 45.0
    limit = 0.25 / math.cos(math.radians(lat))
    runs = []
    for spe in (0.0, 0.2, 0.3):
        _, h = settling_gyro(
            12 * 3600,
            FS,
            settle_point_error_deg=spe,
            true_heading_deg=0.1,
            noise_deg=0.01,
            seed=int(10 * spe),
        )
        runs.append(settling(h, FS, latitude_deg=lat, true_heading_deg=0.1))
    r = settle_point_repeatability(runs, latitude_deg=lat)
    sp = np.array([x.settle_point_deg for x in runs])
    sp = (sp + 180) % 360 - 180
    assert r.spread_deg == pytest.approx(sp.max() - sp.min(), abs=1e-9)
    assert r.spread_deg == pytest.approx(0.3, abs=0.02)
    assert r.check.limit == pytest.approx(limit)
    assert r.verdict == "pass"
    with pytest.raises(TypeTestError) as err:
        settle_point_repeatability(runs[:1], latitude_deg=lat)
    assert err.value.code == "too_few_runups"
