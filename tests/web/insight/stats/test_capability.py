"""Cpk against the σ limit and its Bissell interval, against numpy and a simulation."""

import math

import numpy as np
import pytest
from scipy import stats

from dynerr_web.insight.stats.filters import StatsFilter
from dynerr_web.insight.stats.selectors import bissell_interval, capability, summary

from .world import seed_group


def test_cpk_is_limit_minus_mean_over_three_sample_sd(world):
    sig = np.random.default_rng(7).normal(0.36, 0.04, 40)
    seed_group(world, sig)
    (cap,) = capability(StatsFilter())
    # Reference: numpy mean and sample SD (ddof=1) of the same σ values; limit 0.5 (world).
    expected = (0.5 - sig.mean()) / (3 * sig.std(ddof=1))
    assert cap.n == 40
    assert cap.mean_sigma == pytest.approx(sig.mean(), rel=1e-12)
    assert cap.sd_sigma == pytest.approx(sig.std(ddof=1), rel=1e-9)
    assert cap.cpk == pytest.approx(expected, rel=1e-9)


def test_the_interval_is_bissells_approximation(world):
    sig = np.random.default_rng(8).normal(0.30, 0.05, 25)
    seed_group(world, sig)
    (cap,) = capability(StatsFilter(), confidence=0.90)
    c = (0.5 - sig.mean()) / (3 * sig.std(ddof=1))
    # Bissell (1990): Ĉ·(1 ± z·sqrt(1/(9nĈ²) + 1/(2(n−1)))), z = Φ⁻¹(0.95) for 90 %.
    half = stats.norm.ppf(0.95) * math.sqrt(1 / (9 * 25 * c**2) + 1 / (2 * 24))
    assert cap.cpk_low == pytest.approx(c * (1 - half), rel=1e-9)
    assert cap.cpk_high == pytest.approx(c * (1 + half), rel=1e-9)
    assert cap.confidence == 0.90


def test_the_interval_of_a_negative_cpk_runs_from_low_to_high():
    # A batch whose mean σ is beyond its limit has Ĉpk < 0. Reference: Bissell's additive
    # form Ĉ ± z·sqrt(1/(9n) + Ĉ²/(2(n−1))), z = Φ⁻¹(0.975) (scipy), which holds for either sign.
    c, n = -7.39, 6
    half = stats.norm.ppf(0.975) * math.sqrt(1 / (9 * n) + c**2 / (2 * (n - 1)))
    lo, hi = bissell_interval(c, n, 0.95)
    assert lo < c < hi
    assert lo == pytest.approx(c - half, rel=1e-12)
    assert hi == pytest.approx(c + half, rel=1e-12)


def test_bissells_interval_covers_the_true_cpk_about_as_often_as_stated():
    # Simulation: normal σ with true Cpk = (0.5 − 0.35)/(3·0.05) = 1.0; n = 50; the
    # approximate 95 % interval should cover it in about 95 % of samples (±2.5 % here).
    rng = np.random.default_rng(11)
    true_cpk, n, hits, reps = 1.0, 50, 0, 2000
    for _ in range(reps):
        x = rng.normal(0.35, 0.05, n)
        c = (0.5 - x.mean()) / (3 * x.std(ddof=1))
        lo, hi = bissell_interval(c, n, 0.95)
        hits += lo <= true_cpk <= hi
    assert abs(hits / reps - 0.95) < 0.025


def test_cpk_needs_two_devices_and_a_limit(world):
    seed_group(world, [0.3])
    seed_group(world, [0.4, 0.5], profile=world.profile2)  # no tolerance for profile2
    caps = {c.profile_id: c for c in capability(StatsFilter())}
    assert caps[world.profile.pk].cpk is None  # one device: no s
    assert caps[world.profile2.pk].cpk is None  # no tolerance
    assert caps[world.profile2.pk].sd_sigma == pytest.approx(np.std([0.4, 0.5], ddof=1))


def test_equal_sigmas_give_no_cpk_rather_than_infinity(world):
    seed_group(world, [0.3, 0.3, 0.3])
    (cap,) = capability(StatsFilter())
    assert cap.sd_sigma == 0.0
    assert cap.cpk is None


def test_a_negative_cpk_when_the_mean_is_beyond_the_limit(world):
    sig = [0.55, 0.6, 0.65, 0.58]
    seed_group(world, sig)
    (cap,) = capability(StatsFilter())
    assert cap.cpk == pytest.approx((0.5 - np.mean(sig)) / (3 * np.std(sig, ddof=1)), rel=1e-9)
    assert cap.cpk < 0
    assert summary(StatsFilter()).failed == 4
