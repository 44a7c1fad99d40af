"""The type-test subcommands: each reads its log, prints a table or JSON without NaN, and
refuses bad input with exit status 2 and one line on stderr.

Truth: the simulated devices' analytic values (ω·τ, the deviation coefficients, the
output's step and rate), as in the function tests.
"""

import json
import math

import numpy as np
import pytest

from analysis import simulate_typetests as S
from analysis.cli import main


def _no_nan(text):
    def bad(c):
        raise AssertionError(f"JSON holds {c}")

    return json.loads(text, parse_constant=bad)


@pytest.fixture
def logs(tmp_path):
    out = {}
    t, x, y = S.latency_device(S.turntable_ramps([10.0, 20.0]), 20.0, latency_s=0.04)
    out["ramps"] = S.write_table(tmp_path / "ramps.csv", t, x, y)
    t, x, y = S.latency_device(S.course_change_program(), 20.0, latency_s=0.1)
    out["cc"] = S.write_table(tmp_path / "cc.csv", t, x, y)
    t, h = S.settling_gyro(8 * 3600, 0.1, true_heading_deg=90.0)
    out["settle"] = S.write_table(tmp_path / "settle.csv", t, device=h)
    t, x, y = S.deviating_compass(S.static_holds(8), 10.0, coefficients=(0.3, 1.0, -0.5, 0.2, 0.1))
    out["static"] = S.write_table(tmp_path / "static.csv", t, x, y)
    t, x, y = S.deviating_compass(S.static_holds(3), 10.0)
    out["static3"] = S.write_table(tmp_path / "static3.csv", t, x, y)
    prog = S.course_change_program(rate_dps=6.0, accel_dps2=600.0)
    t, x, y = S.swirl_compass(prog, 20.0, drag_s=0.5, liquid_time_constant_s=20.0)
    out["swirl"] = S.write_table(tmp_path / "swirl.csv", t, x, y)
    t, h = S.card_release(240.0, 20.0)
    out["card"] = S.write_table(tmp_path / "card.csv", t, device=h)
    t = np.arange(0, 600, 0.01)
    lines = S.nmea_output(t, (10 + 0.3 * t) % 360, rate_hz=10.0, step_deg=0.1, power_cut_s=300)
    out["nmea"] = S.write_lines(tmp_path / "out.log", lines)
    return out


def _run(capsys, argv):
    rc = main(argv)
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def test_follow_up_json(capsys, logs):
    rc, out, _ = _run(
        capsys, ["follow-up", str(logs["ramps"]), "--rate", "10", "--rate", "20", "--json"]
    )
    assert rc == 0
    d = _no_nan(out)
    assert d["test"] == "follow_up"
    assert [r["follow_up_error_deg"] for r in d["result"]] == pytest.approx([0.4, 0.8], rel=0.01)
    assert [r["check"]["limit"] for r in d["result"]] == [0.5, 1.5]


def test_every_subcommand_prints_a_table_and_json(capsys, logs):
    cases = {
        "course-change": [str(logs["cc"])],
        "settling": [str(logs["settle"]), "--latitude", "50", "--true-heading", "90"],
        "static": [str(logs["static"])],
        "output": [str(logs["nmea"]), "--power-cut", "300"],
        "swirl": [str(logs["swirl"]), "--field", "18"],
        "card-settling": [str(logs["card"]), "--limit", "60"],
        "band-peak": [str(logs["cc"])],
    }
    for cmd, argv in cases.items():
        rc, out, err = _run(capsys, [cmd, *argv])
        assert rc == 0, (cmd, err)
        assert "pass" in out or "fail" in out
        rc, out, err = _run(capsys, [cmd, *argv, "--json"])
        assert rc == 0, (cmd, err)
        d = _no_nan(out)
        assert d["result"]["verdict"] in ("pass", "fail", "not tested"), cmd
    rc, out, _ = _run(capsys, ["static", str(logs["static"]), "--json"])
    fit = _no_nan(out)["result"]["fit"]["coefficients_deg"]
    assert [fit[k] for k in "ABCDE"] == pytest.approx([0.3, 1.0, -0.5, 0.2, 0.1], abs=0.02)
    rc, out, _ = _run(capsys, ["swirl", str(logs["swirl"]), "--field", "18", "--json"])
    assert _no_nan(out)["result"]["swirl_error_deg"] == pytest.approx(
        0.5 * 6 * (1 - math.exp(-1.5)), rel=0.01
    )
    rc, out, _ = _run(capsys, ["output", str(logs["nmea"]), "--json"])
    r = _no_nan(out)["result"]
    assert r["step_deg"] == pytest.approx(0.1) and r["readings_per_second"] == 10


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["follow-up", "{ramps}", "--rate", "30"], "no follow-up limit"),
        (["follow-up", "{cc}", "--rate", "10"], "never holds 10°/s"),
        (["static", "{static3}"], "at least 4"),
        (["card-settling", "{card}"], "give it explicitly"),
        (["swirl", "{ramps}", "--field", "18"], "6°/s"),
        (["static", "{static}", "--preset", "nope"], "unknown preset"),
    ],
)
def test_refusals_exit_2_with_one_line(capsys, logs, argv, words):
    argv = [a.format(**{k: str(v) for k, v in logs.items()}) for a in argv]
    rc, out, err = _run(capsys, argv)
    assert rc == 2 and out == ""
    assert err.startswith("error: ") and words in err and err.count("\n") == 1


def test_simulate_typetest_writes_records_that_the_commands_test(capsys, tmp_path):
    rc, out, _ = _run(
        capsys, ["simulate-typetest", "--kind", "compass", "--out", str(tmp_path), "--json"]
    )
    assert rc == 0
    d = _no_nan(out)
    assert sorted(p.split("/")[-1] for p in d["written"]) == [
        "card_left.csv",
        "card_right.csv",
        "friction_left.csv",
        "friction_right.csv",
        "ramps.csv",
        "static.csv",
        "swirl.csv",
    ]
    for cmd in d["commands"]:
        argv = cmd.split()[3:]  # after "python -m analysis"
        rc, out, err = _run(capsys, [*argv, "--json"])
        assert rc == 0, (cmd, err)
        assert _no_nan(out)["result"]["verdict"] == "pass", cmd
