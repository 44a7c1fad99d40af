"""The uncertainty budget's U against a Monte Carlo propagation (JCGM 101).

Run: ``.venv/bin/python benchmarks/bench_uncertainty.py [RUNS | --quick]``

For each case the reference's errors (scale κ, time offset δ, random error of variance
rectangular on [0, u_ref²]) are drawn from their stated distributions, RUNS bench runs of a
Gaussian motion (σ 5°, 0.05–0.5 Hz, 5 min at 5 Hz) and a device with a gain error, a lag and
white noise are simulated and evaluated by :func:`analysis.spectral.evaluate`
(:func:`analysis.uncertainty.monte_carlo_sigma`). It prints the MC 95 % coverage interval
half-width of σ̂, the budget's median U, their ratio (target 0.9–1.1), the budget's k and how
often the budget's interval covered the process σ.

The last two cases are outside the target and show the model's limits (module docstring):
a reference noisier than half the device's noise, and a device error that does not follow the
motion with a dominant scale error (U conservative).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from analysis.uncertainty import ReferenceData, monte_carlo_sigma

CASES = {
    "sampling-dominated": {
        "reference": ReferenceData(
            ref_uncertainty_deg=0.005, scale_error=0.001, timing_s=0.002, resolution_deg=0.01
        ),
        "lag_s": 0.02,
        "noise_deg": 0.05,
    },
    "scale (gain error 2 %, κ ±1 %)": {
        "reference": ReferenceData(scale_error=0.01),
        "gain_error": 0.02,
        "noise_deg": 0.05,
    },
    "timing (lag 50 ms, δ ±20 ms)": {
        "reference": ReferenceData(timing_s=0.02),
        "lag_s": 0.05,
        "noise_deg": 0.03,
    },
    "mixed bench": {
        "reference": ReferenceData(
            ref_uncertainty_deg=0.02, ref_k=2, scale_error=0.005, timing_s=0.01, resolution_deg=0.01
        ),
        "gain_error": 0.01,
        "lag_s": 0.02,
        "noise_deg": 0.05,
    },
    "Welch, mixed bench": {
        "reference": ReferenceData(
            ref_uncertainty_deg=0.02, ref_k=2, scale_error=0.005, timing_s=0.01, resolution_deg=0.01
        ),
        "gain_error": 0.01,
        "lag_s": 0.02,
        "noise_deg": 0.05,
        "method": "welch",
    },
    "limit: noisy reference (u_ref 0.6·σ_n)": {
        "reference": ReferenceData(ref_uncertainty_deg=0.06, ref_k=2),
        "noise_deg": 0.05,
    },
    "limit: κ² only (error not following motion)": {
        "reference": ReferenceData(scale_error=0.01),
        "noise_deg": 0.05,
    },
}


def main(runs: int = 400) -> None:
    head = f"{'case':<46} {'σ':>7} {'MC hw':>8} {'U':>8} {'U/hw':>6} {'k':>5} {'cov':>5}"
    print(head + f" {'time, s':>7}")
    for name, kw in CASES.items():
        t0 = time.perf_counter()
        mc = monte_carlo_sigma(
            fs=5.0, duration_s=300.0, motion_sigma_deg=5.0, runs=runs, seed=2, **kw
        )
        U = float(np.median(mc.budgets_U))
        print(
            f"{name:<46} {mc.process_sigma:7.4f} {mc.half_width:8.5f} {U:8.5f} "
            f"{U / mc.half_width:6.3f} {float(np.median(mc.budgets_k)):5.2f} {mc.covered:5.3f} "
            f"{time.perf_counter() - t0:5.1f}"
        )


if __name__ == "__main__":
    # `--quick` (the CI smoke run): 40 runs a case, no figure to trust, only that it runs.
    args = sys.argv[1:]
    main(40 if "--quick" in args else int(args[0]) if args else 400)
