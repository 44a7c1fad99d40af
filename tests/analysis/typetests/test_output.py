"""Output checks of an NMEA heading log: step, rate, jitter, transmission error, alerts.

Truth: the simulated output's known step, rate and timing jitter σ (independent jitter of
each sentence: Δt has standard deviation √2·σ); the real LMG1903 gyro log re-parsed here by
a plain loop over its lines.
"""

import itertools
import math
from datetime import datetime, timedelta

import numpy as np
import pytest

from analysis.simulate_typetests import nmea_output, write_lines
from analysis.typetests import TypeTestError, output_check, read_output_log
from analysis.typetests.output import OutputLog


def _internal(duration=3600.0, rate=0.37):
    t = np.arange(0, duration, 0.01)
    return t, (100.0 + rate * t) % 360.0


@pytest.mark.parametrize(
    ("rate_hz", "step", "jitter"), [(10.0, 0.1, 0.005), (20.0, 1 / 6, 0.002), (1.0, 0.01, 0.05)]
)
def test_known_step_rate_and_jitter_come_back(tmp_path, rate_hz, step, jitter):
    t, h = _internal()
    path = write_lines(
        tmp_path / "out.log", nmea_output(t, h, rate_hz=rate_hz, step_deg=step, jitter_s=jitter)
    )
    log = read_output_log(path)
    r = output_check(log)
    assert r.mean_rate_hz == pytest.approx(rate_hz, rel=0.01)
    assert r.readings_per_second == pytest.approx(rate_hz, rel=0.01)
    assert r.step_deg == pytest.approx(step, rel=0.01)
    assert r.jitter_s == pytest.approx(jitter, rel=0.01)
    assert r.transmission_error_deg == pytest.approx(step / 2, rel=0.01)
    assert r.transmission_basis == "step"
    assert r.decimals == (1 if step == 0.1 else 4 if step != 0.01 else 2)


def test_transmission_error_against_the_internal_heading():
    # Truth: rounding to a step q errs by at most q/2, and a slow ramp visits every residue.
    t, h = _internal(600.0, rate=0.0123)
    ts = np.arange(0, 599.0, 0.1)
    hv = np.interp(ts, t, np.unwrap(h, period=360.0)) % 360
    q = np.round(hv / 0.25) * 0.25 % 360
    r = output_check(OutputLog(ts, q), reference=hv)
    assert r.transmission_basis == "reference"
    assert r.transmission_error_deg == pytest.approx(0.125, abs=0.002)
    assert r.checks[0].verdict == "pass"
    r = output_check(OutputLog(ts, np.round(hv / 0.5) * 0.5 % 360), reference=hv)
    assert r.transmission_error_deg == pytest.approx(0.25, abs=0.002)
    assert r.checks[0].verdict == "fail"


def test_alerts_at_a_power_cut(tmp_path):
    t, h = _internal(300.0)
    lines = nmea_output(t, h, rate_hz=10.0, power_cut_s=120.0, alert_delay_s=2.5)
    log = read_output_log(write_lines(tmp_path / "cut.log", lines))
    r = output_check(log, power_cut_s=120.0)
    by = {c.name: c for c in r.checks}
    assert by["power_fail_alert"].verdict == "pass"
    assert by["power_fail_alert"].value == pytest.approx(2.5, abs=0.01)
    assert by["system_fault_alert"].verdict == "pass"
    assert "(draft)" in by["power_fail_alert"].source
    assert {a.kind for a in r.alerts} == {"ALR", "ALF"}
    # no alerts at all: both fail; no cut: not tested
    plain = read_output_log(write_lines(tmp_path / "plain.log", nmea_output(t, h, rate_hz=10.0)))
    r = output_check(plain, power_cut_s=120.0)
    assert [c.verdict for c in r.checks[1:]] == ["fail", "fail"]
    r = output_check(plain)
    assert [c.verdict for c in r.checks[1:]] == ["not tested", "not tested"]
    assert r.verdict == "pass"


def test_only_one_alert_fails_the_other(tmp_path):
    t, h = _internal(200.0)
    lines = nmea_output(t, h, power_cut_s=50.0, alerts=("Power fail",))
    r = output_check(read_output_log(write_lines(tmp_path / "a.log", lines)), power_cut_s=50.0)
    assert {c.name: c.verdict for c in r.checks}["system_fault_alert"] == "fail"
    assert r.verdict == "fail"


def test_high_speed_craft_rate():
    t = np.arange(0, 60, 0.2)  # 5 Hz
    r = output_check(OutputLog(t, (t * 0.3) % 360), preset="a821-hsc")
    by = {c.name: c for c in r.checks}
    assert by["sentence_rate"].value == 5.0 and by["sentence_rate"].verdict == "fail"
    t = np.arange(0, 60, 0.1)
    r = output_check(OutputLog(t, (t * 0.3) % 360), preset="a821-hsc")
    assert {c.name: c for c in r.checks}["sentence_rate"].verdict == "pass"


def test_bad_times_are_refused():
    with pytest.raises(TypeTestError) as err:
        output_check(OutputLog(np.array([0.0, 1.0, 1.0, 2.0]), np.zeros(4)))
    assert err.value.code == "not_increasing"
    with pytest.raises(TypeTestError) as err:
        output_check(OutputLog(np.array([0.0, 1.0]), np.zeros(2)))
    assert err.value.code == "record_too_short"


def test_real_gyro_output_lmg1903(real_data):
    # ARSV Laurence M. Gould, LMG1903 day 085 (openrvdas d08eff2a, see SOURCE.md): $HEHDT at
    # 10 Hz to 0.1°, logger time "19+085:HH:MM:SS.sss". Truth: a plain loop over the lines.
    path = real_data / "openrvdas-lmg1903" / "LMG1903_lgyr.d085.log"
    times, decimals, values = [], set(), []
    for raw in path.read_text(encoding="ascii").splitlines():
        stamp, sentence = raw.split(" ", 1)
        yy, rest = stamp.split("+")
        doy, hh, mm, ss = rest.split(":")
        when = datetime(2000 + int(yy), 1, 1) + timedelta(
            days=int(doy) - 1, hours=int(hh), minutes=int(mm), seconds=float(ss)
        )
        times.append(when)
        field = sentence.split(",")[1]
        decimals.add(len(field.split(".")[1]))
        values.append(float(field))
    secs = [(w - times[0]).total_seconds() for w in times]
    dts = [b - a for a, b in itertools.pairwise(secs)]
    mean_dt = sum(dts) / len(dts)
    sd = math.sqrt(sum((d - mean_dt) ** 2 for d in dts) / (len(dts) - 1))
    r = output_check(read_output_log(path), preset="a821-hsc")
    assert r.n == len(times) == 10000
    assert r.decimals == max(decimals) == 1
    assert r.step_deg == pytest.approx(0.1, abs=1e-9)
    assert r.mean_rate_hz == pytest.approx((len(secs) - 1) / secs[-1], rel=1e-9)
    assert r.interval_std_s == pytest.approx(sd, rel=1e-6)
    assert r.max_interval_s == pytest.approx(max(dts), abs=1e-9)
    assert r.readings_per_second == 10.0
    assert r.transmission_error_deg == pytest.approx(0.05, abs=1e-9)
    assert r.verdict == "pass"
