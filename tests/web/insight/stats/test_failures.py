"""Failed devices classified by cause from the stored band split (analysis.spectral bands)."""

import pytest

from dynerr_web.insight.stats.filters import StatsFilter
from dynerr_web.insight.stats.selectors import failure_categories

from .world import seed_group


def test_failures_are_classified_by_the_dominant_band_outside_the_motion_band(world):
    b = world.batch("F")
    d = [world.device(b) for _ in range(7)]
    world.run(d[0], 0.60, band_split=(0.50, 0.40, 0.10))  # drift ≥ 20 %
    world.run(d[1], 0.70, band_split=(0.30, 0.40, 0.30))  # drift ≥ 20 % and ≥ noise
    world.run(
        d[2],
        0.80,
        band_split=(0.10, 0.50, 0.40),
        findings=["High-frequency noise holds 40% of the error variance."],
    )
    world.run(d[3], 0.65, band_split=(0.05, 0.90, 0.05))  # the motion band
    world.run(d[4], 0.90)  # no result: unclassified
    world.run(d[5], 0.30, band_split=(0.50, 0.40, 0.10))  # passes: not a failure
    e = world.device(world.batch("M", model=world.model2))
    world.run(e, 1.0, mean=0.8, band_split=(0.6, 0.3, 0.1))  # σ ok, |mean| > 0.5: mean
    cats = {c.key: c for c in failure_categories(StatsFilter())}
    assert {k: c.n for k, c in cats.items()} == {
        "drift": 2,
        "noise": 1,
        "motion": 1,
        "unclassified": 1,
        "mean": 1,
    }
    assert cats["drift"].mean_sigma == pytest.approx(0.65)
    assert cats["drift"].example_sigma == 0.70  # the worst of its kind
    assert cats["noise"].example_findings == (
        "High-frequency noise holds 40% of the error variance.",
    )
    assert cats["noise"].example_serial == d[2].serial
    assert sum(c.share for c in cats.values()) == pytest.approx(1.0)
    assert failure_categories(StatsFilter())[0].key == "drift"  # most frequent first


def test_only_the_deciding_run_is_classified(world):
    (run,) = seed_group(world, [0.9])
    world.run(run.device, 0.3)  # the retest passes: no failure left
    assert failure_categories(StatsFilter()) == ()
