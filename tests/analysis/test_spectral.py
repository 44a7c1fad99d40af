"""The spectral method (formulas 1 and 2) against analytic values and scipy.signal."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import signal

from analysis.errors import AnalysisError, RecordTooShortError
from analysis.spectral import (
    LAG_WINDOWS,
    band_variance,
    correlation_functions,
    decimate_minmax,
    evaluate,
    evaluate_pair,
    log_bin,
    motion_band_from_psd,
    psd_from_correlation,
)

FS = 10.0


def _poly(t, freqs, amps, seed=0):
    phases = np.random.default_rng(seed).uniform(0, 2 * np.pi, len(freqs))
    x = np.zeros_like(t)
    for f, a, p in zip(freqs, amps, phases, strict=True):
        x += a * np.sin(2 * np.pi * f * t + p)
    return x


def _second_order(fn_hz, zeta, fs):
    """Discrete 2nd-order low-pass (bilinear, prewarped at fn): b, a for lfilter/freqz."""
    wn = 2 * np.pi * fn_hz
    return signal.bilinear([wn**2], [1, 2 * zeta * wn, wn**2], fs)


def _ar1(n, a, sigma_w, rng):
    return signal.lfilter([1.0], [1.0, -a], sigma_w * rng.standard_normal(n))


# ------------------------------------------------------------------------- the core identity


def test_formula_2_equals_the_autocovariance_of_the_error():
    # Truth: scipy.signal.correlate (direct sums) of the centred signals, biased 1/N.
    rng = np.random.default_rng(1)
    n = 3000
    x = np.cumsum(rng.standard_normal(n))
    y = 0.9 * x + rng.standard_normal(n)
    c = correlation_functions(x, y, FS, max_lag_s=40.0)
    m = 400
    xc, yc = x - x.mean(), y - y.mean()
    ec = yc - xc
    mid = n - 1
    r_xy = signal.correlate(yc, xc, method="direct") / n  # Σ x[t]·y[t+k]
    r_ee = signal.correlate(ec, ec, method="direct") / n
    scale = np.var(x)
    assert c.r_x.size == m + 1
    np.testing.assert_allclose(c.r_xy, r_xy[mid : mid + m + 1], rtol=0, atol=1e-11 * scale)
    np.testing.assert_allclose(c.r_yx, r_xy[mid - m : mid + 1][::-1], rtol=0, atol=1e-11 * scale)
    np.testing.assert_allclose(c.r_e, r_ee[mid : mid + m + 1], rtol=0, atol=1e-11 * scale)
    np.testing.assert_allclose(c.lags[[0, -1]], [0.0, 40.0])


def test_heading_formula_2_on_unwrapped_angles_equals_the_wrapped_error():
    # Truth: np.std of wrap(y − x) computed directly; the record crosses north many times.
    rng = np.random.default_rng(2)
    n = 6000
    t = np.arange(n) / FS
    true = 358.0 + 20.0 * np.sin(2 * np.pi * 0.05 * t)
    err = 0.5 * rng.standard_normal(n)
    x = np.mod(true, 360.0)
    y = np.mod(true + err, 360.0)
    ev = evaluate(x, y, FS, heading=True)
    e = (y - x + 180.0) % 360.0 - 180.0
    assert ev.sigma == pytest.approx(np.std(e), rel=1e-9)
    assert ev.mean == pytest.approx(np.mean(e), abs=1e-12)
    np.testing.assert_allclose(ev.r_e[0], np.var(e), rtol=1e-9)
    assert any("unwrapped" in note for note in ev.notes)
    # Without heading mode the 360° jumps would be counted as error.
    assert evaluate(x, y, FS).sigma > 10.0


# ------------------------------------------------------------------------- analytic σ


@pytest.mark.parametrize("method", ["blackman-tukey", "welch"])
def test_linear_device_sigma_matches_the_analytic_value(method):
    # Truth: σ² = Σ A_i²/2·|H(f_i) − 1|² + s², H from scipy.signal.freqz of the same filter.
    rng = np.random.default_rng(3)
    warm, n = 2000, 9000
    t = np.arange(warm + n) / FS
    freqs = np.array([0.06, 0.09, 0.13, 0.18, 0.25, 0.33])
    amps = np.array([2.0, 4.0, 5.0, 3.0, 2.0, 1.0])
    x = _poly(t, freqs, amps)
    b, a = _second_order(0.8, 0.4, FS)
    s_noise = 0.05
    y = signal.lfilter(b, a, x) + s_noise * rng.standard_normal(t.size)
    x, y = x[warm:], y[warm:]  # filter transient gone
    _, h = signal.freqz(b, a, worN=freqs, fs=FS)
    var = np.sum(amps**2 / 2 * np.abs(h - 1) ** 2) + s_noise**2
    ev = evaluate(x, y, FS, method=method)
    assert ev.sigma == pytest.approx(math.sqrt(var), rel=0.02)
    assert ev.sigma_ci95[0] < math.sqrt(var) < ev.sigma_ci95[1]
    assert ev.rms == pytest.approx(math.hypot(ev.mean, ev.sigma), rel=1e-12)


def test_mean_error_is_reported_apart_from_sigma():
    # Truth: a constant offset b is the mean; σ is that of the noise; RMS = √(b² + σ²).
    rng = np.random.default_rng(4)
    x = _poly(np.arange(5000) / FS, [0.1, 0.2], [5.0, 2.0])
    y = x + 0.7 + 0.1 * rng.standard_normal(x.size)
    ev = evaluate(x, y, FS)
    assert ev.mean == pytest.approx(0.7, abs=0.01)
    assert ev.sigma == pytest.approx(0.1, rel=0.03)
    assert ev.rms == pytest.approx(math.hypot(0.7, 0.1), rel=0.01)
    assert any("mean (systematic) error" in s for s in ev.findings)


# ------------------------------------------------------------------------- Parseval, PSD shape


@pytest.mark.parametrize("window", sorted(LAG_WINDOWS))
def test_bt_area_equals_the_variance_exactly(window):
    # Truth: Parseval; the area of G over [0, fs/2] is R_ε(0) = np.var(ε) to rounding.
    rng = np.random.default_rng(5)
    x = rng.standard_normal(4000)
    y = x + _ar1(4000, 0.95, 0.2, rng)
    ev = evaluate(x, y, FS, window=window)
    assert ev.cumulative[-1] == pytest.approx(np.var(y - x), rel=1e-10)
    assert ev.sigma == pytest.approx(ev.sigma_time, rel=1e-10)


def test_welch_area_equals_the_variance_of_a_stationary_error():
    # Truth: np.var of a stationary broadband error (AR(1), a = 0.5); Welch's Hann window and
    # per-segment centring lose a little of the lowest frequencies only.
    rng = np.random.default_rng(6)
    x = rng.standard_normal(40000)
    y = x + _ar1(40000, 0.5, 0.3, rng)
    ev = evaluate(x, y, FS, method="welch")
    assert ev.cumulative[-1] == pytest.approx(np.var(y - x), rel=0.02)


def test_welch_formula_2_equals_welch_of_the_error():
    # Truth: scipy.signal.welch of ε itself with the same segments (formula 2 is linear).
    rng = np.random.default_rng(7)
    x = np.cumsum(rng.standard_normal(8192)) * 0.1
    y = x + _ar1(8192, 0.8, 0.1, rng)
    ev = evaluate(x, y, FS, method="welch", nperseg=1024)
    f, p = signal.welch(y - x, fs=FS, window="hann", nperseg=1024, noverlap=512)
    p[[0, -1]] *= 2  # our ordinates are densities at DC and Nyquist too
    np.testing.assert_allclose(ev.f, f)
    np.testing.assert_allclose(ev.psd, p, rtol=1e-7, atol=1e-12 * p.max())


def test_bt_psd_of_an_ar1_correlation_matches_the_analytic_psd():
    # Truth: AR(1) e_t = a·e_{t−1} + w_t has R(k) = σ_w²·a^k/(1 − a²) and
    # G(f) = 2·Δt·σ_w²/|1 − a·e^{−jωΔt}|² (one-sided, deg²/Hz).
    a, s2 = 0.6, 0.04
    m = 2000
    r = s2 * a ** np.arange(m + 1) / (1 - a**2)
    f, G = psd_from_correlation(r, FS)
    w = 2 * np.pi * f / FS
    g_true = 2 / FS * s2 / np.abs(1 - a * np.exp(-1j * w)) ** 2
    np.testing.assert_allclose(G, g_true, rtol=0.005)


@pytest.mark.parametrize("method", ["blackman-tukey", "welch"])
def test_a_sine_of_known_amplitude_puts_a_squared_over_two_in_its_peak(method):
    # Truth: a sine of amplitude A has variance A²/2, all of it at f0.
    n = 12000
    t = np.arange(n) / FS
    amp, f0 = 0.8, 0.2
    rng = np.random.default_rng(8)
    x = _poly(t, [0.05, 0.1], [3.0, 3.0])
    y = x + amp * np.sin(2 * np.pi * f0 * t + 0.3) + 1e-3 * rng.standard_normal(n)
    ev = evaluate(x, y, FS, method=method)
    b = ev.resolution_hz
    peak = band_variance(ev.f, ev.psd, f0 - 3 * b, f0 + 3 * b)
    assert peak == pytest.approx(amp**2 / 2, rel=0.01)
    assert ev.f[np.argmax(ev.psd)] == pytest.approx(f0, abs=b / 2)


def test_band_areas_recover_injected_drift_and_white_noise():
    # Truth: drift = a 0.004 Hz sine of amplitude 0.6° (variance 0.18 deg²); white noise of
    # variance s² spreads evenly over [0, fs/2], so the noise band holds s²·(1 − 2·f2/fs);
    # the motion band holds a 0.5° sine at 0.15 Hz (0.125 deg²) plus its share of noise.
    n = 36000
    t = np.arange(n) / FS
    rng = np.random.default_rng(9)
    x = _poly(t, [0.08, 0.12, 0.16, 0.2, 0.25], [3, 4, 4, 3, 2])
    s2 = 0.02
    drift = 0.6 * np.sin(2 * np.pi * 0.004 * t)
    y = x + drift + 0.5 * np.sin(2 * np.pi * 0.15 * t) + math.sqrt(s2) * rng.standard_normal(n)
    f1, f2 = 0.05, 0.35
    ev = evaluate(x, y, FS, motion_band=(f1, f2))
    drift_true = 0.18 + s2 * 2 * f1 / FS
    motion_true = 0.125 + s2 * 2 * (f2 - f1) / FS
    noise_true = s2 * (1 - 2 * f2 / FS)
    assert ev.bands["drift"].variance == pytest.approx(drift_true, rel=0.05)
    assert ev.bands["motion"].variance == pytest.approx(motion_true, rel=0.05)
    assert ev.bands["noise"].variance == pytest.approx(noise_true, rel=0.05)
    total = sum(b.variance for b in ev.bands.values())
    assert total == pytest.approx(ev.sigma**2, rel=1e-12)
    assert any(s.startswith("Low-frequency drift holds 55 %") for s in ev.findings)


def test_band_sigma_is_the_area_over_the_users_band():
    # Truth: two sines in the error, only the one inside [0.1, 0.3] Hz counts: σ = A/√2.
    n = 12000
    t = np.arange(n) / FS
    x = _poly(t, [0.1, 0.2], [3.0, 3.0])
    y = x + 0.4 * np.sin(2 * np.pi * 0.2 * t) + 0.3 * np.sin(2 * np.pi * 1.5 * t)
    ev = evaluate(x, y, FS, band=(0.1, 0.3))
    assert ev.band.sigma == pytest.approx(0.4 / math.sqrt(2), rel=0.01)
    assert ev.band.ci95[0] < ev.band.sigma < ev.band.ci95[1]


def test_motion_band_is_estimated_from_the_reference_psd():
    # Truth: the program's components span 0.06–0.30 Hz. The level rule finds where the
    # smeared lines fall 30 dB below the peak: beyond Parzen's first sidelobe (−26.5 dB at
    # ~1.9·b from a line; the lines' sidelobes add), so the band holds [0.06, 0.30] and
    # exceeds it by 0.5·b to 5·b.
    t = np.arange(18000) / FS
    x = _poly(t, np.linspace(0.06, 0.30, 13), np.full(13, 2.0))
    ev = evaluate(x, x + 0.01 * np.sin(2 * np.pi * 0.1 * t), FS)
    lo, hi = ev.motion_band
    b = ev.resolution_hz
    assert 0.06 - 5 * b < lo < 0.06 - 0.5 * b
    assert 0.30 + 0.5 * b < hi < 0.30 + 5 * b
    assert ev.motion_band_source.startswith("estimated")


def test_the_variance_rule_leaves_the_tails_out():
    # Truth: 13 equal lines, 1 % of the variance on each side lies inside the outer lines'
    # smeared peaks (each holds 1/13 ≈ 7.7 %).
    t = np.arange(18000) / FS
    x = _poly(t, np.linspace(0.06, 0.30, 13), np.full(13, 2.0))
    ev = evaluate(x, x + 0.01 * np.sin(2 * np.pi * 0.1 * t), FS)
    b = ev.resolution_hz
    q1, q2 = motion_band_from_psd(ev.response.f, ev.response.G_xx, fraction=0.98)
    assert 0.06 - b < q1 < 0.06 + b
    assert 0.30 - b < q2 < 0.30 + b
    assert q1 > ev.motion_band[0] and q2 < ev.motion_band[1]


def test_linear_detrend_removes_a_ramp_from_the_error():
    # Truth: error = 0.001°/s ramp + white noise 0.05°; after a linear detrend σ = 0.05°.
    rng = np.random.default_rng(10)
    t = np.arange(9000) / FS
    x = _poly(t, [0.1, 0.15], [4.0, 2.0])
    y = x + 0.001 * t + 0.05 * rng.standard_normal(t.size)
    ev = evaluate(x, y, FS, detrend="linear")
    assert ev.sigma == pytest.approx(0.05, rel=0.03)
    assert evaluate(x, y, FS).sigma > 0.2


# ------------------------------------------------------------------------- dof, resolution, CI


@pytest.mark.parametrize(
    ("window", "nu_const", "b_const"),
    # Jenkins & Watts (1968) Table 6.5: ν = c_ν·N/M, b = c_b/M (in cycles per sample).
    [("parzen", 3.71, 1.86), ("tukey-hanning", 2.67, 1.33), ("bartlett", 3.0, 1.5)],
)
def test_bt_dof_and_bandwidth_follow_the_window_constants(window, nu_const, b_const):
    n = 20000
    x = np.random.default_rng(11).standard_normal(n)
    ev = evaluate(x, 1.1 * x, FS, window=window, max_lag_s=200.0)
    m = 2000
    assert ev.dof * m / n == pytest.approx(nu_const, rel=0.005)
    assert ev.resolution_hz * m / FS == pytest.approx(b_const, rel=0.005)


def test_welch_dof_matches_percival_walden_for_hann_with_half_overlap():
    # Truth: Percival & Walden (1993) eq. (292c): ν ≈ 36·N_B²/(19·N_B − 1), Hann, 50 %.
    n, seg = 16384, 1024
    x = np.random.default_rng(12).standard_normal(n)
    ev = evaluate(x, 1.1 * x, FS, method="welch", nperseg=seg)
    nb = 1 + (n - seg) // (seg // 2)
    assert ev.dof == pytest.approx(36 * nb**2 / (19 * nb - 1), rel=1e-3)
    assert ev.resolution_hz == pytest.approx(1.5 * FS / seg, rel=1e-3)  # Hann ENBW


def test_sigma_ci_covers_the_true_sigma_in_most_records():
    # Truth: AR(1) error, var = σ_w²/(1 − a²). 40 fixed seeds; a 95 % CI should miss about 2.
    a, sw = 0.8, 0.1
    s_true = sw / math.sqrt(1 - a**2)
    hits = 0
    for seed in range(40):
        rng = np.random.default_rng(100 + seed)
        x = 3 * np.sin(2 * np.pi * 0.1 * np.arange(3000) / FS)
        y = x + _ar1(3000 + 200, a, sw, rng)[200:]
        lo, hi = evaluate(x, y, FS).sigma_ci95
        hits += lo < s_true < hi
    assert hits >= 36


def test_sigma_ci_of_white_noise_has_the_width_of_a_sample_variance():
    # Truth: for white Gaussian noise Var(s²) = 2σ⁴/N, so σ's 95 % half-width ≈ 1.96/√(2N)·σ.
    n = 20000
    rng = np.random.default_rng(13)
    x = rng.standard_normal(n)
    ev = evaluate(x, x + rng.standard_normal(n), FS)
    lo, hi = ev.sigma_ci95
    half = (hi - lo) / 2 / ev.sigma
    assert half == pytest.approx(1.96 / math.sqrt(2 * n), rel=0.1)
    assert ev.dof_sigma == pytest.approx(n, rel=0.1)


# ------------------------------------------------------------------------- findings


def test_a_drifting_record_is_flagged_as_not_stationary():
    # A random walk is not stationary: BT finds most of its variance below the resolution,
    # and Welch's per-segment centring loses it so that the two σ disagree.
    rng = np.random.default_rng(14)
    n = 12000
    x = _poly(np.arange(n) / FS, [0.1, 0.2], [4.0, 2.0])
    y = x + np.cumsum(0.02 * rng.standard_normal(n))
    bt = evaluate(x, y, FS)
    assert any("below" in s and "not be stationary" in s for s in bt.findings)
    we = evaluate(x, y, FS, method="welch")
    assert any(s.startswith("Spectral and time-domain σ disagree") for s in we.findings)


def test_a_stationary_record_is_not_flagged():
    rng = np.random.default_rng(15)
    n = 12000
    x = _poly(np.arange(n) / FS, [0.1, 0.2], [4.0, 2.0])
    ev = evaluate(x, x + _ar1(n, 0.7, 0.05, rng), FS)
    assert not any("stationary" in s for s in ev.findings)


# ------------------------------------------------------------------------- errors


def test_it_raises_record_too_short_for_the_requested_resolution():
    # Needed: M = fs/(b·∫w²) lags at most a fifth of the record → duration ≥ 5/(b·∫w²).
    x = np.sin(np.arange(1000) / 10)
    with pytest.raises(RecordTooShortError, match=r"needs at least 9272 s") as exc:
        evaluate(x, x, FS, resolution_hz=0.001)
    assert exc.value.duration_s == pytest.approx(100.0)
    assert exc.value.required_s == pytest.approx(5 / (0.001 * LAG_WINDOWS["parzen"]), rel=1e-3)
    with pytest.raises(RecordTooShortError, match=r"needs at least 150 s"):
        evaluate(x, x, FS, method="welch", resolution_hz=0.03)  # 500-sample segments × 3
    with pytest.raises(RecordTooShortError, match="at least 32"):
        evaluate(x[:10], x[:10], FS)


def test_it_rejects_bad_arrays_and_options():
    x = np.zeros(100)
    with pytest.raises(AnalysisError, match="one length"):
        evaluate(x, x[:50], FS)
    bad = x.copy()
    bad[17] = np.nan
    with pytest.raises(AnalysisError, match="first at index 17"):
        evaluate(x, bad, FS)
    with pytest.raises(AnalysisError, match="unknown method"):
        evaluate(x, x, FS, method="periodogram")
    with pytest.raises(AnalysisError, match="applies to method='welch'"):
        evaluate(x, x, FS, nperseg=32)
    with pytest.raises(AnalysisError, match="inside"):
        evaluate(x, x + 1, FS, band=(0.1, 7.0))


# ------------------------------------------------------------------------- output


def test_to_dict_is_json_safe_and_has_the_cli_keys():
    rng = np.random.default_rng(16)
    x = _poly(np.arange(3000) / FS, [0.1, 0.2], [4.0, 2.0])
    ev = evaluate(x, x + 0.1 * rng.standard_normal(3000), FS, band=(0.05, 0.5))
    d = json.loads(json.dumps(ev.to_dict(), allow_nan=False))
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
        "method",
        "resolution_hz",
        "analysis_version",
    ):
        assert key in d
    assert d["sigma_deg"] == pytest.approx(ev.sigma)
    assert set(d["bands"]) == {"drift", "motion", "noise"}
    assert "curves" not in d
    full = json.loads(json.dumps(ev.to_dict(arrays=True), allow_nan=False))
    assert len(full["curves"]["psd_deg2_per_hz"]) == ev.psd.size
    assert len(full["response"]["gain"]) == ev.f.size


def test_evaluate_pair_carries_latency_and_sources():
    t = np.arange(3000) / FS
    x = _poly(t, [0.1, 0.2], [4.0, 2.0])
    pair = SimpleNamespace(
        x=x,
        y=x + 0.05 * np.sin(2 * np.pi * t),
        fs=FS,
        heading=False,
        latency_s=0.12,
        latency_compensated=True,
        sources=("bench.csv", "dut.csv"),
        notes=("aligned",),
    )
    ev = evaluate_pair(pair)
    assert ev.sigma == pytest.approx(0.05 / math.sqrt(2), rel=0.01)
    d = ev.to_dict()
    assert d["latency"] == {"latency_s": 0.12, "compensated": True}
    assert d["sources"] == ["bench.csv", "dut.csv"]
    assert d["notes"][0] == "aligned"


# ------------------------------------------------------------------------- display helpers


def test_decimate_minmax_keeps_peaks_and_bounds_the_size():
    t = np.arange(1_000_003) / 1000.0
    v = np.sin(2 * np.pi * 0.01 * t)
    v[123_457] = 9.0  # a one-sample spike must survive
    v[777_777] = -7.0
    td, vd = decimate_minmax(t, v, 500)
    assert td.size <= 1000
    assert np.all(np.diff(td) > 0)
    assert vd.max() == 9.0 and vd.min() == -7.0
    assert td[np.argmax(vd)] == t[123_457]
    _, short_v = decimate_minmax(t[:100], v[:100], 500)
    np.testing.assert_array_equal(short_v, v[:100])


def test_log_bin_keeps_the_area_and_thins_the_curve():
    # Truth: G = 1/(1 + (f/f0)²) has ∫_a^b G df = f0·(atan(b/f0) − atan(a/f0)).
    f0 = 0.2
    f = np.linspace(0, 500, 450_001)
    G = 1.0 / (1.0 + (f / f0) ** 2)
    fc, Gb, edges = log_bin(f, G, 20, return_edges=True)
    assert fc.size < 200 and edges.size == fc.size + 1
    assert np.all(np.diff(fc) > 0)
    assert edges[0] == 0.0 and edges[-1] == 500.0
    # the area is kept exactly (trapezoid of the full curve) ...
    assert np.sum(Gb * np.diff(edges)) == pytest.approx(np.trapezoid(G, f), rel=1e-12)
    # ... and each bin holds the analytic mean of G over it
    exact = f0 * np.diff(np.arctan(edges / f0)) / np.diff(edges)
    np.testing.assert_allclose(Gb, exact, rtol=1e-3)
    _, Gb2 = log_bin(f, G, 20)
    np.testing.assert_array_equal(Gb2, Gb)


# ------------------------------------------------------------------------- issue 8: bands


def _wrap(a):
    return 180.0 - np.mod(180.0 - a, 360.0)


def _drifting_compass(seed, tau_s, n=9000, sd=0.15, sn=0.05, delay_s=0.2):
    """A compass across north: 0.2 s lag on the yaw motion, an AR(1) drift, white noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FS

    def heading(tt):
        return 355.0 + 8 * np.sin(2 * np.pi * 0.08 * tt + 1) + 4 * np.sin(2 * np.pi * 0.15 * tt)

    phi = math.exp(-1 / (FS * tau_s))
    w = sd * math.sqrt(1 - phi**2) * rng.standard_normal(n)
    w[0] = sd * rng.standard_normal()
    drift = signal.lfilter([1.0], [1.0, -phi], w)
    x = np.mod(heading(t), 360.0)
    y = np.mod(heading(t - delay_s) + drift + sn * rng.standard_normal(n), 360.0)
    return x, y


