"""analysis._numeric and the numpy-only helpers of analysis.prepare against scipy."""

import math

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


def _worst_relative(pairs):
    """The largest |ours/truth − 1| and where, over (ours, truth, where) triples."""
    return max((abs(a / b - 1.0), where) for a, b, where in pairs)


def test_t_ppf_matches_scipy_stats_over_the_stated_range():
    # truth: scipy.stats.t.ppf (cephes' own inverse of the incomplete beta function), over
    # ν ∈ [0.5, 1e6] and tails 1e-6 … 0.49 on both sides (near q = ½ scipy itself loses
    # digits: the next test)
    dofs = [*np.geomspace(0.5, 1e6, 31), 1.0, 2.0, 3.0, 4.0, 5.0, 10.0, 30.0, 99999.9, 1e5]
    ps = [*np.geomspace(1e-6, 0.49, 25), 0.25, np.nextafter(0.25, 0), 0.025]
    pairs = [
        (t_ppf(float(q), float(nu)), scipy.stats.t.ppf(q, nu), (nu, q))
        for nu in dofs
        for p in ps
        for q in (p, 1.0 - p)
    ]
    worst = _worst_relative(pairs)
    assert worst[0] <= 1e-10, worst


def _t_ppf_taylor(q, nu):
    """t with P(|T| < t) = 2q − 1 from the CDF's Taylor series at 0 (|q − ½| ≤ 1e-5).

    f(0) = Γ((ν+1)/2)/(√(νπ)·Γ(ν/2)), the Γ ratio for large (integer) ν/2 as an exactly
    summed product (lgamma's difference would lose six digits at ν = 1e6);
    P(|T| < t) = 2f(0)·(t − (ν+1)t³/(6ν) + (ν+1)(ν+3)t⁵/(40ν²)), the density
    (1 + t²/ν)^{−(ν+1)/2} expanded and integrated; solved by fixed point (t ≤ 1e-4 here, the
    next term is below 1e-16 of t).
    """
    s = 2.0 * q - 1.0
    b = nu / 2
    if b < 20:
        ln_ratio = math.lgamma(b + 0.5) - math.lgamma(b)
    else:  # b an integer: Γ(b + ½)/Γ(b) = Γ(3/2)·Π_{k<b} (k + ½)/k, summed exactly
        k = np.arange(1, int(b), dtype=float)
        ln_ratio = math.lgamma(1.5) + math.fsum(np.log1p(0.5 / k))
    f0 = math.exp(ln_ratio) / math.sqrt(nu * math.pi)
    t = s / (2.0 * f0)
    for _ in range(5):
        t = (
            s
            / (2.0 * f0)
            / (1.0 - (nu + 1) * t * t / (6 * nu) + (nu + 1) * (nu + 3) * t**4 / (40 * nu**2))
        )
    return t


def test_t_ppf_near_the_centre_is_the_cdfs_taylor_series():
    # truth: the analytic series above (scipy.stats.t.ppf is off there: 4e-4 at ν = 4,
    # q = ½ + 1e-7, and 0 at q = ½ + 1e-9)
    pairs = [
        (t_ppf(q, nu), _t_ppf_taylor(q, nu), (nu, q))
        for nu in (0.5, 1.0, 2.0, 4.0, 7.5, 30.0, 1e3, 1e5, 1e6)
        for d in (1e-5, 3e-7, 1e-7, 1e-9, 1e-12)
        for q in (0.5 + d, 0.5 - d)
    ]
    worst = _worst_relative(pairs)
    assert worst[0] <= 1e-12, worst


def test_t_ppf_with_one_and_two_degrees_is_the_closed_form():
    # truth: ν = 1 (Cauchy) t = tan(π(q − ½)), in the tail 1/tan(πp); ν = 2
    # t = (2q − 1)/√(2q(1 − q)) (Abramowitz & Stegun 26.7.3/26.7.4), q from 1e-12 to ½
    pairs = []
    for p0 in [*np.geomspace(1e-12, 0.4999, 40), 0.25, 0.1]:
        for q, sign in ((float(p0), -1.0), (1.0 - float(p0), 1.0)):
            p = q if q < 0.5 else 1.0 - q  # the float q's own tail (exact)
            cauchy = math.tan(math.pi * (0.5 - p)) if p >= 0.25 else 1.0 / math.tan(math.pi * p)
            two = (1.0 - 2.0 * p) / math.sqrt(2.0 * p * (1.0 - p))
            pairs.append((t_ppf(q, 1.0), sign * cauchy, (1, q)))
            pairs.append((t_ppf(q, 2.0), sign * two, (2, q)))
    worst = _worst_relative(pairs)
    assert worst[0] <= 1e-12, worst


def test_t_ppf_is_newtons_few_cdf_evaluations(monkeypatch):
    # truth: the count of t-CDF evaluations; bisection needed some sixty for 1e-16
    from analysis import _numeric

    calls = []
    cdf = _numeric._t_parts

    def counted(t, dof):
        calls.append(t)
        return cdf(t, dof)

    monkeypatch.setattr(_numeric, "_t_parts", counted)
    most = 0
    for nu in (0.5, 1.0, 3.3, 20.0, 37.1, 1e3, 6.7e3, 9e4):
        for q in (1e-6, 0.001, 0.025, 0.3, 0.49, 0.75, 0.975, 0.999999):
            calls.clear()
            t_ppf(q, nu)
            most = max(most, len(calls))
    assert most <= 8


def test_t_ppf_joins_its_expansion_where_the_cdf_hands_over():
    # truth: two independent methods either side of ν = 1e5 (Newton on the incomplete beta
    # function below, the Cornish–Fisher expansion from there on) give one quantile
    below = float(np.nextafter(1e5, 0))
    for q in (1e-6, 0.001, 0.025, 0.3, 0.7, 0.975, 1 - 1e-6):
        assert t_ppf(q, below) == pytest.approx(t_ppf(q, 1e5), rel=1e-12)


def test_t_ppf_outside_its_domain_is_nan_and_far_tails_stay_finite_or_infinite():
    assert np.isnan(t_ppf(0.0, 5.0)) and np.isnan(t_ppf(0.5, 0.0)) and t_ppf(0.5, 3.0) == 0.0
    # ν = 1: t = −1/tan(π·1e-200) = −3.18e199; ν = 0.5 at 1e-300 beyond the doubles
    assert t_ppf(1e-200, 1.0) == pytest.approx(-1.0 / math.tan(math.pi * 1e-200), rel=1e-12)
    assert t_ppf(1e-300, 0.5) == -math.inf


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
