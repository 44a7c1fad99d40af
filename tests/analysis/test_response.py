"""Frequency response H = G_xy/G_xx and predict_sigma against known transfer functions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from analysis.errors import AnalysisError
from analysis.response import frequency_response, predict_sigma
from analysis.spectral import evaluate

FS = 10.0


def _second_order(fn_hz, zeta, fs):
    wn = 2 * np.pi * fn_hz
    return signal.bilinear([wn**2], [1, 2 * zeta * wn, wn**2], fs)


def _broadband_motion(n, rng, band=(0.02, 1.2), order=4):
    """Gaussian motion: white noise band-passed by a Butterworth filter (deg)."""
    sos = signal.butter(order, band, btype="bandpass", fs=FS, output="sos")
    return 20.0 * signal.sosfilt(sos, rng.standard_normal(n))


def _jonswap_like(f, fp, hs):
    """An analytic motion PSD (deg²/Hz) of Pierson–Moskowitz shape peaking at fp."""
    g = np.zeros_like(f)
    pos = f > 0
    g[pos] = hs * f[pos] ** -5 * np.exp(-1.25 * (fp / f[pos]) ** 4)
    return g


@pytest.mark.parametrize("method", ["blackman-tukey", "welch"])
def test_it_recovers_a_known_transfer_function_at_the_program_frequencies(method):
    # Truth: scipy.signal.freqz of the filter that made y from x.
    warm, n = 3000, 18000
    t = np.arange(warm + n) / FS
    freqs = np.array([0.05, 0.1, 0.15, 0.2, 0.3, 0.4])  # > 3·b apart
    rng = np.random.default_rng(1)
    x = sum(
        3.0 * np.sin(2 * np.pi * f * t + p)
        for f, p in zip(freqs, rng.uniform(0, 2 * np.pi, freqs.size), strict=True)
    )
    b, a = _second_order(0.5, 0.3, FS)
    y = signal.lfilter(b, a, x) + 0.01 * rng.standard_normal(t.size)
    x, y = x[warm:], y[warm:]
    r = frequency_response(x, y, FS, method=method)
    _, h = signal.freqz(b, a, worN=freqs, fs=FS)
    est = r.at(freqs)
    np.testing.assert_allclose(np.abs(est), np.abs(h), rtol=0.01)
    np.testing.assert_allclose(np.degrees(np.angle(est)), np.degrees(np.angle(h)), atol=1.0)
    coh = np.interp(freqs, r.f, r.coherence)
    assert np.all(coh > 0.99)


def test_bt_cross_spectrum_agrees_with_scipy_csd():
    # Truth: scipy.signal.csd (Welch) estimates the same cross-spectrum; on a long record the
    # two agree within their random errors (a few % for ν ≈ 37 and ≈ 60).
    rng = np.random.default_rng(9)
    n = 60000
    x = _broadband_motion(n, rng)
    b, a = _second_order(0.6, 0.4, FS)
    y = signal.lfilter(b, a, x) + 0.2 * rng.standard_normal(n)
    r = frequency_response(x, y, FS)
    f, gxy = signal.csd(x, y, fs=FS, nperseg=2048)
    band = (f > 0.1) & (f < 1.0)
    ours = np.interp(f[band], r.f, r.G_xy.real) + 1j * np.interp(f[band], r.f, r.G_xy.imag)
    ratio = np.abs(ours) / np.abs(gxy[band])
    assert np.median(ratio) == pytest.approx(1.0, abs=0.03)
    dphase = np.degrees(np.angle(ours * np.conj(gxy[band])))
    assert np.median(np.abs(dphase)) < 2.0


def test_a_pure_delay_shows_a_linear_phase():
    # Truth: y(t) = x(t − τ) has H = e^{−j2πfτ}: gain 1, phase −360·f·τ degrees.
    rng = np.random.default_rng(2)
    n, lag = 20000, 3  # 0.3 s
    x = _broadband_motion(n + lag, rng)
    xs, ys = x[lag:], x[:-lag]
    r = frequency_response(xs, ys, FS)
    f = np.array([0.1, 0.3, 0.6, 0.9])
    est = r.at(f)
    np.testing.assert_allclose(np.abs(est), 1.0, atol=0.01)
    np.testing.assert_allclose(np.degrees(np.angle(est)), -360 * f * 0.3, atol=1.0)
    d = r.to_dict()
    assert d["delay_s_at_peak"] == pytest.approx(0.3, abs=0.01)


def test_coherence_of_a_device_with_independent_noise():
    # Truth: y = x + n with x, n independent white of equal variance: γ² = 1/2 (the estimate's
    # upward bias (1 − γ²)²/(ν/2) is 0.003 for ν = 148), and the incoherent output is the
    # noise PSD 2·σ_n²/fs.
    rng = np.random.default_rng(3)
    n = 40000
    x = rng.standard_normal(n)
    y = x + rng.standard_normal(n)
    r = frequency_response(x, y, FS, max_lag_s=100.0)
    assert r.dof == pytest.approx(148, rel=0.01)
    mid = (r.f > 0.5) & (r.f < 4.5)
    assert np.median(r.coherence[mid]) == pytest.approx(0.5 + 0.25 / 74, abs=0.01)
    assert np.median(r.G_residual[mid]) == pytest.approx(2 / FS, rel=0.05)
    assert np.all(r.coherence[np.isfinite(r.coherence)] <= 1 + 1e-12)  # Parzen: ≤ 1


def test_the_error_psd_splits_into_coherent_and_incoherent_parts():
    # Identity of the estimates: G_ε = |H − 1|²·G_xx + (1 − γ²)·G_yy, and formula 2 in the
    # frequency domain, G_ε = G_xx + G_yy − 2·Re G_xy.
    rng = np.random.default_rng(4)
    n = 12000
    x = _broadband_motion(n, rng)
    b, a = _second_order(0.7, 0.5, FS)
    y = signal.lfilter(b, a, x) + 0.05 * rng.standard_normal(n)
    ev = evaluate(x, y, FS)
    r = ev.response
    ok = r.G_xx > 0
    rebuilt = np.abs(r.H[ok] - 1) ** 2 * r.G_xx[ok] + r.G_residual[ok]
    np.testing.assert_allclose(rebuilt, ev.psd[ok], rtol=1e-6, atol=1e-9 * ev.psd.max())
    np.testing.assert_allclose(
        r.G_xx + r.G_yy - 2 * r.G_xy.real, ev.psd, rtol=1e-6, atol=1e-9 * ev.psd.max()
    )


def test_predict_sigma_on_the_tests_own_motion_returns_the_tests_sigma():
    # Identity: with G_p = G_xx, the measured residual and H trusted everywhere, the
    # prediction is the test's σ; by default the low-coherence cells are left out, and the
    # left-out part is the difference.
    rng = np.random.default_rng(5)
    n = 12000
    x = _broadband_motion(n, rng)
    y = signal.lfilter(*_second_order(0.9, 0.6, FS), x) + 0.05 * rng.standard_normal(n)
    ev = evaluate(x, y, FS)
    r = ev.response
    p = predict_sigma(r, profile_f=r.f, profile_G=r.G_xx, unreliable="include")
    assert p.sigma == pytest.approx(ev.sigma, rel=1e-6)
    assert p.profile_sigma == pytest.approx(np.std(x), rel=1e-6)
    kept = predict_sigma(r, profile_f=r.f, profile_G=r.G_xx)
    assert kept.variance + kept.unreliable_variance == pytest.approx(ev.sigma**2, rel=1e-6)
    assert kept.sigma_with_unreliable == pytest.approx(ev.sigma, rel=1e-6)


def test_predict_sigma_on_a_second_profile_matches_the_analytic_value():
    # Truth: device H(f) = first-order lag 1/(1 + j2πfτ) (bilinear, via freqz) plus white noise
    # of variance s²; on profile G_p the error variance is ∫|H − 1|²·G_p df + s². The noise
    # (0.3° on a 10° motion, like the paper's inclinometer) is well above the smoothing bias
    # of (1 − γ²)·G_yy, which predict_sigma documents.
    rng = np.random.default_rng(6)
    n, warm = 36000, 2000
    x = _broadband_motion(n + warm, rng)
    tau = 0.15
    b, a = signal.bilinear([1.0], [tau, 1.0], FS)
    s_noise = 0.3
    y = signal.lfilter(b, a, x) + s_noise * rng.standard_normal(x.size)
    r = frequency_response(x[warm:], y[warm:], FS)

    pf = np.linspace(0.0, 1.0, 2001)
    pG = _jonswap_like(pf, fp=1 / 8.0, hs=0.002)  # a different ship: 8 s peak
    _, h = signal.freqz(b, a, worN=pf, fs=FS)
    truth = np.trapezoid(np.abs(h - 1) ** 2 * pG, pf) + s_noise**2
    p = predict_sigma(r, profile_f=pf, profile_G=pG)
    assert p.sigma == pytest.approx(math.sqrt(truth), rel=0.03)
    assert p.residual_variance == pytest.approx(s_noise**2, rel=0.1)
    assert p.coverage > 0.95
    assert p.notes == ()
    only_h = predict_sigma(r, profile_f=pf, profile_G=pG, residual="none")
    assert only_h.variance == pytest.approx(p.explained_variance)
    given = predict_sigma(r, profile_f=pf, profile_G=pG, residual=0.01)
    assert given.variance == pytest.approx(p.explained_variance + 0.01)


def test_predict_sigma_warns_when_the_profile_lies_outside_the_tested_band():
    rng = np.random.default_rng(7)
    n = 12000
    t = np.arange(n) / FS
    x = sum(3.0 * np.sin(2 * np.pi * f * t + 0.7 * f) for f in np.linspace(0.05, 0.3, 6))
    y = x + 0.1 * rng.standard_normal(n)
    r = frequency_response(x, y, FS)
    pf = np.linspace(1.5, 3.0, 301)  # nothing tested there
    p = predict_sigma(r, profile_f=pf, profile_G=np.ones_like(pf))
    assert p.coverage < 0.1
    assert any("extrapolates" in s for s in p.notes)


def test_predict_sigma_rejects_a_profile_beyond_the_tests_nyquist():
    x = np.random.default_rng(8).standard_normal(4000)
    r = frequency_response(x, x, FS)
    with pytest.raises(AnalysisError, match="inside the test's band"):
        predict_sigma(r, profile_f=np.linspace(0, 8, 10), profile_G=np.ones(10))
    with pytest.raises(AnalysisError, match="must increase"):
        predict_sigma(r, profile_f=np.array([0.1, 0.3, 0.2]), profile_G=np.ones(3))
    with pytest.raises(AnalysisError, match="residual"):
        predict_sigma(r, profile_f=np.linspace(0, 1, 10), profile_G=np.ones(10), residual="x")


def test_predict_sigma_leaves_out_low_coherence_and_says_how_much_it_left_out():
    # Truth: y = x + white noise of 0.3°, so H = 1 and the error on any profile is the noise,
    # σ = 0.3°. The test moved only 0.05–0.3 Hz; the profile peaks at 0.35 Hz and reaches
    # 0.7 Hz, where Welch's coherence is noise and |H − 1|² is anything (the issue's +807 %).
    rng = np.random.default_rng(21)
    n = 6000
    t = np.arange(n) / FS
    x = sum(
        2.0 * np.sin(2 * np.pi * f * t + rng.uniform(0, 6.3)) for f in np.linspace(0.05, 0.3, 6)
    )
    y = x + 0.3 * rng.standard_normal(n)
    pf = np.linspace(0.0, 1.0, 1001)
    pG = 4.0 * np.exp(-0.5 * ((pf - 0.35) / 0.12) ** 2)
    for method in ("welch", "blackman-tukey"):
        r = frequency_response(x, y, FS, method=method)
        p = predict_sigma(r, profile_f=pf, profile_G=pG)
        naive = predict_sigma(r, profile_f=pf, profile_G=pG, unreliable="include")
        assert p.sigma == pytest.approx(0.3, rel=0.06), method
        # coverage is the reliable share of the predicted error variance, not of the profile
        assert p.coverage == pytest.approx(p.variance / naive.variance, rel=1e-9)
        assert naive.sigma == pytest.approx(p.sigma_with_unreliable, rel=1e-12)
    welch = predict_sigma(frequency_response(x, y, FS, method="welch"), profile_f=pf, profile_G=pG)
    assert welch.sigma_with_unreliable > 10 * welch.sigma
    assert welch.coverage < 0.01
    assert any("left out" in s for s in welch.notes)
