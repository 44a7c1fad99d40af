"""Speed error correction of a gyro-compass.

Truth: (S1) δ = V cos C/(15.7 cos φ) against the exact tan δ = V cos C/(RΩ cos φ + V sin C)
(they agree to the ratio 15.7/(RΩ·π/180) on north/south courses), and simulated devices
whose error is δ (uncorrected) or δ left over by a known fraction.
"""

import math

import numpy as np
import pytest

from analysis.typetests import TypeTestError, speed_correction, speed_error_deg
from analysis.typetests.speed import EARTH_SURFACE_KN


def test_formula_and_its_exact_form():
    assert speed_error_deg(20.0, 0.0, 60.0) == pytest.approx(20 / (15.7 * 0.5))
    assert speed_error_deg(20.0, 90.0, 45.0) == pytest.approx(0.0, abs=1e-12)
    assert speed_error_deg(20.0, 180.0, 0.0) == pytest.approx(-20 / 15.7)
    ratio = 15.7 / (EARTH_SURFACE_KN * math.pi / 180)
    exact = speed_error_deg(10.0, 0.0, 30.0, exact=True)
    assert speed_error_deg(10.0, 0.0, 30.0) * ratio == pytest.approx(exact, rel=0.002)
    v = speed_error_deg(np.array([10.0, 20.0]), 0.0, 0.0)
    assert v.shape == (2,)


@pytest.mark.parametrize("share", [0.0, 0.1, 1.0])
def test_remaining_share_of_the_speed_error(share):
    rng = np.random.default_rng(2)
    n = 3600
    x = np.full(n, 10.0)
    d = speed_error_deg(20.0, 10.0, 50.0)
    y = x + share * d + 0.02 * rng.standard_normal(n)
    r = speed_correction(x, y, speed_kn=20.0, course_deg=10.0, latitude_deg=50.0)
    assert r.formula_deg == pytest.approx(
        20 * math.cos(math.radians(10)) / (15.7 * math.cos(math.radians(50)))
    )
    assert r.remaining_share == pytest.approx(share, abs=0.01)
    limit = 0.35 / math.cos(math.radians(50))
    assert r.check.limit == pytest.approx(limit)
    assert r.verdict == ("pass" if share * d <= limit else "fail")
    # the same device, its correction applied here instead
    u = speed_correction(
        x,
        x + d + (y - x - share * d),
        speed_kn=20.0,
        course_deg=10.0,
        latitude_deg=50.0,
        corrected=False,
    )
    assert u.residual_deg == pytest.approx(0.0, abs=0.005)


def test_speed_correction_refusals():
    with pytest.raises(TypeTestError) as err:
        speed_correction([0.0] * 5, [0.0] * 5, speed_kn=10, course_deg=0, latitude_deg=10)
    assert err.value.code == "record_too_short"
    with pytest.raises(TypeTestError) as err:
        speed_correction([0.0] * 50, [0.0] * 50, speed_kn=10, course_deg=0, latitude_deg=90)
    assert err.value.code == "latitude_required"
