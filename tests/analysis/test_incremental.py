"""analysis.incremental.RunningWelch against independent truths: scipy's Welch estimate of the
whole record (second method), the analytic variance of an AR(1) error, and the coverage of its
interval over Monte Carlo records whose model is not the estimator's."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

from analysis.errors import AnalysisError
from analysis.incremental import RunningWelch


def _ar1(rng, n, phi, sd):
    """AR(1) with innovation sd `sd`: variance sd²/(1 − φ²)."""
    return scipy.signal.lfilter([1.0], [1.0, -phi], rng.normal(0.0, sd, n))


def test_pieces_of_any_size_give_scipys_welch_of_the_whole_record():
    rng = np.random.default_rng(3)
    fs, n, seg = 50.0, 12_345, 512
    x = 4.0 * np.sin(2 * np.pi * 0.12 * np.arange(n) / fs)
    e = _ar1(rng, n, 0.8, 0.3)
    rw = RunningWelch(fs, seg)
    i = 0
    while i < n:  # uneven pieces, some shorter than a segment, some longer
        k = int(rng.integers(1, 3 * seg))
        rw.extend(x[i : i + k], x[i : i + k] + e[i : i + k])
        i += k
    est = rw.estimate()
    # centred on the mean of all samples given, not each segment on its own
    f, G = scipy.signal.welch(
        e - np.mean(e), fs, window="hann", nperseg=seg, noverlap=seg // 2, detrend=False
    )
    G[0] *= 2.0  # the engine's convention: 0 Hz and Nyquist doubled like the rest
    G[-1] *= 2.0
    np.testing.assert_allclose(est.f_hz, f, rtol=0, atol=0)
    np.testing.assert_allclose(est.psd_deg2_per_hz, G, rtol=1e-9, atol=1e-15 * G.max())
    assert est.sigma_deg == pytest.approx(math.sqrt(np.trapezoid(G, f)), rel=1e-12)
    assert est.n == n and est.n_segments == 1 + (n - seg) // (seg // 2)
    assert est.mean_deg == pytest.approx(np.mean(e), abs=1e-12)
    assert est.sigma_time_deg == pytest.approx(np.std(e), rel=1e-10)
    used = est.n_segments * (seg // 2) + seg // 2  # the samples inside the segments
    mean_x = np.mean(
        np.lib.stride_tricks.sliding_window_view(x[:used], seg)[:: seg // 2][: est.n_segments]
    )
    _fx, Gx = scipy.signal.welch(
        x - mean_x, fs, window="hann", nperseg=seg, noverlap=seg // 2, detrend=False
    )
    Gx[0] *= 2.0
    Gx[-1] *= 2.0
    np.testing.assert_allclose(est.psd_x_deg2_per_hz, Gx, rtol=1e-9, atol=1e-12 * Gx.max())


def test_sigma_and_nu_of_an_ar1_error_against_the_analytic_values():
    rng = np.random.default_rng(5)
    phi, sd, n = 0.9, 0.1, 200_000
    e = _ar1(rng, n, phi, sd)
    rw = RunningWelch(20.0, 1024)
    rw.extend(np.zeros(n), e)
    est = rw.estimate()
    sigma_true = sd / math.sqrt(1 - phi**2)
    assert est.sigma_deg == pytest.approx(sigma_true, rel=0.03)
    # Bartlett for AR(1): Var(s²) ≈ (2σ⁴/N)(1 + φ²)/(1 − φ²) → ν = N(1 − φ²)/(1 + φ²)
    nu_true = n * (1 - phi**2) / (1 + phi**2)
    assert est.dof_sigma == pytest.approx(nu_true, rel=0.15)


@pytest.mark.slow
def test_the_interval_covers_the_process_sigma_95_percent_of_the_time():
    rng = np.random.default_rng(11)
    phi, sd, n, trials = 0.7, 1.0, 6000, 400
    sigma_true = sd / math.sqrt(1 - phi**2)
    hits = 0
    for _ in range(trials):
        rw = RunningWelch(10.0, 256)
        e = _ar1(rng, n + 500, phi, sd)[500:]  # the start-up transient dropped
        rw.extend(np.zeros(n), e)
        lo, hi = rw.estimate().sigma_ci95_deg
        hits += lo <= sigma_true <= hi
    # binomial: 400 trials at p = 0.95 have a standard deviation of 1.1 %
    assert 0.92 <= hits / trials <= 0.98


def test_refusals_and_the_estimate_before_the_first_segment():
    with pytest.raises(AnalysisError):
        RunningWelch(0.0, 64)
    with pytest.raises(AnalysisError):
        RunningWelch(10.0, 4)
    rw = RunningWelch(10.0, 64)
    with pytest.raises(AnalysisError):
        rw.extend(np.zeros(3), np.zeros(4))
    rw.extend(np.zeros(10), np.arange(10.0))
    est = rw.estimate()
    assert est.n_segments == 0 and math.isnan(est.sigma_deg)
    assert est.sigma_time_deg == pytest.approx(np.std(np.arange(10.0)))


def test_a_heading_error_is_wrapped_before_it_is_estimated():
    rng = np.random.default_rng(2)
    n = 5000
    e = rng.normal(0, 0.5, n)
    x = np.full(n, 359.9)
    y = np.mod(x + e, 360.0)  # crosses north: unwrapped, y − x jumps by 360°
    rw = RunningWelch(10.0, 256, heading=True)
    rw.extend(x, y)
    assert rw.estimate().sigma_time_deg == pytest.approx(np.std(e), rel=1e-9)
