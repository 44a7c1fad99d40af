"""analysis._numeric and the numpy-only helpers of analysis.prepare against scipy."""

import numpy as np
import pytest
import scipy.fft
import scipy.signal
import scipy.stats

from analysis import prepare
from analysis._numeric import chi2_ppf, next_fast_len, t_ppf


def test_next_fast_len_is_scipys_real_fast_length():
    # truth: scipy.fft.next_fast_len(n, real=True), the 5-smooth length pocketfft prefers
    rng = np.random.default_rng(0)
    ns = [*range(1, 3000), *(int(v) for v in rng.integers(3000, 10**8, 500))]
    assert [next_fast_len(n) for n in ns] == [scipy.fft.next_fast_len(n, real=True) for n in ns]


@pytest.mark.parametrize("dof", [0.3, 1.0, 2.0, 7.5, 19.9, 20.1, 37.086, 1e3, 9e5, 4e6])
@pytest.mark.parametrize("q", [0.001, 0.025, 0.5, 0.975, 0.999])
def test_chi2_ppf_matches_scipy_stats(dof, q):
    # truth: scipy.stats.chi2.ppf (2·gammaincinv(ν/2, q))
    assert chi2_ppf(q, dof) == pytest.approx(scipy.stats.chi2.ppf(q, dof), rel=1e-12)


@pytest.mark.parametrize("dof", [0.5, 1.0, 2.0, 3.3, 7.5, 30.0, 1e3, 9e5, 4e7])
@pytest.mark.parametrize("q", [0.001, 0.025, 0.3, 0.5, 0.975, 0.999])
def test_t_ppf_matches_scipy_stats(dof, q):
    # truth: scipy.stats.t.ppf (its own inverse of the incomplete beta function)
    rel = 1e-9 if dof < 1e6 else 1e-7  # lgamma(a + b) − lgamma(b) loses digits at large ν
    assert t_ppf(q, dof) == pytest.approx(scipy.stats.t.ppf(q, dof), rel=rel, abs=1e-12)


def test_chi2_ppf_outside_its_domain_is_nan():
    assert np.isnan(chi2_ppf(0.0, 5.0)) and np.isnan(chi2_ppf(0.5, 0.0))


def test_periodogram_is_scipys_linear_detrended_density():
    # truth: scipy.signal.periodogram(v, fs, detrend="linear"), odd and even lengths
    rng = np.random.default_rng(1)
    for n in (1001, 1000):
        v = np.cumsum(rng.normal(size=n)) + 0.01 * np.arange(n)
        f, p = prepare._periodogram(v, 20.0)
        f_s, p_s = scipy.signal.periodogram(v, 20.0, detrend="linear")
        np.testing.assert_allclose(f, f_s, rtol=1e-13)
        np.testing.assert_allclose(p, p_s, rtol=1e-9, atol=1e-12 * p_s.max())


def test_cross_correlation_is_scipys_full_correlation_in_the_lag_window():
    # truth: scipy.signal.correlate(v, u, "full"), r[k + n − 1] = Σ u_m v_{m+k}
    rng = np.random.default_rng(2)
    u, v = rng.normal(size=500), rng.normal(size=500)
    r, lags = prepare._cross_correlation(u, v, 40)
    full = scipy.signal.correlate(v, u, mode="full", method="direct")
    np.testing.assert_allclose(r, full[499 - 40 : 499 + 41], atol=1e-10)
    np.testing.assert_array_equal(lags, np.arange(-40, 41))


def test_line_fit_and_detrend_are_polyfits():
    # truth: np.polyfit(k, t, 1) and scipy.signal.detrend(type="linear")
    rng = np.random.default_rng(3)
    k = np.arange(10_000, dtype=float)
    t = 3.0 + 0.01 * k + rng.normal(0, 1e-4, k.size)
    np.testing.assert_allclose(prepare._line_fit(k, t), np.polyfit(k, t, 1), rtol=1e-10)
    np.testing.assert_allclose(prepare._detrend_linear(t), scipy.signal.detrend(t), atol=1e-10)
