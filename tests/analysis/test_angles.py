"""One angle wrap: (−180°, 180°], the heading error of the method, in every module.

Truth: the definition (a value congruent to the angle modulo 360 in the half-open interval
(−180, 180]); the boundary ±180° (and ±540°, …) is +180°, NaN stays NaN.
"""

import math

import numpy as np
import pytest

from analysis import deterministic, simulate, uncertainty
from analysis.angles import wrap_deg
from analysis.prepare import wrap_deg as public_wrap_deg
from analysis.spectral import evaluate


@pytest.mark.parametrize(
    ("angle", "wrapped"),
    [
        (180.0, 180.0),
        (-180.0, 180.0),
        (540.0, 180.0),
        (-540.0, 180.0),
        (900.0, 180.0),
        (179.5, 179.5),
        (-179.5, -179.5),
        (360.0, 0.0),
        (-360.0, 0.0),
        (190.0, -170.0),
        (-190.0, 170.0),
    ],
)
def test_the_boundary_is_plus_180(angle, wrapped):
    assert wrap_deg(angle) == wrapped
    assert wrap_deg(np.array([angle])).tolist() == [wrapped]


def test_a_hair_above_or_below_the_boundary_stays_inside():
    above = np.nextafter(180.0, 181.0)
    assert wrap_deg(above) == 180.0  # np.mod rounds −2.8e-14 to 360: not −180
    assert -180.0 < wrap_deg(np.nextafter(-180.0, -181.0)) <= 180.0
    # 540° + one ulp (1.1e-13) is a hair past the boundary: just above −180°
    assert -180.0 < wrap_deg(np.nextafter(540.0, 541.0)) < -179.999999


def test_nan_stays_nan_and_a_scalar_stays_a_float():
    assert math.isnan(wrap_deg(float("nan")))
    out = wrap_deg([float("nan"), 180.0, -180.0])
    assert math.isnan(out[0]) and out[1:].tolist() == [180.0, 180.0]
    assert isinstance(wrap_deg(10.0), float)


def test_prepare_publishes_the_one_definition():
    assert public_wrap_deg is wrap_deg
    assert deterministic.wrap_deg is wrap_deg
    assert simulate.wrap_deg is wrap_deg
    assert uncertainty.wrap_deg is wrap_deg


def test_the_spectral_heading_error_at_the_boundary_is_plus_180():
    # a device reading a hair more than 180° off: the old private copy said −180°
    n = 256
    x = np.zeros(n)
    y = np.full(n, np.nextafter(180.0, 181.0))
    ev = evaluate(x, y, 10.0, heading=True)
    assert ev.mean == 180.0 and ev.sigma == 0.0


def test_the_motion_statistics_use_the_same_boundary():
    # errors of exactly +180° and −180° are one error: no variance between them
    t = np.arange(400) / 10.0
    x = 10.0 * np.sin(2 * np.pi * 0.1 * t)
    y = x + np.where(np.arange(t.size) % 2 == 0, 180.0, -180.0)
    ms = uncertainty.motion_statistics(x, y, 10.0, heading=True)
    assert ms.cov_error_motion == pytest.approx(0.0, abs=1e-9)
    assert ms.cov_error_rate == pytest.approx(0.0, abs=1e-9)


def test_a_simulated_heading_error_is_wrapped_the_same_way():
    run = simulate.SimulatedRun(
        t=np.arange(3) / 10.0,
        x=np.array([0.0, 10.0, 350.0]),
        y=np.array([180.0, np.nextafter(190.0, 191.0), 10.0]),
        fs=10.0,
        heading=True,
        sigma_analytic=0.0,
        mean_analytic=0.0,
        parts={},
    )
    e = run.error()
    assert e[0] == 180.0 and e[2] == 20.0
    assert -180.0 < e[1] <= 180.0 and e[1] == pytest.approx(180.0)
