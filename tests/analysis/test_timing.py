"""Sub-sample timing: band-limited interpolation, the latency peak, a drifting device clock and a
device faster than its bench (issue 18 items 6, 7, 11). Truth is analytic: the motion and its
band-limited delay are built in the frequency domain, the device noise is known."""

import numpy as np
import pytest

from analysis.prepare import align, estimate_latency
from analysis.readers import Channel
from analysis.spectral import evaluate_pair
from analysis.timing import estimate_clock_drift, refine_peak, sinc_interpolate

FS = 10.0


def _channel(name, t, v):
    return Channel(name, np.asarray(t, float), np.asarray(v, float), "deg", None, "x.log")


def _broadband(rng, n, delay_s, f_hi, fs=FS, rms=5.0):
    """A random periodic motion band-limited to 0.03–f_hi Hz and its exact delay by delay_s."""
    f = np.fft.rfftfreq(n, 1 / fs)
    spec = np.zeros(f.size, complex)
    band = (f > 0.03) & (f < f_hi)
    spec[band] = rng.standard_normal(band.sum()) + 1j * rng.standard_normal(band.sum())
    scale = rms / np.std(np.fft.irfft(spec, n))
    x = np.fft.irfft(spec, n) * scale
    xd = np.fft.irfft(spec * np.exp(-2j * np.pi * f * delay_s), n) * scale
    return x, xd


def _motion(t):
    return (
        2.0 * np.sin(2 * np.pi * t / 3.1 + 0.3)
        + 3.0 * np.sin(2 * np.pi * t / 7.3 + 1.1)
        + 1.5 * np.sin(2 * np.pi * t / 11.9 + 2.0)
    )


def test_sinc_interpolation_of_a_sine_at_04_nyquist_is_within_1e_4():
    n = np.arange(400)
    f = 0.2  # cycles per sample: 0.4 of Nyquist
    v = np.sin(2 * np.pi * f * n + 0.3)
    u = np.linspace(20.0, 380.0, 997)
    err = sinc_interpolate(v, u) - np.sin(2 * np.pi * f * u + 0.3)
    assert np.max(np.abs(err)) < 1e-4


def test_sinc_interpolation_keeps_a_constant_exactly():
    assert sinc_interpolate(np.full(50, 3.25), np.array([0.0, 7.3, 24.5, 49.0])) == (
        pytest.approx([3.25] * 4, abs=1e-12)
    )


def test_refine_peak_finds_the_maximum_of_a_shifted_band_limited_pulse():
    k = np.arange(-40, 41)
    r = np.sinc((k - 0.37) / 2.5) ** 2  # band-limited, peak at 0.37 samples right of k = 0
    i = int(np.argmax(r))
    assert k[i] + refine_peak(r, i) == pytest.approx(0.37, abs=0.01)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_latency_of_a_broad_band_motion_is_unbiased_to_a_fiftieth_of_a_sample(seed):
    # a parabola through three lags read 0.0353 s for this 0.037 s delay (2 Hz motion)
    rng = np.random.default_rng(seed)
    x, xd = _broadband(rng, 9000, 0.037, 2.0)
    assert estimate_latency(x, xd + 0.05 * rng.standard_normal(x.size), FS) == pytest.approx(
        0.037, abs=0.002 / FS
    )


@pytest.mark.parametrize(("seed", "f_hi"), [(0, 0.3), (1, 1.0), (2, 2.0)])
def test_sub_sample_latency_compensation_keeps_a_white_noise_within_1_percent(seed, f_hi):
    # truth: the device is the reference delayed (band-limited) by a third of a sample plus a
    # white noise; once compensated σ is that noise's (a cubic spline gave +3.5 % at 2 Hz)
    rng = np.random.default_rng(seed)
    n = 9000
    t = np.arange(n) / FS
    x, xd = _broadband(rng, n, 0.037, f_hi)
    e = 0.05 * rng.standard_normal(n)
    pair = align(_channel("x", t, x), _channel("y", t, xd + e), compensate_latency=True)
    assert pair.latency_compensated
    assert evaluate_pair(pair).sigma == pytest.approx(np.std(e), rel=0.01)


@pytest.mark.parametrize("ppm", [100.0, -100.0, 40.0])
def test_a_drifting_device_clock_is_a_finding_and_is_re_timed(ppm):
    # the device clock runs fast by ppm: over 15 min its stamps drift 90 ms at 100 ppm,
    # which made σ 3.3 × the device noise before
    rng = np.random.default_rng(7)
    t = np.arange(0.0, 900.0, 0.1)
    e = 0.05 * rng.standard_normal(t.size)
    stamps = t * (1.0 + ppm * 1e-6)
    pair = align(_channel("x", t, _motion(t)), _channel("y", stamps, _motion(t) + e))
    (found,) = [f for f in pair.findings if f["code"] == "clock_drift"]
    assert found["drift_ppm"] == pytest.approx(ppm, rel=0.05)
    assert found["corrected"] is True
    assert evaluate_pair(pair).sigma == pytest.approx(np.std(e), rel=0.02)


@pytest.mark.parametrize("seed", range(6))
def test_a_steady_clock_gives_no_drift_finding(seed):
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 900.0, 0.1)
    e = 0.05 * rng.standard_normal(t.size) + 0.03 * np.sin(2 * np.pi * t / 120.0)
    pair = align(_channel("x", t, _motion(t)), _channel("y", t + 0.02, _motion(t) + e))
    assert "clock_drift" not in [f["code"] for f in pair.findings]


def test_the_drift_estimate_comes_with_its_standard_error():
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 900.0, 0.1)
    y = _motion(t - 50e-6 * t) + 0.05 * rng.standard_normal(t.size)
    drift = estimate_clock_drift(t, _motion(t), y, FS, latency_s=0.02)
    assert drift is not None and drift.significant
    assert abs(drift.drift_ppm - 50.0) < 4 * drift.se_ppm
    assert drift.latency_change_s == pytest.approx(50e-6 * 900.0, rel=0.1)
    assert estimate_clock_drift(t[:2000], _motion(t[:2000]), y[:2000], FS) is None  # 200 s


@pytest.mark.parametrize("device_hz", [12.0, 25.0])
def test_a_device_faster_than_its_bench_keeps_its_own_instants(device_hz):
    # 10 Hz bench, device at 12 or 25 Hz: its white noise was interpolated onto the bench
    # instants and read 17 % low; at its own instants σ is the noise's
    rng = np.random.default_rng(int(device_hz))
    tb = np.arange(0.0, 600.0, 0.1)
    td = np.arange(0.013, 600.0, 1.0 / device_hz)
    e = 0.05 * rng.standard_normal(td.size)
    pair = align(_channel("x", tb, _motion(tb)), _channel("y", td, _motion(td) + e))
    assert pair.clock == "device"
    np.testing.assert_array_equal(pair.y, (_motion(td) + e)[np.isin(td, pair.t)])
    assert evaluate_pair(pair).sigma == pytest.approx(np.std(e), rel=0.02)
    assert "device_interpolated" not in [f["code"] for f in pair.findings]