@pytest.mark.parametrize(
    ("method", "tau_s"),
    [("blackman-tukey", 10.0), ("blackman-tukey", 40.0), ("welch", 10.0), ("welch", 20.0)],
)
def test_the_drift_band_of_a_drifting_compass_holds_its_drift(method, tau_s):
    # Truth: the share of the error's own periodogram (the wrapped error computed directly,
    # a second method) below the motion band's lower edge; drift 3–5 % of the variance.
    # Before issue 8 the estimated band started at 0 Hz and the drift band was empty.
    x, y = _drifting_compass(31, tau_s)
    ev = evaluate(x, y, FS, heading=True, method=method)
    f1 = ev.motion_band[0]
    assert f1 >= 2 * ev.resolution_hz
    e = _wrap(y - x)
    e = e - e.mean()
    p = np.abs(np.fft.rfft(e)) ** 2
    f = np.fft.rfftfreq(e.size, 1 / FS)
    truth = p[f < f1].sum() / p.sum()
    assert 0.02 < truth < 0.06
    assert 100 * ev.bands["drift"].fraction == pytest.approx(100 * truth, abs=2.0)
    # the band table and the findings say the same
    split = next(d for d in ev.finding_details if d["code"] == "band_split")
    assert split["drift_pct"] == pytest.approx(100 * ev.bands["drift"].fraction)
    assert split["drift_hz"] == pytest.approx(ev.bands["drift"].f2)
    slow = [d for d in ev.finding_details if d["code"] == "unresolved_drift"]
    assert all(d["pct"] <= split["drift_pct"] + 1e-9 for d in slow)


