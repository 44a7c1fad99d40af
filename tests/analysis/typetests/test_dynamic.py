"""Peak amplitude of the dynamic error, whole and above 0.033 Hz.

Truth: a sine of amplitude a at 0.1 Hz plus a slow sine b at 0.005 Hz: the band above
0.033 Hz holds the fast sine alone (a zero-phase order-4 Butterworth passes 0.1 Hz with
gain 1/(1 + (0.033/0.1)^8) = 0.99985), its envelope is a; the whole error's peak is the
maximum of the analytic sum on a dense grid.
"""

import math

import numpy as np
import pytest

from analysis.typetests import TypeTestError, band_peak_amplitude

FS = 10.0


def _record(a, b, duration=600.0):
    t = np.arange(0, duration, 1 / FS)
    return t, a * np.sin(2 * np.pi * 0.1 * t) + b * np.sin(2 * np.pi * 0.005 * t + 0.3)


@pytest.mark.parametrize(("a", "b"), [(0.4, 1.0), (0.6, 0.5), (0.2, 1.2)])
def test_band_peak_is_the_fast_sines_amplitude(a, b):
    t, e = _record(a, b)
    r = band_peak_amplitude(e, FS)
    assert r.band_peak_deg == pytest.approx(a, rel=0.01)
    assert r.band_envelope_peak_deg == pytest.approx(a, rel=0.01)
    assert r.band_two_sigma_deg == pytest.approx(2 * a / math.sqrt(2), rel=0.01)
    edge = math.ceil(FS / 0.033)
    tt = np.linspace(t[edge], t[-edge - 1], 200001)
    f = a * np.sin(2 * np.pi * 0.1 * tt) + b * np.sin(2 * np.pi * 0.005 * tt + 0.3)
    mean = np.mean(e)
    assert r.peak_deg == pytest.approx(np.max(np.abs(f - mean)), abs=0.02)
    expected = "pass" if (r.peak_deg <= 1.5 and a <= 0.5) else "fail"
    assert r.verdict == expected


def test_rice_peak_of_gaussian_noise():
    # Truth: Davenport's expected largest peak σ√(2 ln ν₀T) for Gaussian noise band-limited
    # to 0.05–0.5 Hz (ν₀ from its flat spectrum: √((f2³ − f1³)/(3(f2 − f1))) ).
    rng = np.random.default_rng(7)
    n = 36000
    spec = np.fft.rfft(rng.standard_normal(n))
    f = np.fft.rfftfreq(n, 1 / FS)
    spec[(f < 0.05) | (f > 0.5)] = 0
    e = np.fft.irfft(spec, n)
    e *= 0.2 / e.std()
    r = band_peak_amplitude(e, FS)
    f1, f2 = 0.05, 0.5
    nu0 = math.sqrt((f2**3 - f1**3) / (3 * (f2 - f1)))
    span = r.span_s
    truth = 0.2 * math.sqrt(2 * math.log(nu0 * span))
    assert r.band_rice_peak_deg == pytest.approx(truth, rel=0.05)
    assert r.band_peak_deg == pytest.approx(truth, rel=0.2)


def test_iso_preset_scales_with_latitude_and_needs_it():
    _, e = _record(0.3, 1.0)
    r = band_peak_amplitude(e, FS, preset="iso22090-1", latitude_deg=60.0)
    assert r.checks[0].limit == pytest.approx(3.0)
    with pytest.raises(TypeTestError) as err:
        band_peak_amplitude(e, FS, preset="iso22090-1")
    assert err.value.code == "latitude_required"


def test_short_record_and_bad_split_are_refused():
    _, e = _record(0.3, 0.0, duration=60.0)
    with pytest.raises(TypeTestError) as err:
        band_peak_amplitude(e, FS)
    assert err.value.code == "record_too_short"
    with pytest.raises(TypeTestError) as err:
        band_peak_amplitude(e, FS, split_hz=6.0)
    assert err.value.code == "band_above_nyquist"
