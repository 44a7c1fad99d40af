"""σ's 95 % interval covers the *process* σ of Gaussian errors (issue 8, item 1).

The full table over narrow-band, broad-band and drifting errors, 5- and 15-minute records and
both estimators is ``benchmarks/bench_coverage.py``; these tests check it coarsely with fixed
seeds: the coverage of 200 independent records must lie in the binomial 99 % band around
95 % (``95 ± 2.576·√(0.95·0.05/200)`` = 91.0–99.0 %).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal, stats

from analysis.spectral import evaluate

FS = 10.0
RECORDS = 200
_BAND99 = 2.576 * math.sqrt(0.95 * 0.05 / RECORDS)


def _resonance(f0, zeta, sigma):
    """AR(2) with poles r·e^{±jθ}: (a1, a2, σ_e) giving the process variance σ² exactly.

    ``Var = (1 − a2)·σ_e² / ((1 + a2)·((1 − a2)² − a1²))`` (Box & Jenkins, AR(2) variance).
    """
    w0 = 2 * math.pi * f0
    r = math.exp(-zeta * w0 / FS)
    th = w0 * math.sqrt(1 - zeta**2) / FS
    a1, a2 = 2 * r * math.cos(th), -(r**2)
    unit = (1 - a2) / ((1 + a2) * ((1 - a2) ** 2 - a1**2))
    return a1, a2, sigma / math.sqrt(unit)


def _ar2_acf(a1, a2, var, m):
    rho = np.empty(m + 1)
    rho[0], rho[1] = 1.0, a1 / (1 - a2)
    for k in range(2, m + 1):
        rho[k] = a1 * rho[k - 1] + a2 * rho[k - 2]
    return var * rho


def _records(n, seed, sigma=0.3, f0=0.1, zeta=0.05, drift=None):
    a1, a2, se = _resonance(f0, zeta, sigma)
    burn = int(20 / (zeta * 2 * math.pi * f0) * FS)
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FS
    for _ in range(RECORDS):
        x = 4.0 * np.sin(2 * np.pi * 0.08 * t + rng.uniform(0, 6.3))
        e = signal.lfilter([1.0], [1.0, -a1, -a2], se * rng.standard_normal(n + burn))[burn:]
        if drift is not None:
            tau, sd = drift
            phi = math.exp(-1 / (FS * tau))
            w = sd * math.sqrt(1 - phi**2) * rng.standard_normal(n)
            w[0] = sd * rng.standard_normal()  # stationary start
            e = e + signal.lfilter([1.0], [1.0, -phi], w)
        yield x, x + e


def _coverage(n, seed, s_true, method="blackman-tukey", **kw):
    hits, widths, nus = 0, [], []
    for x, y in _records(n, seed, **kw):
        ev = evaluate(x, y, FS, method=method)
        lo, hi = ev.sigma_ci95
        hits += lo <= s_true <= hi
        widths.append((hi - lo) / s_true)
        nus.append(ev.dof_sigma)
    return hits / RECORDS, float(np.median(widths)), float(np.median(nus))


def _chi2_width(nu):
    return math.sqrt(nu / stats.chi2.ppf(0.025, nu)) - math.sqrt(nu / stats.chi2.ppf(0.975, nu))


@pytest.mark.parametrize("method", ["blackman-tukey", "welch"])
def test_the_interval_covers_a_narrow_band_error_on_5_minute_records(method):
    # Truth: a roll-like resonance (f0 = 0.1 Hz, ζ = 0.05) of process σ = 0.3° exactly (AR(2)
    # variance); before issue 8 this covered 78 %, ν claimed 50 where Bartlett's formula
    # on the analytic correlation gives 19.7.
    n = 3000
    cover, width, nu = _coverage(n, 8001, 0.3, method=method)
    assert abs(cover - 0.95) <= _BAND99, cover
    a1, a2, _ = _resonance(0.1, 0.05, 0.3)
    r = _ar2_acf(a1, a2, 0.09, n - 1)
    nu_true = n * r[0] ** 2 / (r[0] ** 2 + 2 * np.sum((1 - np.arange(1, n) / n) * r[1:] ** 2))
    if method == "blackman-tukey":
        # ν's median within 25 % of Bartlett's truth, the interval not much wider than the
        # χ² interval with the true ν
        assert nu == pytest.approx(nu_true, rel=0.25)
        assert width <= 1.15 * _chi2_width(nu_true)


def test_the_interval_covers_a_resonance_with_a_resolved_drift_on_15_minute_records():
    # Truth: resonance σ 0.25° plus an AR(1) drift of 15 s correlation and σ 0.15°, process
    # σ² = 0.25² + 0.15² exactly; before issue 8 this covered 93 % (5 min: 82 %).
    cover, _, _ = _coverage(9000, 8002, math.hypot(0.25, 0.15), sigma=0.25, drift=(15.0, 0.15))
    assert abs(cover - 0.95) <= _BAND99, cover


def test_the_interval_of_white_noise_is_as_narrow_as_a_sample_variance_allows():
    # Truth: white Gaussian noise, Var(s²) = 2σ⁴/N: ν = N (Bartlett with ρ(k) = 0, k ≠ 0).
    rng = np.random.default_rng(8003)
    n = 6000
    nus = []
    for _ in range(20):
        x = rng.standard_normal(n)
        nus.append(evaluate(x, x + 0.2 * rng.standard_normal(n), FS).dof_sigma)
    assert float(np.median(nus)) == pytest.approx(n, rel=0.05)


def test_a_resonance_alone_never_makes_the_interval_unreliable():
    # interval_unreliable is for a drift slower than the record (its calibration on 120 s and
    # 15 s drifts, issue 18, is tests/analysis/test_bands.py); a resonance alone never has it.
    clean = sum(
        any(d["code"] == "interval_unreliable" for d in evaluate(x, y, FS).finding_details)
        for x, y in _records(3000, 8005)
    )
    assert clean <= 0.02 * RECORDS
