"""A non-Gaussian error (spikes, heavy tails, clipping) is found and its σ interval still covers.

Truth: the process σ of the simulated error (known by construction, not the code's estimate)
and, for ν, the analytic white-noise result ν = N/(1 + κ/2) for an excess kurtosis κ
(Var(ε²) = (2 + κ)σ⁴ for independent samples).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from analysis.nongauss import dof_fourth_moment, non_gaussian
from analysis.spectral import evaluate

FS = 10.0
N = 6000  # 10 min at 10 Hz
RUNS = 120


def _motion(rng, n=N):
    t = np.arange(n) / FS
    return 5 * np.sin(2 * np.pi * 0.1 * t + rng.uniform(0, 6)) + 3 * np.sin(
        2 * np.pi * 0.07 * t + rng.uniform(0, 6)
    )


def _spiky(rng, n=N, p=0.002, amp=10.0):
    """Unit white noise plus spikes of ±amp at rate p; the process σ² = 1 + p·amp²."""
    e = rng.standard_normal(n)
    e += (rng.random(n) < p) * amp * rng.choice([-1.0, 1.0], n)
    return e, np.sqrt(1.0 + p * amp**2)


def _laplace(rng, n=N):
    return rng.laplace(size=n) / np.sqrt(2.0), 1.0


_B, _A = signal.butter(2, 0.05)
_H = signal.lfilter(_B, _A, np.r_[1.0, np.zeros(5000)])


def _narrow_spiky(rng, n=N, p=0.002, amp=10.0):
    """Low-pass (correlated) Gaussian error plus white spikes: both terms' variances add."""
    g = signal.lfilter(_B, _A, rng.standard_normal(n + 500))[500:]
    s = np.sqrt(np.sum(_H * _H))
    e = g + (rng.random(n) < p) * amp * s * rng.choice([-1.0, 1.0], n)
    return e, s * np.sqrt(1.0 + p * amp**2)


def _gauss(rng, n=N):
    g = signal.lfilter(_B, _A, rng.standard_normal(n + 500))[500:]
    return g, np.sqrt(np.sum(_H * _H))


def _campaign(make, seed):
    rng = np.random.default_rng(seed)
    covered = flagged = 0
    for _ in range(RUNS):
        e, sigma = make(rng)
        x = _motion(rng)
        ev = evaluate(x, x + 0.1 * e, FS)
        lo, hi = ev.sigma_ci95
        covered += lo <= 0.1 * sigma <= hi
        flagged += any(d["code"] == "non_gaussian" for d in ev.finding_details)
    return covered / RUNS, flagged / RUNS


# Bartlett's Gaussian ν covered 49 % (spikes), 80 % (Laplace), 88 % (correlated + spikes) here.
# 120 runs: a true 95 % gives ≥ 0.89 with probability > 99.5 % (binomial).
@pytest.mark.parametrize(
    ("make", "seed"),
    [(_spiky, 1), (_laplace, 2), (_narrow_spiky, 3)],
    ids=lambda v: getattr(v, "__name__", str(v)).lstrip("_"),
)
def test_the_interval_of_a_non_gaussian_error_covers_its_process_sigma(make, seed):
    coverage, flagged = _campaign(make, seed)
    assert flagged >= 0.95
    assert 0.89 <= coverage <= 0.995


def test_a_gaussian_error_is_not_called_non_gaussian_and_keeps_bartlett_s_nu():
    coverage, flagged = _campaign(_gauss, 4)
    assert flagged <= 0.03
    assert 0.89 <= coverage <= 0.995


@pytest.mark.parametrize(("kurtosis", "draw"), [(3.0, "laplace"), (0.0, "normal")])
def test_fourth_moment_nu_of_white_noise_is_n_over_one_plus_half_the_kurtosis(kurtosis, draw):
    rng = np.random.default_rng(7)
    n = 40_000
    e = getattr(rng, draw)(size=n)
    e = e - e.mean()
    nu = dof_fourth_moment(e)
    assert nu == pytest.approx(n / (1.0 + kurtosis / 2.0), rel=0.12)


def test_spikes_are_found_with_their_times():
    rng = np.random.default_rng(8)
    e = rng.standard_normal(N)
    at = [1000, 2500, 4000, 5500]
    e[at] += 12.0
    y = _motion(rng)
    found = non_gaussian(e - e.mean(), y, FS, dof=N)
    assert found is not None and "spikes" in found.reasons
    assert found.n_spikes == 4
    assert found.spike_times_s[:4] == pytest.approx([k / FS for k in at])


def test_a_device_held_at_its_range_is_clipping():
    rng = np.random.default_rng(9)
    x = 12.0 * np.sin(2 * np.pi * 0.1 * np.arange(N) / FS)
    y = np.clip(x + 0.05 * rng.standard_normal(N), -10.0, 10.0)
    ev = evaluate(x, y, FS)
    d = next(d for d in ev.finding_details if d["code"] == "non_gaussian")
    assert "clipping" in d["reasons"] and d["n_clipped"] > 100
    assert d["dof_used"] <= d["dof_gaussian"]


def test_the_finding_is_json_clean():
    import json

    rng = np.random.default_rng(10)
    e, _ = _spiky(rng)
    x = _motion(rng)
    d = evaluate(x, x + 0.1 * e, FS).to_dict()
    json.dumps(d, allow_nan=False)
    assert "non_gaussian" in [f["code"] for f in d["finding_details"]]


def test_light_tails_are_not_reported():
    # a uniform (quantisation-like) error: excess kurtosis −1.2, Bartlett's ν is conservative
    rng = np.random.default_rng(11)
    x = _motion(rng)
    ev = evaluate(x, x + 0.01 * rng.uniform(-1, 1, N), FS)
    assert not any(d["code"] == "non_gaussian" for d in ev.finding_details)
