"""The batch table's max σ and mean σ and the box plot of σ per batch come from the same
numbers (issue 17 item 5): with random σ, every batch row has max ≥ mean, and the box the
plot draws for a batch reaches exactly the batch row's max σ (plotly labels the upper whisker
"max" on hover; it was a Tukey fence, below the mean when an outlier was left out).

Truth: numpy over the deciding runs' σ as the test made them.
"""

from __future__ import annotations

import numpy as np
import pytest

from dynerr_web.insight.stats.filters import StatsFilter
from dynerr_web.insight.stats.plots import dashboard_plot_data
from dynerr_web.insight.stats.selectors import dashboard


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_max_is_at_least_the_mean_and_the_boxes_reach_the_batch_max(world, seed):
    w = world
    rng = np.random.default_rng(seed)
    truth: dict[str, list[float]] = {}
    for b in range(5):
        batch = w.batch(f"B{seed}{b}")
        sigmas = truth.setdefault(batch.code, [])
        for _ in range(int(rng.integers(4, 9))):
            d = w.device(batch)
            # Skewed σ with an occasional outlier, the case where a Tukey fence lay below
            # the mean; the device's latest run decides.
            s = [float(v) for v in rng.lognormal(-1.4, 0.5, size=int(rng.integers(1, 3)))]
            if rng.random() < 0.2:
                s[-1] *= 4.0
            for v in s:
                w.run(d, round(v, 6))
            sigmas.append(round(s[-1], 6))
    dash = dashboard(StatsFilter())
    rows = {r.batch: r for r in dash.batches}
    assert set(rows) == set(truth)
    for code, sigmas in truth.items():
        r = rows[code]
        assert r.max_sigma >= r.mean_sigma
        assert r.max_sigma == pytest.approx(max(sigmas), rel=1e-12)
        assert r.mean_sigma == pytest.approx(float(np.mean(sigmas)), rel=1e-12)
    boxes = {b["batch"]: b for b in dashboard_plot_data(dash)["boxes"]}
    assert boxes  # one model and profile: every batch is in the focus group
    for code, box in boxes.items():
        r = rows[code]
        assert box["upper"] == pytest.approx(r.max_sigma, rel=1e-12)
        assert box["lower"] == pytest.approx(min(truth[code]), rel=1e-12)
        assert box["mean"] == pytest.approx(r.mean_sigma, rel=1e-12)
        assert box["upper"] >= box["mean"] >= box["lower"]
