"""Band shares on short records and the ``interval_unreliable`` trigger (issue 18, items 8, 9).

The truth is the simulated process: band variances are integrals of the analytic spectral
density of the AR processes (``G(f) = (2σ_e²/fs)/|1 − Σ a_k e^{−jkω}|²``) plus the exact
variance of deterministic lines, over the edges the code chose. The full figures (400
records per case, 5 and 15 min, both estimators) are ``benchmarks/bench_bands.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from analysis.spectral import evaluate

FS = 10.0
_GRID = np.linspace(0.0, FS / 2, 200_001)


def _ar2(f0, zeta, sigma):
    w0 = 2 * math.pi * f0
    r = math.exp(-zeta * w0 / FS)
    th = w0 * math.sqrt(1 - zeta**2) / FS
    a1, a2 = 2 * r * math.cos(th), -(r**2)
    unit = (1 - a2) / ((1 + a2) * ((1 - a2) ** 2 - a1**2))
    return a1, a2, sigma / math.sqrt(unit)


def _ar2_draw(p, n, rng):
    a1, a2, se = p
    burn = 4000
    return signal.lfilter([1.0], [1.0, -a1, -a2], se * rng.standard_normal(n + burn))[burn:]


def _ar2_density(p, f):
    a1, a2, se = p
    z = np.exp(-2j * np.pi * f / FS)
    return 2 * se**2 / FS / np.abs(1 - a1 * z - a2 * z**2) ** 2


def _ar1(tau_s, sigma):
    phi = math.exp(-1 / (FS * tau_s))
    return phi, sigma * math.sqrt(1 - phi**2), sigma


def _ar1_draw(p, n, rng):
    phi, sw, sigma = p
    w = sw * rng.standard_normal(n)
    w[0] = sigma * rng.standard_normal()
    return signal.lfilter([1.0], [1.0, -phi], w)


def _ar1_density(p, f):
    phi, sw, _ = p
    return 2 * sw**2 / FS / np.abs(1 - phi * np.exp(-2j * np.pi * f / FS)) ** 2


def _cum(g):
    return np.concatenate(([0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) * np.diff(_GRID))))


def _motion(n, rng):
    """Bench roll: 8 random-phase sines in 0.06–0.2 Hz."""
    t = np.arange(n) / FS
    return sum(
        1.5 * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))
        for f in np.linspace(0.06, 0.2, 8)
    )


@pytest.mark.parametrize("method", ["blackman-tukey", "welch"])
def test_a_roll_frequency_error_on_a_5_minute_record_is_not_drift(method):
    # A resonant error at the 0.125 Hz roll frequency (ζ = 0.05). Before issue 18 the BT
    # floor (2 resolution bandwidths = 0.124 Hz) put 67 % of it in "drift".
    p = _ar2(0.125, 0.05, 0.3)
    cum = _cum(_ar2_density(p, _GRID))
    rng = np.random.default_rng(1801)
    read, truth = [], []
    for _ in range(30):
        x = _motion(3000, rng)
        ev = evaluate(x, x + _ar2_draw(p, 3000, rng), FS, method=method)
        assert ev.motion_band[0] <= 0.06  # never above the motion's lowest line
        read.append(ev.bands["drift"].fraction)
        truth.append(np.interp(ev.motion_band[0], _GRID, cum) / 0.09)
    assert np.mean(read) <= 0.05
    assert 100 * np.mean(read) == pytest.approx(100 * np.mean(truth), abs=1.0)


@pytest.mark.parametrize("method", ["blackman-tukey", "welch"])
def test_a_drifting_compass_drift_share_is_within_2_points_on_5_minute_records(method):
    # A heading across north: a 0.2 s lag on yaw lines of 8° at 0.08 Hz and 4° at 0.15 Hz
    # (error lines of amplitude 2A·sin(πfd), exact variance), an AR(1) drift of 20 s (σ 0.27°)
    # and white noise: the drift is 10.7 % of the variance.
    yaw = ((0.08, 8.0), (0.15, 4.0))
    line_var = sum(2 * a**2 * math.sin(math.pi * f * 0.2) ** 2 for f, a in yaw)
    dp = _ar1(20.0, 0.27)
    sn = 0.05
    cum = _cum(_ar1_density(dp, _GRID) + 2 * sn**2 / FS)
    total = line_var + 0.27**2 + sn**2
    rng = np.random.default_rng(1802)
    t = np.arange(3000) / FS
    read, truth = [], []
    for _ in range(40):
        ph = rng.uniform(0, 2 * np.pi, 2)

        def heading(tt, ph=ph):
            waves = (a * np.sin(2 * np.pi * f * tt + q) for (f, a), q in zip(yaw, ph, strict=True))
            return 355.0 + sum(waves)

        x = np.mod(heading(t), 360.0)
        e = _ar1_draw(dp, 3000, rng) + sn * rng.standard_normal(3000)
        y = np.mod(heading(t - 0.2) + e, 360.0)
        ev = evaluate(x, y, FS, method=method, heading=True)
        f1 = ev.motion_band[0]
        assert f1 < 0.08
        read.append(ev.bands["drift"].fraction)
        truth.append(np.interp(f1, _GRID, cum) / total)
    assert 0.08 < np.mean(truth) < 0.12
    assert 100 * np.mean(read) == pytest.approx(100 * np.mean(truth), abs=2.0)


def test_band_intervals_cover_the_true_band_variance_on_5_minute_records():
    # Narrow-band error + a 15 s AR(1) drift (26 % of the variance), Blackman–Tukey and
    # Welch: each band holding ≥ 5 % of the true variance is covered by its ci95 in ≥ 93 %
    # of records; coarse check over 2 × 80 records: ≥ 88 % (the binomial 99 % band of 95 %).
    p = _ar2(0.1, 0.05, 0.25)
    dp = _ar1(15.0, 0.15)
    cum = _cum(_ar2_density(p, _GRID) + _ar1_density(dp, _GRID))
    total = 0.25**2 + 0.15**2
    rng = np.random.default_rng(1803)
    hits = {"drift": [0, 0], "motion": [0, 0], "noise": [0, 0]}
    for method in ("blackman-tukey", "welch"):
        for _ in range(80):
            x = _motion(3000, rng)
            e = _ar2_draw(p, 3000, rng) + _ar1_draw(dp, 3000, rng)
            ev = evaluate(x, x + e, FS, method=method)
            for k, b in ev.bands.items():
                v = np.interp(b.f2, _GRID, cum) - np.interp(b.f1, _GRID, cum)
                if v / total >= 0.05:
                    hits[k][0] += b.ci95[0] <= math.sqrt(v) <= b.ci95[1]
                    hits[k][1] += 1
    assert hits["drift"][1] == 160 and hits["motion"][1] == 160
    for k in ("drift", "motion"):
        assert hits[k][0] / hits[k][1] >= 0.88, (k, hits[k])


def test_interval_unreliable_fires_rarely_on_records_that_cover_and_more_on_those_that_miss():
    # Narrow-band error + a 120 s AR(1) drift on 5-minute records (BT). Before issue 18 the
    # finding fired on ~74 % of the records whose interval covers the process σ. The target
    # (≥ 80 % of misses at ≤ 10 % of covers) is not reachable with the record's statistics
    # (benchmarks/bench_bands.py); the rule keeps the covers ≤ 10 % and fires on misses
    # several times as often.
    p = _ar2(0.1, 0.05, 0.25)
    dp = _ar1(120.0, 0.15)
    s_true = math.sqrt(0.25**2 + 0.15**2)
    rng = np.random.default_rng(1804)
    fired = {True: [0, 0], False: [0, 0]}
    for _ in range(200):
        x = _motion(3000, rng)
        ev = evaluate(x, x + _ar2_draw(p, 3000, rng) + _ar1_draw(dp, 3000, rng), FS)
        covers = ev.sigma_ci95[0] <= s_true <= ev.sigma_ci95[1]
        fired[covers][0] += any(d["code"] == "interval_unreliable" for d in ev.finding_details)
        fired[covers][1] += 1
    assert fired[False][1] >= 8
    p_cover = fired[True][0] / fired[True][1]
    p_miss = fired[False][0] / fired[False][1]
    assert p_cover <= 0.10
    assert p_miss >= 3 * p_cover and p_miss >= 0.3
