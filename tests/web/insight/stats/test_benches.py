"""Bench-by-bench comparison and bench σ against sea-trial σ, against numpy."""

import numpy as np
import pytest

from dynerr_web.insight.stats.filters import StatsFilter
from dynerr_web.insight.stats.selectors import bench_comparison, sea_trial_comparison
from dynerr_web.testing.benchruns.models import Status

from .world import seed_group


def test_each_bench_has_the_mean_sd_and_pass_rate_of_all_its_runs(world):
    a = np.array([0.30, 0.32, 0.34, 0.52])
    b = np.array([0.40, 0.45, 0.55])
    runs_a = seed_group(world, a, bench=world.bench)
    seed_group(world, b, bench=world.bench2)
    # A retest on the other bench counts for that bench too (every counting run).
    world.run(runs_a[3].device, 0.41, bench=world.bench2)
    b_all = np.append(b, 0.41)
    rows = {r.bench: r for r in bench_comparison(StatsFilter())}
    assert rows["b1"].runs == 4
    assert rows["b1"].mean_sigma == pytest.approx(a.mean(), rel=1e-12)
    assert rows["b1"].sd_sigma == pytest.approx(a.std(ddof=1), rel=1e-9)
    assert rows["b1"].pass_rate == pytest.approx(3 / 4)  # 0.52 > 0.5
    assert rows["b2"].runs == 4
    assert rows["b2"].mean_sigma == pytest.approx(b_all.mean(), rel=1e-12)
    assert rows["b2"].pass_rate == pytest.approx(3 / 4)  # 0.55 > 0.5
    overall = np.concatenate([a, b_all]).mean()
    assert rows["b2"].delta_pct == pytest.approx(100 * (b_all.mean() / overall - 1), rel=1e-9)


def test_bench_rows_leave_out_runs_that_do_not_count(world):
    runs = seed_group(world, [0.3, 0.3])
    world.run(runs[0].device, 0.9, motion_valid=False)
    world.run(runs[1].device, None, status=Status.FAILED)
    (row,) = bench_comparison(StatsFilter())
    assert (row.runs, row.mean_sigma) == (2, pytest.approx(0.3))


def test_bench_sigma_is_compared_with_the_sea_trial_mean(world):
    sig = [0.30, 0.34, 0.38]
    seed_group(world, sig)
    world.sea_trial(world.model, world.profile, 0.28)
    world.sea_trial(world.model, world.profile, 0.32)
    world.sea_trial(world.model, world.profile, 9.9, status=Status.FAILED)  # not done: ignored
    (row,) = sea_trial_comparison(StatsFilter())
    assert (row.bench_n, row.sea_n) == (3, 2)
    assert row.bench_sigma == pytest.approx(np.mean(sig), rel=1e-12)
    assert row.sea_sigma == pytest.approx(0.30, rel=1e-12)
    assert row.ratio == pytest.approx(np.mean(sig) / 0.30, rel=1e-12)
    assert bench_comparison(StatsFilter())[0].sea_sigma == pytest.approx(0.30)
