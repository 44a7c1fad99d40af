"""The private engine under spectral and response: one layer, no cycle, old imports kept.

Truth: the modules Python loads (a fresh interpreter's ``sys.modules``) and object identity of
the re-exported names.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from analysis import display, spectral
from analysis._engine import LAG_WINDOWS, band_variance, lag_window
from analysis.findings import spectral_findings

ROOT = Path(__file__).resolve().parents[2]


def _modules_after(code: str) -> set[str]:
    out = subprocess.run(
        [sys.executable, "-c", code + "\nimport sys, json; print(json.dumps(sorted(sys.modules)))"],
        capture_output=True,
        text=True,
        check=True,
        cwd=ROOT,
    )
    return set(json.loads(out.stdout.strip().splitlines()[-1]))


def test_the_response_needs_no_spectral_module():
    mods = _modules_after("import analysis.response")
    assert "analysis._engine" in mods
    assert "analysis.spectral" not in mods and "analysis.findings" not in mods


def test_old_imports_from_spectral_are_the_moved_objects():
    assert spectral.decimate_minmax is display.decimate_minmax
    assert spectral.log_bin is display.log_bin
    assert spectral.lag_window is lag_window
    assert spectral.band_variance is band_variance
    assert spectral.LAG_WINDOWS is LAG_WINDOWS


def test_the_evaluation_findings_come_from_the_findings_module():
    t = np.arange(3000) / 10.0
    x = 5.0 * np.sin(2 * np.pi * 0.1 * t)
    y = x + 0.05 * t  # a drift: the drift band dominates
    ev = spectral.evaluate(x, y, 10.0)
    codes = [d["code"] for d in ev.finding_details]
    assert codes[0] == "band_split" and "band_dominant" in codes
    assert ev.findings == tuple(d["text"] for d in ev.finding_details)
    assert spectral.spectral_findings is spectral_findings
    # the response inside the evaluation is the one frequency_response computes
    from analysis.response import frequency_response

    fr = frequency_response(x, y, 10.0)
    np.testing.assert_array_equal(ev.response.H, fr.H)
