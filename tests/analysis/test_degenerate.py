"""Degenerate records (issue 18 item 10): a constant error, an exact copy, a stuck device give a
stated result, never a crash, and ``--json`` never prints NaN or Infinity."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from analysis.spectral import evaluate

ROOT = Path(__file__).resolve().parents[2]
FS = 10.0
T = np.arange(3000) / FS
X = 5.0 * np.sin(2 * np.pi * T / 8.0) + 2.0 * np.sin(2 * np.pi * T / 13.0)


@pytest.mark.parametrize("offset", [0.0, 0.1, -2.5])
@pytest.mark.parametrize("method", ["bt", "welch"])
def test_a_constant_error_is_sigma_zero_exactly_with_one_finding(offset, method):
    ev = evaluate(X, X + offset, FS, method=method)
    assert ev.sigma == 0.0 and ev.sigma_time == 0.0 and ev.sigma_ci95 == (0.0, 0.0)
    assert ev.mean == pytest.approx(offset, abs=1e-12) and ev.rms == pytest.approx(abs(offset))
    assert [d["code"] for d in ev.finding_details] == ["error_constant"]
    assert all(b.fraction == 0.0 and b.sigma == 0.0 for b in ev.bands.values())
    json.dumps(ev.to_dict(arrays=True), allow_nan=False)  # raises on NaN or Infinity


def test_a_tiny_but_real_error_is_not_called_constant():
    e = 1e-4 * np.random.default_rng(0).standard_normal(T.size)
    ev = evaluate(X, X + e, FS)
    assert ev.sigma == pytest.approx(np.std(e), rel=0.01)
    assert "error_constant" not in [d["code"] for d in ev.finding_details]


def test_a_stuck_device_is_named_and_its_sigma_is_the_motion():
    ev = evaluate(X, np.full_like(X, 1.0), FS)
    assert ev.finding_details[0]["code"] == "device_constant"
    assert ev.sigma == pytest.approx(np.std(X), rel=1e-6)


@pytest.mark.parametrize("device", ["copy", "offset", "stuck"])
def test_the_cli_json_of_a_degenerate_record_is_strict_json(tmp_path, device):
    y = {"copy": X, "offset": X + 0.1, "stuck": np.full_like(X, 1.0)}[device]
    path = tmp_path / "run.csv"
    np.savetxt(
        path,
        np.c_[T, X, y],
        delimiter=",",
        fmt="%.6f",
        comments="",
        header="time_s,reference_deg,device_deg",
    )
    out = subprocess.run(
        [sys.executable, "-m", "analysis", "evaluate", str(path), "--json"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    if device == "stuck":
        # a frozen device is refused by the readers with its reason (code constant_signal),
        # never a crash: the CLI's refusal names the channel and what was expected
        assert out.returncode != 0 and "Traceback" not in out.stderr, out.stderr
        assert "does not vary" in out.stderr + out.stdout
        return
    assert out.returncode == 0, out.stderr
    assert "NaN" not in out.stdout and "Infinity" not in out.stdout
    d = json.loads(out.stdout)
    assert d["sigma_deg"] == 0.0
