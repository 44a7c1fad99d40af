"""``python -m analysis``: help, JSON output, exit status and end-to-end numbers."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from analysis.cli import main
from analysis.errors import LogFormatError
from analysis.readers import read_log

REPO = Path(__file__).resolve().parents[2]
SUBCOMMANDS = [
    "evaluate",
    "deterministic",
    "profile",
    "program",
    "simulate",
    "validate",
    "sequential",
]


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _write_pair_csv(path, t, x, y):
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("time_s,reference_deg,device_deg\n")
        for row in zip(t, x, y, strict=True):
            fh.write("{:.4f},{:.6f},{:.6f}\n".format(*row))


def test_python_m_analysis_runs_and_prints_help():
    proc = subprocess.run(
        [sys.executable, "-m", "analysis", "--help"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert proc.returncode == 0
    for name in SUBCOMMANDS:
        assert name in proc.stdout


@pytest.mark.parametrize("name", SUBCOMMANDS)
def test_each_subcommand_has_help(name, capsys):
    with pytest.raises(SystemExit) as exc:
        main([name, "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: python -m analysis {name}")


def test_evaluate_json_on_a_csv_gives_the_known_sigma(tmp_path, capsys):
    # Truth: the device reads the bench plus a 0.3° sine at 0.5 Hz and a 0.1° offset:
    # σ = 0.3/√2, mean 0.1, RMS = √(0.1² + 0.045).
    fs = 10.0
    t = np.arange(6000) / fs
    x = 5 * np.sin(2 * np.pi * 0.1 * t) + 2 * np.sin(2 * np.pi * 0.17 * t + 1)
    y = x + 0.1 + 0.3 * np.sin(2 * np.pi * 0.5 * t)
    log = tmp_path / "run.csv"
    _write_pair_csv(log, t, x, y)
    code, out, err = _run(capsys, "evaluate", str(log), "--json", "--band", "0.4", "0.6")
    assert code == 0, err
    d = json.loads(out)
    for key in (
        "sigma_deg",
        "mean_deg",
        "rms_deg",
        "sigma_time_deg",
        "sigma_ci95_deg",
        "dof",
        "n",
        "fs_hz",
        "duration_s",
        "bands",
        "findings",
        "latency",
        "method",
        "resolution_hz",
        "analysis_version",
    ):
        assert key in d
    sigma = 0.3 / math.sqrt(2)
    assert d["sigma_deg"] == pytest.approx(sigma, rel=0.01)
    assert d["sigma_time_deg"] == pytest.approx(sigma, rel=0.01)
    assert d["mean_deg"] == pytest.approx(0.1, abs=1e-3)
    assert d["rms_deg"] == pytest.approx(math.hypot(0.1, sigma), rel=0.01)
    lo, hi = d["sigma_ci95_deg"]
    assert lo < sigma < hi
    assert d["band"]["sigma_deg"] == pytest.approx(sigma, rel=0.01)
    assert d["n"] == 6000 and d["fs_hz"] == pytest.approx(fs)
    assert d["method"] == "blackman-tukey"


def test_evaluate_prints_a_readable_table(tmp_path, capsys):
    fs = 10.0
    t = np.arange(3000) / fs
    x = 5 * np.sin(2 * np.pi * 0.1 * t)
    _write_pair_csv(tmp_path / "run.csv", t, x, x + 0.2 * np.sin(2 * np.pi * 0.3 * t))
    code, out, _ = _run(capsys, "evaluate", str(tmp_path / "run.csv"), "--method", "welch")
    assert code == 0
    assert "σ spectral    0.14" in out
    assert "welch" in out and "findings" in out


def test_a_bad_file_exits_2_with_the_readers_message_and_no_stdout(tmp_path, capsys):
    log = tmp_path / "broken.csv"
    log.write_text("time_s,reference_deg,device_deg\n0,1,1\n0.1,1,1\n0.2,abc,1\n0.3,1,1\n")
    with pytest.raises(LogFormatError) as exc:  # the reader's own message is the truth
        read_log(log)
    code, out, err = _run(capsys, "evaluate", str(log), "--json")
    assert code == 2
    assert out == ""
    assert str(exc.value) in err
    assert "broken.csv, line 4" in err


def test_a_missing_file_exits_2(tmp_path, capsys):
    code, out, err = _run(capsys, "evaluate", str(tmp_path / "nope.csv"))
    assert code == 2 and out == "" and "nope.csv" in err


def test_deterministic_reads_periods_from_file_names_and_builds_the_table(tmp_path, capsys):
    # Truth: a first-order lag τ = 0.1 s: RMS = A·|H − 1|/√2, H = 1/(1 + j2πτ/T).
    fs, tau = 20.0, 0.1
    logs, truth = [], {}
    for amp in (2, 10):
        for period in (3, 7):
            t = np.arange(int(5 * period * fs)) / fs
            w = 2 * np.pi / period
            h = 1 / (1 + 1j * w * tau)
            x = amp * np.sin(w * t)
            y = amp * abs(h) * np.sin(w * t + np.angle(h))
            path = tmp_path / f"incl_A{amp}_T{period}s.csv"
            _write_pair_csv(path, t, x, y)
            logs.append(str(path))
            truth[(amp, period)] = amp * abs(h - 1) / math.sqrt(2)
    code, out, err = _run(capsys, "deterministic", *logs, "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["amplitudes_deg"] == [2, 10] and d["periods_s"] == [3, 7]
    for i, a in enumerate((2, 10)):
        for j, p in enumerate((3, 7)):
            assert d["rms_deg"][i][j] == pytest.approx(truth[(a, p)], rel=1e-3)
    assert (d["worst"]["amplitude_deg"], d["worst"]["period_s"]) == (10, 3)
    code, out, _ = _run(capsys, "deterministic", *logs)
    assert code == 0 and out.startswith("RMS error, deg") and "worst: ±10°, T = 3 s" in out


def test_deterministic_without_a_period_is_an_error(tmp_path, capsys):
    t = np.arange(200) / 20.0
    path = tmp_path / "run.csv"
    _write_pair_csv(path, t, np.sin(t), np.sin(t))
    code, out, err = _run(capsys, "deterministic", str(path))
    assert code == 2 and out == "" and "no bench period" in err
    code, out, _ = _run(capsys, "deterministic", str(path), "--period", str(2 * math.pi))
    assert code == 0


def test_profile_writes_a_table_that_reads_back(tmp_path, capsys):
    out_csv = tmp_path / "profile.csv"
    code, out, err = _run(capsys, "profile", "--paper", "--out", str(out_csv), "--json")
    assert code == 0, err
    first = json.loads(out)["profile"]
    code, out, _ = _run(
        capsys, "profile", "--table", str(out_csv), "--band", "0.05", "0.6", "--json"
    )
    again = json.loads(out)["profile"]
    assert again["sigma_deg"] == pytest.approx(first["sigma_deg"], rel=1e-6)


def test_program_writes_a_time_table_with_the_programs_variance(tmp_path, capsys):
    # Truth: the written angle column's variance equals Σ A_i²/2 (whole period, exact).
    table = tmp_path / "prog.csv"
    code, out, err = _run(
        capsys,
        "program",
        "--paper",
        "--seed",
        "7",
        "--duration",
        "300",
        "--fs",
        "10",
        "--out",
        str(table),
        "--json",
    )
    assert code == 0, err
    prog = json.loads(out)["program"]
    data = np.loadtxt(table, delimiter=",", comments=("#", "t_s"), usecols=(1,))
    assert data.size == 3000
    assert np.var(data) == pytest.approx(prog["sigma_deg"] ** 2, rel=1e-4)


def test_simulate_then_evaluate_recovers_the_analytic_sigma(tmp_path, capsys):
    # Truth: the simulator's analytic σ of its device on the program (simulate.py).
    log = tmp_path / "incl.csv"
    code, out, err = _run(
        capsys,
        "simulate",
        "--device",
        "inclinometer",
        "--paper",
        "--seed",
        "3",
        "--fs",
        "10",
        "--duration",
        "600",
        "--out",
        str(log),
        "--json",
    )
    assert code == 0, err
    sim = json.loads(out)["simulation"]
    code, out, err = _run(capsys, "evaluate", str(log), "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["sigma_deg"] == pytest.approx(sim["sigma_analytic_deg"], rel=0.03)


def test_simulate_a_compass_as_nmea_and_evaluate_the_heading(tmp_path, capsys):
    dev, bench = tmp_path / "compass.nmea", tmp_path / "bench.csv"
    code, out, err = _run(
        capsys,
        "simulate",
        "--device",
        "compass",
        "--paper",
        "--axis",
        "yaw",
        "--seed",
        "5",
        "--duration",
        "600",
        "--format",
        "nmea",
        "--out",
        str(dev),
        "--bench-out",
        str(bench),
        "--json",
    )
    assert code == 0, err
    sim = json.loads(out)["simulation"]
    code, out, err = _run(capsys, "evaluate", str(dev), "--bench", str(bench), "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["heading"] is True
    # the AR(1) drift (τ = 60 s) is one realisation over 10 minutes: 15 %
    assert d["sigma_deg"] == pytest.approx(sim["sigma_analytic_deg"], rel=0.15)


def test_evaluate_a_real_gyrocompass_against_a_seapath(real_data, capsys):
    # Truth: SOURCE.md of openrvdas-nbp1406: gyro minus s330 heading, mean +0.006°, std 0.30°
    # over 624 s (checked there independently of this code).
    folder = real_data / "openrvdas-nbp1406"
    code, out, err = _run(
        capsys,
        "evaluate",
        str(folder / "NBP1406_gyr1-2014-08-01.log"),
        "--bench",
        str(folder / "NBP1406_s330-2014-08-01.log"),
        "--quantity",
        "heading",
        "--json",
    )
    assert code == 0, err
    d = json.loads(out)
    assert d["heading"] is True
    assert d["sigma_deg"] == pytest.approx(0.30, abs=0.01)
    assert d["mean_deg"] == pytest.approx(0.006, abs=0.005)
    assert d["sigma_deg"] == pytest.approx(d["sigma_time_deg"], rel=1e-9)


def test_profile_from_a_real_ship_roll_record(real_data, capsys):
    # Truth: SOURCE.md of tsss-hakusan: roll std 270 (counts), Welch peak at 0.059 Hz.
    rec = real_data / "tsss-hakusan" / "HAKUSAN.txt"
    code, out, err = _run(
        capsys,
        "profile",
        "--record",
        str(rec),
        "--record-fs",
        "1",
        "--channel",
        "Rolling",
        "--json",
    )
    assert code == 0, err
    p = json.loads(out)["profile"]
    assert p["sigma_deg"] == pytest.approx(270, rel=0.01)
    assert p["peak_hz"] == pytest.approx(0.059, abs=1 / 256)  # one Welch bin


# --- time base, holes, instants, headings (issue 8 items 2, 3, 4, 6) ---------------------------


def _motion(t):
    return 2.0 * np.sin(2 * np.pi * t / 3.1 + 0.3) + 3.0 * np.sin(2 * np.pi * t / 7.3 + 1.1)


def _write_one(path, header, t, v):
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(header + "\n")
        for a, b in zip(t, v, strict=True):
            fh.write(f"{a:.4f},{b:.6f}\n")
    return str(path)


def _codes(d):
    return [f["code"] for f in d["finding_details"]]


def test_evaluate_keeps_one_relative_clock_and_rezero_is_a_finding(tmp_path, capsys):
    # device log 2 s later than the bench on one clock; truth: σ of its 0.02° white noise
    rng = np.random.default_rng(5)
    tb, td = np.arange(0.0, 300.0, 0.1), np.arange(2.0, 300.0, 0.1)
    noise = 0.02 * rng.standard_normal(td.size)
    bench = _write_one(tmp_path / "bench.csv", "t,x", tb, _motion(tb))
    dev = _write_one(tmp_path / "dev.csv", "t,y", td, _motion(td) + 0.3 + noise)
    code, out, _ = _run(capsys, "evaluate", dev, "--bench", bench, "--json")
    d = json.loads(out)
    assert code == 0 and d["sigma_deg"] == pytest.approx(np.std(noise), rel=0.02)
    assert d["mean_deg"] == pytest.approx(0.3, abs=0.002)
    code, out, _ = _run(capsys, "evaluate", dev, "--bench", bench, "--rezero", "--json")
    d = json.loads(out)
    assert {"rezeroed", "latency_start_share"} <= set(_codes(d)) and d["sigma_deg"] > 1.0


def test_evaluate_refuses_a_hole_and_splits_it_on_request(tmp_path, capsys):
    rng = np.random.default_rng(6)
    tb = np.arange(0.0, 600.0, 0.1)
    td = tb[(tb < 200.0) | (tb >= 260.0)]
    noise = 0.05 * rng.standard_normal(td.size)
    bench = _write_one(tmp_path / "bench.csv", "t,x", tb, _motion(tb))
    dev = _write_one(tmp_path / "dev.csv", "t,y", td, _motion(td) + noise)
    code, out, err = _run(capsys, "evaluate", dev, "--bench", bench, "--json")
    assert code == 2 and out == ""
    assert err.startswith("error: dev.csv") and "a hole in time: 60.1 s" in err
    code, out, _ = _run(capsys, "evaluate", dev, "--bench", bench, "--on-gap", "split", "--json")
    d = json.loads(out)
    # truth: the noise of the longest part, 260–599.9 s
    assert "gap_split" in _codes(d)
    assert d["sigma_deg"] == pytest.approx(np.std(noise[td >= 260.0]), rel=0.01)
    assert any(s.startswith("1 hole(s) in time") for s in d["findings"])


def test_evaluate_a_2_hz_device_against_a_10_hz_bench(tmp_path, capsys):
    # truth: the error on the device's own instants against the analytic bench motion
    rng = np.random.default_rng(7)
    tb, td = np.arange(0.0, 600.0, 0.1), np.arange(0.03, 600.0, 0.5)
    e = 0.05 * rng.standard_normal(td.size)
    bench = _write_one(tmp_path / "bench.csv", "t,x", tb, _motion(tb))
    dev = _write_one(tmp_path / "dev.csv", "t,y", td, _motion(td) + e)
    code, out, _ = _run(capsys, "evaluate", dev, "--bench", bench, "--json")
    d = json.loads(out)
    assert code == 0 and d["fs_hz"] == pytest.approx(2.0)
    assert d["sigma_deg"] == pytest.approx(np.std(e), rel=0.03)


def test_evaluate_detects_a_heading_from_its_column_name(tmp_path, capsys):
    # headings across north written in [0, 360); truth: a constant 0.1° + white 0.03° error
    rng = np.random.default_rng(8)
    tb, td = np.arange(0.0, 300.0, 0.5), np.arange(0.25, 300.0, 0.5)
    e = 0.1 + 0.03 * rng.standard_normal(td.size)

    def heading(t):
        return 355.0 + 0.05 * t + _motion(t)

    bench = _write_one(tmp_path / "bench.csv", "t,hdg", tb, np.mod(heading(tb), 360))
    dev = _write_one(tmp_path / "dev.csv", "t,hdg", td, np.mod(heading(td) + e, 360))
    code, out, _ = _run(capsys, "evaluate", dev, "--bench", bench, "--json")
    d = json.loads(out)
    assert code == 0 and d["heading"] and "heading_detected" in _codes(d)
    assert d["sigma_deg"] == pytest.approx(np.std(e), rel=0.03)
