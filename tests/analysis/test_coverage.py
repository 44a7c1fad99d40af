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


def _ar1_records(n, seed, tau_s, sd, white, records=RECORDS):
    """AR(1) of correlation time `tau_s` and σ `sd` (stationary start) plus white noise of σ
    `white`; process variance ``sd² + white²`` exactly."""
    rng = np.random.default_rng(seed)
    phi = math.exp(-1 / (FS * tau_s))
    t = np.arange(n) / FS
    for _ in range(records):
        x = 4.0 * np.sin(2 * np.pi * 0.08 * t + rng.uniform(0, 6.3))
        w = sd * math.sqrt(1 - phi**2) * rng.standard_normal(n)
        w[0] = sd * rng.standard_normal()
        e = signal.lfilter([1.0], [1.0, -phi], w) + white * rng.standard_normal(n)
        yield x, x + e


def _passed_at(ev, limit):
    """Whether guarded acceptance (α = 2.5 %, no budget) passes `ev` against σ ≤ `limit`."""
    from analysis.conformity import decide_values

    d = decide_values(
        rule="guarded",
        k=1.0,
        sigma=ev.sigma,
        dof=ev.dof_sigma,
        sigma_ci=ev.sigma_ci95,
        sigma_limit=limit,
    )
    return d.verdict == "pass"


def test_welchs_segment_centring_loss_matches_the_covariance_of_a_centred_segment():
    # Truth by the covariance matrix of one segment, not the engine's cumulative sums:
    # E Σ a_n (ε_n − ē)² = Σ a_n (C − 2 C·1/L + 1ᵀC1/L²)_nn for a Hann² weight a.
    from analysis._engine import _DofEngine

    tau, sd, white, seg, n = 0.3, math.sqrt(0.8), math.sqrt(0.2), 150, 200_000
    phi = math.exp(-1 / (FS * tau))
    k = np.abs(np.subtract.outer(np.arange(seg), np.arange(seg)))
    cov = sd**2 * phi**k + white**2 * (k == 0)
    a = signal.get_window("hann", seg) ** 2  # scipy.signal.welch's periodic Hann
    a /= a.sum()
    one = np.full(seg, 1.0 / seg)
    centred = np.diag(cov) - 2 * cov @ one + one @ cov @ one
    truth = 1 - float(a @ centred) / cov[0, 0]
    rng = np.random.default_rng(1801)
    w = sd * math.sqrt(1 - phi**2) * rng.standard_normal(n)
    w[0] = sd * rng.standard_normal()
    e = signal.lfilter([1.0], [1.0, -phi], w) + white * rng.standard_normal(n)
    got = _DofEngine(e - e.mean()).segment_centring_loss(seg, 60)
    assert truth == pytest.approx(0.034, abs=0.004)  # a 15 s segment loses 3.4 %
    assert got == pytest.approx(truth, rel=0.1)
    # white noise: 1/L exactly
    got_white = _DofEngine(rng.standard_normal(n)).segment_centring_loss(seg, 20)
    assert got_white == pytest.approx(1 / seg, rel=0.1)


def test_welchs_interval_of_a_broad_band_error_gives_back_its_centring_loss():
    # A 2-minute broad-band record: Welch's σ̂² is ≈ 3.7 % low (each 15 s segment centred on
    # its own mean); before, the interval did not know and guarded acceptance passed 5.5–6.5 %
    # of devices exactly at the limit.
    s_true = 1.0
    hits = passed = 0
    ratios = []
    records = 400  # old code: 4.75, 5.0, 3.75 % on seeds 1802–1804; now 2.5, 1.25, 1.0 %
    for x, y in _ar1_records(1200, 1802, 0.3, math.sqrt(0.8), math.sqrt(0.2), records=records):
        ev = evaluate(x, y, FS, method="welch")
        lo, hi = ev.sigma_ci95
        hits += lo <= s_true <= hi
        ratios.append(ev.sigma**2)
        passed += _passed_at(ev, s_true)
    assert np.mean(ratios) < 0.98  # the bias is there
    assert abs(hits / records - 0.95) <= 2.576 * math.sqrt(0.95 * 0.05 / records), hits
    # at the limit: ≤ 2.5 % + 1 binomial SE
    assert passed / records <= 0.025 + math.sqrt(0.025 * 0.975 / records), passed


def test_the_interval_covers_a_drift_slower_than_a_5_minute_record():
    # A resonance with a 120 s AR(1) drift holding 30 % of the variance: the record's centring
    # removes 15 % of it; σ's upper end takes the mean's stated (widened) variance as the loss.
    # Before, the interval covered 92 % with every miss on the low side, and guarded
    # acceptance passed 6 % of the devices exactly at the limit.
    s_true = 0.3
    hits = passed = 0
    drift = (120.0, math.sqrt(0.3) * s_true)
    for x, y in _records(3000, 8004, sigma=math.sqrt(0.7) * s_true, drift=drift):
        ev = evaluate(x, y, FS)
        lo, hi = ev.sigma_ci95
        hits += lo <= s_true <= hi
        passed += _passed_at(ev, s_true)
    assert abs(hits / RECORDS - 0.95) <= _BAND99, hits
    assert passed / RECORDS <= 0.025 + 2 * math.sqrt(0.025 * 0.975 / RECORDS), passed