def test_an_estimated_motion_band_never_starts_at_zero_even_when_the_reference_drifts():
    # A heading reference with a slow turn: its PSD peaks at 0 Hz; the band starts at least
    # two resolution bandwidths up for both estimators, so the drift band exists.
    n = 6000
    t = np.arange(n) / FS
    x = 0.02 * t + _poly(t, [0.1, 0.2], [3.0, 1.5])
    y = x + 0.05 * np.random.default_rng(32).standard_normal(n)
    for method in ("blackman-tukey", "welch"):
        ev = evaluate(x, y, FS, method=method)
        assert ev.motion_band[0] >= 2 * ev.resolution_hz
        assert ev.bands["drift"].f2 > 0


def test_a_band_given_at_the_programs_edges_is_widened_so_leakage_is_not_noise():
    # Truth: the dynamic error of a 0.3 s lag lies on the program's lines (0.05–0.25 Hz);
    # above the band there is only the white noise, variance σ_n²·(fs/2 − f2)/(fs/2). At the
    # given edge the lag window's leakage made the noise band 24× too large; 2.5 resolution
    # bandwidths up, the leakage left is that of the record's own periodogram (the band
    # variances, issue 18): its Fejér tails carry ~0.2 % of the lines' variance above the band,
    # some 20 % of this noise band (which holds 0.6 % of the error variance).
    n = 9000
    t = np.arange(n) / FS
    freqs = np.linspace(0.05, 0.25, 9)
    amps = np.full(9, 2.0)
    x = _poly(t, freqs, amps)
    sn = 0.1
    y = _poly(t - 0.3, freqs, amps) + sn * np.random.default_rng(33).standard_normal(n)
    for method, rel in (("blackman-tukey", 0.25), ("welch", 0.25)):
        ev = evaluate(x, y, FS, motion_band=(0.05, 0.25), method=method)
        lo, hi = ev.motion_band
        assert lo < 0.05 and hi == pytest.approx(0.25 + 2.5 * ev.resolution_hz)
        noise_true = sn**2 * (FS / 2 - hi) / (FS / 2)
        assert ev.bands["noise"].variance == pytest.approx(noise_true, rel=rel), method
        widened = [d for d in ev.finding_details if d["code"] == "motion_band_widened"]
        assert widened and widened[0]["given_hi_hz"] == 0.25 and widened[0]["hi_hz"] == hi
        assert ev.motion_band_source.startswith("given 0.05–0.25 Hz, widened")


