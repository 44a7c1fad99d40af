"""Intervals that held only where the error was simple (issue 18, items 2, 3, 4 and 8).

Each test is a coarse fixed-seed check against a truth that is not the code's own (a process
whose variance, correlation function or band variance is closed-form, or a Monte Carlo of
the measurement); the full tables are ``benchmarks/bench_coverage.py``,
``benchmarks/bench_decision.py`` (``--coverage``, and ``μcov``) and
``benchmarks/bench_bands.py``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

from analysis.spectral import evaluate

FS = 10.0


def _resonance(f0, zeta, sigma):
    """AR(2) ``(a1, a2, σ_e)`` of process variance σ² exactly (Box & Jenkins)."""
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


def _motion(n, rng):
    t = np.arange(n) / FS
    return 4.0 * np.sin(2 * np.pi * 0.08 * t + rng.uniform(0, 6.3))


def _ar1(n, rng, tau_s, sd):
    phi = math.exp(-1 / (FS * tau_s))
    w = sd * math.sqrt(1 - phi**2) * rng.standard_normal(n)
    w[0] = sd * rng.standard_normal()  # stationary start
    return signal.lfilter([1.0], [1.0, -phi], w), phi


# ---------------------------------------------------------------- ν of white noise + a resonance


def test_white_noise_on_a_resonance_does_not_close_the_window_of_nu_early():
    # A reference's white reading noise (0.04°) on a device's roll-like resonance (0.03°,
    # ζ = 0.05): ρ(k) = a·ρ_c(k) with a = 0.36, and Sokal's window M ≥ 5τ closed at a few
    # tens of lags, long before ρ_c² decayed. ν was 730 where Bartlett's formula on the
    # analytic correlation function gives 146, and the 95 % interval covered 64 % (now ν's
    # median is within 2 % of 146 and 300-record runs cover 91–93 %: the interval is then
    # narrower on records whose resonance happens to be small, the plug-in ν's own limit).
    n = 3000
    a1, a2, se = _resonance(0.1, 0.05, 0.03)
    r = _ar2_acf(a1, a2, 0.03**2, n - 1)
    r[0] += 0.04**2
    k = np.arange(1, n)
    nu_true = n / (1.0 + 2.0 * np.sum((1 - k / n) * (r[1:] / r[0]) ** 2))
    s_true = math.sqrt(r[0])
    rng = np.random.default_rng(1803)
    burn = 2000
    hits, nus = 0, []
    records = 150
    for _ in range(records):
        x = _motion(n, rng)
        e = signal.lfilter([1.0], [1.0, -a1, -a2], se * rng.standard_normal(n + burn))[burn:]
        e = e + 0.04 * rng.standard_normal(n)
        ev = evaluate(x, x + e, FS)
        lo, hi = ev.sigma_ci95
        hits += lo <= s_true <= hi
        nus.append(ev.dof_sigma)
    assert 0.75 < np.median(nus) / nu_true < 1.3, (np.median(nus), nu_true)
    assert hits / records >= 0.85, hits / records


# ---------------------------------------------------------------- the mean's long-run variance


def test_a_drift_of_a_tenth_of_the_variance_widens_the_mean_interval_to_its_true_size():
    # White noise (1°²) plus an AR(1) drift of 5 s holding 0.1°²: ν's window (Σρ²) sees the
    # drift as 0.01 and closed at ~10 lags, the Parzen sum to 2M then held almost none of
    # the drift's long-run variance (τ₁ = 1 + 2·0.1·50 = 11 × the white one): u was 0.41 of
    # the true σ(ē) and the interval covered 62 %.
    n = 3000
    rng = np.random.default_rng(1802)
    hits, ratio = 0, []
    records = 150
    phi = math.exp(-1 / (FS * 5.0))
    k = np.arange(1, n)
    var_mean = (1.1 + 2.0 * np.sum((1 - k / n) * 0.1 * phi**k)) / n  # Var(ē), analytic
    for _ in range(records):
        x = _motion(n, rng)
        drift, _ = _ar1(n, rng, 5.0, math.sqrt(0.1))
        ev = evaluate(x, x + rng.standard_normal(n) + drift, FS)
        lo, hi = ev.mean_ci95
        hits += lo <= 0.0 <= hi
        ratio.append(ev.mean_u / math.sqrt(var_mean))
    assert np.median(ratio) > 0.8, np.median(ratio)
    assert hits / records >= 0.88, hits / records
