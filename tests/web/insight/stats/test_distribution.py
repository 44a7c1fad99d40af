"""σ histogram (binned in SQL) and per-batch boxes against numpy."""

import math

import numpy as np
import pytest

from dynerr_web.insight.stats.filters import StatsFilter
from dynerr_web.insight.stats.selectors import batch_boxes, histogram, nice_bin_width

from .world import seed_group


def test_histogram_counts_match_numpy_on_the_same_edges(world):
    sig = np.random.default_rng(5).normal(0.4, 0.06, 120).clip(0.05)
    seed_group(world, sig)
    h = histogram(StatsFilter(), bins=25)
    counts, _ = np.histogram(sig, bins=np.asarray(h.edges))
    assert list(h.counts) == counts.tolist()
    assert h.n == 120
    # Passed + failed per bin against the σ limit 0.5 of the world's tolerance.
    passed, _ = np.histogram(sig[sig <= 0.5], bins=np.asarray(h.edges))
    assert list(h.passed) == passed.tolist()
    assert [c - p for c, p in zip(h.counts, h.passed, strict=True)] == list(h.failed)


def test_histogram_bins_are_round_and_reach_the_limit(world):
    seed_group(world, [0.21, 0.23, 0.26, 0.30])
    h = histogram(StatsFilter(), bins=20)
    # The SQL picks the width by the rule nice_bin_width states: (0.5 − 0.21)/20 → 0.02.
    assert h.width == pytest.approx(0.02) == nice_bin_width(0.21, 0.5, 20)
    mantissa = h.width / 10 ** math.floor(math.log10(h.width))
    assert round(mantissa, 9) in {1.0, 2.0, 2.5, 5.0}
    assert h.edges[0] <= 0.21 < h.edges[1]
    assert h.edges[-1] > 0.5  # the σ limit is inside the drawn range
    assert all(
        e % h.width == pytest.approx(0, abs=1e-9) or e % h.width == pytest.approx(h.width, abs=1e-9)
        for e in h.edges
    )


def test_a_sigma_on_a_bin_edge_goes_to_the_bin_above(world):
    # 0.3 and 0.4 are edges for a 0.02 or 0.05 width; numpy puts an edge value in the bin
    # that starts there (0.3/0.02 is 14.999… in binary: the SQL floor must not lose it).
    seed_group(world, [0.2, 0.3, 0.4, 0.45])
    h = histogram(StatsFilter(), bins=10)
    counts, _ = np.histogram([0.2, 0.3, 0.4, 0.45], bins=np.asarray(h.edges))
    assert list(h.counts) == counts.tolist()


@pytest.mark.parametrize(
    ("lo", "hi", "bins", "width"),
    [
        (0.0, 1.0, 10, 0.1),
        (0.21, 0.5, 20, 0.02),
        (0.0, 3.0, 30, 0.1),
        (1.0, 1.0, 10, 0.1),
        (0.0, 0.6, 30, 0.02),
        (0.0, 7.0, 30, 0.25),
    ],
)
def test_nice_bin_width_rounds_up_to_one_two_or_five(lo, hi, bins, width):
    # Hand-computed: span/bins rounded up to 1, 2, 2.5 or 5 × 10^k.
    assert nice_bin_width(lo, hi, bins) == pytest.approx(width)


def test_boxes_are_numpy_quartiles_per_batch(world):
    rng = np.random.default_rng(9)
    data = {}
    for k in range(3):
        b = world.batch(f"B{k}")
        v = rng.normal(0.3 + 0.02 * k, 0.03, 15)
        v[0] = 0.49 if k == 1 else v[0]  # an outlier beyond the upper fence
        data[b.code] = v
        seed_group(world, v, batch=b)
    boxes = {b.batch: b for b in batch_boxes(StatsFilter())}
    assert set(boxes) == set(data)
    for code, v in data.items():
        q1, med, q3 = np.percentile(v, [25, 50, 75])
        iqr = q3 - q1
        b = boxes[code]
        assert (b.q1, b.median, b.q3) == pytest.approx((q1, med, q3), rel=1e-12)
        assert b.upper_whisker == pytest.approx(v[v <= q3 + 1.5 * iqr].max(), rel=1e-12)
        assert b.lower_whisker == pytest.approx(v[v >= q1 - 1.5 * iqr].min(), rel=1e-12)
        assert (b.minimum, b.maximum, b.n) == (v.min(), v.max(), 15)
    assert boxes["B1"].upper_whisker < 0.49 == boxes["B1"].maximum


def test_boxes_keep_the_most_recently_tested_batches(world):
    for k in range(4):
        seed_group(world, [0.3, 0.31], batch=world.batch(f"L{k}"))  # tested in order L0…L3
    codes = [b.batch for b in batch_boxes(StatsFilter(), batches=2)]
    assert codes == ["L2", "L3"]


def test_the_focus_is_the_filtered_model_and_profile(world):
    seed_group(world, [0.3, 0.32, 0.34])
    seed_group(world, [1.0, 1.1], batch=world.batch("C", model=world.model2))
    h = histogram(StatsFilter(device_model=world.model2.pk, profile=world.profile.pk))
    assert h.group.device_model_id == world.model2.pk
    assert h.n == 2
    assert histogram(StatsFilter()).n == 3  # the largest group by default