def test_a_white_noise_bands_dof_is_its_share_of_the_bandwidth():
    # Truth: white noise band-limited to a fraction q of [0, fs/2] has Σρ² = 1/q (ideal
    # band-pass), so Bartlett's ν = N·q.
    n = 12000
    rng = np.random.default_rng(34)
    x = _poly(np.arange(n) / FS, [0.1], [2.0])
    ev = evaluate(x, x + rng.standard_normal(n), FS, band=(1.0, 2.0))
    assert ev.band.dof == pytest.approx(n * 0.2, rel=0.1)
    assert ev.band.ci95[0] < ev.band.sigma < ev.band.ci95[1]


# ------------------------------------------------------------------------- issue 8: Welch, pair


def test_welch_losing_more_than_2_percent_says_so_and_its_interval_holds_the_time_sigma():
    # A drift slower than a Welch segment (AR(1), 60 s) on a 15-minute record: Welch's
    # per-segment centring loses part of it; BT's area is the time-domain variance.
    rng = np.random.default_rng(35)
    n = 9000
    x = _poly(np.arange(n) / FS, [0.1, 0.2], [4.0, 2.0])
    phi = math.exp(-1 / (FS * 60.0))
    y = x + _ar1(n, phi, 0.3 * math.sqrt(1 - phi**2), rng) + _ar1(n, 0.5, 0.1, rng)
    we = evaluate(x, y, FS, method="welch")
    loss = abs(we.sigma - we.sigma_time) / we.sigma_time
    assert loss > 0.02
    codes = [d["code"] for d in we.finding_details]
    assert "sigma_mismatch" in codes and "interval_widened" in codes
    assert we.sigma_ci95[0] < we.sigma_time < we.sigma_ci95[1]
    assert we.dof_sigma_method.endswith("+time-domain")
    bt = evaluate(x, y, FS)
    assert "sigma_mismatch" not in [d["code"] for d in bt.finding_details]


def test_evaluate_pair_carries_the_pairs_own_findings_first():
    rng = np.random.default_rng(36)
    n = 3000
    x = _poly(np.arange(n) / FS, [0.1], [2.0])
    pair = SimpleNamespace(
        x=x,
        y=x + 0.1 * rng.standard_normal(n),
        fs=FS,
        heading=False,
        latency_s=0.0,
        latency_compensated=False,
        sources=("a.csv", "b.csv"),
        notes=(),
        findings=({"code": "gap_resampled", "text": "A gap was resampled.", "gap_s": 1.5},),
    )
    ev = evaluate_pair(pair)
    assert ev.finding_details[0] == pair.findings[0]
    assert ev.findings[0] == "A gap was resampled."
    assert len(ev.findings) == len(ev.finding_details)
    d = ev.to_dict()
    assert d["finding_details"][0]["code"] == "gap_resampled"
    del pair.findings  # a Pair from before the field
    assert evaluate_pair(pair).finding_details[0]["code"] == "band_split"
