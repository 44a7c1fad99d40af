"""Friction error from the card's records and the speed correction from a steady-course pair.

Truths: the simulated card (:func:`card_friction_record`) comes to rest ``sign(D)·f`` from
where it started, f given (ISO 25862 4.5.3); the simulated gyro leaves ``share·δ`` of the
speed error ``δ = V cos C/(15.7 cos φ)`` (ISO 22090-1 6.9), share given; the friction's U
against the standard errors of the means computed here by plain loops.
"""

import math

import numpy as np
import pytest

from analysis.simulate_typetests import card_friction_record, steady_course_gyro
from analysis.typetests import TypeTestError, friction_from_releases, speed_correction

FS = 20.0


def _sides(f=0.25, noise=0.0, heading=350.0, rest_before_s=20.0):
    return [
        card_friction_record(
            260.0,
            FS,
            deflection_deg=d,
            friction_deg=f,
            heading_deg=heading,
            noise_deg=noise,
            rest_before_s=rest_before_s,
            seed=s,
        )[1]
        for d, s in ((90.0, 1), (-90.0, 2))
    ]


def test_friction_is_the_simulated_rest_short_of_the_original_across_north():
    # heading 350°: the card crosses north on the +90° side; the rest is f short of 350°
    fr = friction_from_releases(_sides(f=0.25), FS, field_ut=10.0)
    assert fr.returns_deg[0] == pytest.approx(0.25, abs=1e-3)
    assert fr.returns_deg[1] == pytest.approx(-0.25, abs=1e-3)
    assert fr.friction_error_deg == pytest.approx(0.25, abs=1e-3)
    assert fr.check.limit == pytest.approx(3.0 / 10.0)  # (3/H)°, class A
    assert fr.verdict == "pass"
    fb = friction_from_releases(_sides(f=0.25), FS, field_ut=10.0, preset="iso25862-b")
    assert fb.check.limit == pytest.approx(0.9)


def test_friction_beyond_the_limit_fails():
    fr = friction_from_releases(_sides(f=0.5), FS, field_ut=10.0)
    assert fr.friction_error_deg == pytest.approx(0.5, abs=2e-3) and fr.verdict == "fail"


def test_friction_U_is_twice_the_largest_side_of_the_two_means_standard_errors():
    recs = _sides(f=0.1, noise=0.02)
    fr = friction_from_releases(recs, FS, field_ut=18.0)
    worst = 0.0
    for h in recs:
        h = np.unwrap(np.asarray(h), period=360.0)
        start = next(i for i in range(h.size) if abs(h[i] - h[0]) > 5.0)
        pre = h[: start - math.ceil(FS)]
        tail = h[-max(3, h.size // 10) :]
        s2 = 0.0
        for seg in (pre, tail):
            m = sum(seg) / len(seg)
            var = sum((v - m) ** 2 for v in seg) / (len(seg) - 1)
            s2 += var / len(seg)
        worst = max(worst, s2)
    assert pytest.approx(2 * math.sqrt(worst), rel=1e-9) == fr.check.U


@pytest.mark.parametrize(
    ("records", "code"),
    [
        (lambda: _sides()[:1], "too_few_releases"),
        (lambda: _sides(rest_before_s=2.0), "no_original"),
        # a record that starts deflected (held) holds no original position
        (lambda: [r[int(30 * FS) :] for r in _sides()], "no_original"),
    ],
)
def test_friction_refuses_records_it_cannot_use(records, code):
    with pytest.raises(TypeTestError) as exc:
        friction_from_releases(records(), FS, field_ut=18.0)
    assert exc.value.code == code


def test_the_speed_correction_leaves_the_simulated_share():
    for course, share in ((0.0, 0.05), (30.0, 0.2), (180.0, 0.0)):
        _t, x, y = steady_course_gyro(
            1200.0, 1.0, course_deg=course, speed_kn=20.0, latitude_deg=60.0,
            remaining_share=share,
        )  # fmt: skip
        delta = 20.0 * math.cos(math.radians(course)) / (15.7 * math.cos(math.radians(60.0)))
        sc = speed_correction(x, y, speed_kn=20.0, course_deg=course, latitude_deg=60.0)
        assert sc.formula_deg == pytest.approx(delta, rel=1e-12)
        assert sc.residual_deg == pytest.approx(share * delta, abs=1e-9)
        # uncorrected output: the formula applied here leaves (share − 1)·δ
        raw = speed_correction(
            x, y, speed_kn=20.0, course_deg=course, latitude_deg=60.0, corrected=False
        )
        assert raw.residual_deg == pytest.approx((share - 1) * delta, abs=1e-9)
