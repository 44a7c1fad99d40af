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


# ---------------------------------------------------------------- one measurand: quantisation

_LINES = np.linspace(0.06, 0.2, 8)  # multiples of 0.02 Hz: the roll repeats every 50 s


def _roll(n, rng, jitter=0.0):
    t = np.arange(n) / FS
    f = _LINES + rng.uniform(-jitter, jitter, _LINES.size)
    ph = rng.uniform(0, 2 * np.pi, _LINES.size)
    return 1.5 * np.sin(2 * np.pi * np.outer(t, f) + ph).sum(axis=1)


def test_the_period_of_a_repeating_program_is_found_and_an_aperiodic_one_has_none():
    from analysis.nongauss import motion_period

    rng = np.random.default_rng(1804)
    x = _roll(9000, rng)
    assert motion_period(x - x.mean()) == 500  # 50 s at 10 Hz
    x = _roll(9000, rng, jitter=0.01)
    assert motion_period(x - x.mean()) is None
    walk = np.cumsum(rng.standard_normal(9000))
    assert motion_period(walk - walk.mean()) is None


def test_a_quantised_device_on_a_repeating_program_counts_one_period_of_its_error():
    # Readings rounded to q = 0.1° with white noise 0.01° on a 50 s program, 15-minute
    # records: the error as read is a function of θ mod q and repeats with the motion, so
    # σ̂² varied as ν ≈ 1 100 does while Bartlett's ν said 3 000–9 000, and the budget's
    # interval covered 52 % of the truth √(σ_n² + q²/12) (exact over the program's phases).
    from analysis.uncertainty import ReferenceData, uncertainty_budget

    n, q, noise = 9000, 0.1, 0.01
    truth = math.sqrt(noise**2 + q * q / 12.0)
    rng = np.random.default_rng(1805)
    records, hits, flagged = 120, 0, 0
    for _ in range(records):
        theta = _roll(n, rng)
        y = q * np.round((theta + noise * rng.standard_normal(n)) / q)
        ev = evaluate(theta, y, FS)
        b = uncertainty_budget(ev, reference=ReferenceData(resolution_deg=q))
        hits += b.interval[0] <= truth <= b.interval[1]
        flagged += any(d["code"] == "motion_repeats" for d in ev.finding_details)
    assert flagged == records
    assert hits / records >= 0.88, hits / records


def test_a_quantised_device_on_an_aperiodic_program_takes_nu_from_the_fourth_moment():
    # The same device on a motion that does not repeat: its error is nearly white with the
    # light tails of a uniform quantisation error, so ν = 2N·R(0)²/Var(ε²) with
    # Var(ε²) = E ε⁴ − R(0)², E ε⁴ = 3σ_n⁴ + 6σ_n²q²/12 + q⁴/80 (4 100 at 5 min) where
    # Bartlett's formula said N = 3 000 (intervals covering 98–99 %).
    n, q, noise = 3000, 0.1, 0.02
    r0 = noise**2 + q * q / 12.0
    e4 = 3 * noise**4 + 6 * noise**2 * q * q / 12.0 + q**4 / 80.0
    nu_true = 2.0 * n * r0 * r0 / (e4 - r0 * r0)
    rng = np.random.default_rng(1806)
    nus = []
    for _ in range(20):
        theta = _roll(n, rng, jitter=0.01)
        y = q * np.round((theta + noise * rng.standard_normal(n)) / q)
        ev = evaluate(theta, y, FS)
        assert "motion_repeats" not in {d["code"] for d in ev.finding_details}
        nus.append(ev.dof_sigma)
    assert 0.85 < np.median(nus) / nu_true < 1.15, (np.median(nus), nu_true)


def test_a_gaussian_error_on_a_repeating_program_rarely_reads_as_repeating():
    # White noise does not follow the motion: the repeat lags hold nothing but noise, and
    # the finding (3 standard errors) must stay rare.
    rng = np.random.default_rng(1807)
    records, flagged = 150, 0
    for _ in range(records):
        theta = _roll(3000, rng)
        ev = evaluate(theta, theta + 0.1 * rng.standard_normal(3000), FS)
        flagged += any(d["code"] == "motion_repeats" for d in ev.finding_details)
    assert flagged <= 3, flagged


# ---------------------------------------------------------------- bands on short records


def test_a_drift_the_record_does_not_resolve_gets_a_one_cell_drift_band_interval():
    # A 120 s AR(1) drift (0.15°) on a roll-like resonance (0.25°), 5-minute records: the
    # drift band's variance varied over records as ν ≈ 5 does, its ν from the centred
    # record's correlation said 8–9, and the interval held the process's band σ in 69 %.
    # Where the record shows the drift unresolved (≥ 5 % of the variance at periods over
    # T/2) the band now counts one Fourier cell (ν = 2) and says so. Truth: the analytic
    # density of the two AR processes integrated over the band the record chose.
    n = 3000
    a1, a2, se = _resonance(0.1, 0.05, 0.25)
    phi = math.exp(-1 / (FS * 120.0))
    sw = 0.15 * math.sqrt(1 - phi**2)
    grid = np.linspace(0.0, FS / 2, 200_001)
    z = np.exp(-2j * np.pi * grid / FS)
    dens = 2 * se**2 / FS / np.abs(1 - a1 * z - a2 * z**2) ** 2
    dens += 2 * sw**2 / FS / np.abs(1 - phi * z) ** 2
    cum = np.concatenate(([0.0], np.cumsum(0.5 * (dens[1:] + dens[:-1]) * np.diff(grid))))
    rng = np.random.default_rng(1808)
    burn = 7000
    flagged = hits = 0
    for _ in range(80):
        x = _motion(n, rng)
        e = signal.lfilter([1.0], [1.0, -a1, -a2], se * rng.standard_normal(n + burn))[burn:]
        drift, _ = _ar1(n, rng, 120.0, 0.15)
        ev = evaluate(x, x + e + drift, FS)
        codes = {d["code"] for d in ev.finding_details}
        if "drift_band_unresolved" not in codes:
            continue
        b = ev.bands["drift"]
        assert b.dof == 2.0
        flagged += 1
        s_true = math.sqrt(float(np.interp(b.f2, grid, cum)))
        hits += b.ci95[0] <= s_true <= b.ci95[1]
    assert flagged >= 40, flagged
    assert hits / flagged >= 0.93, (hits, flagged)
