"""Devices tested / passed / failed / pending and the pass rate, against a hand-counted set."""

import datetime as dt

import pytest

from dynerr_web.certification.models import Certificate
from dynerr_web.insight.stats.filters import StatsFilter
from dynerr_web.insight.stats.selectors import deciding_runs, summary
from dynerr_web.testing.benchruns.models import Method, Status

from .world import T0


@pytest.fixture
def mixed(world):
    """Thirteen devices whose verdicts are known by construction (see each line)."""
    w = world
    a = w.batch("A")
    b = w.batch("B", model=w.model2)
    d = {f"d{i}": w.device(a) for i in range(1, 11)}
    e = {f"e{i}": w.device(b) for i in range(1, 4)}
    w.run(d["d1"], 0.30)  # pass
    w.run(d["d2"], 0.70)
    w.run(d["d2"], 0.40, bench=w.bench2)  # latest 0.40: pass
    w.run(d["d3"], 0.45)
    w.run(d["d3"], 0.60)  # latest 0.60: fail
    w.run(d["d4"], 0.20, motion_valid=False)  # invalid motion: not counted
    w.run(d["d4"], None, status=Status.QUEUED)  # → pending
    # d5: never run → pending
    cert_run = w.run(d["d6"], 0.80)
    w.certificate(cert_run, "conditional_pass")  # certified run decides: pass
    w.run(d["d6"], 0.90)  # later, but not certified
    r7 = w.run(d["d7"], 0.30)
    w.certificate(r7, "fail", state=Certificate.State.REVOKED)  # revoked: ignored → pass
    r8 = w.run(d["d8"], 0.30)
    w.certificate(r8, "fail")  # issued fail beats σ: fail
    w.run(d["d9"], None, method=Method.DETERMINISTIC)  # not spectral → pending
    w.run(d["d10"], None, status=Status.FAILED)  # analysis failed → pending
    w.run(e["e1"], 1.0, mean=0.2)  # pass
    w.run(e["e2"], 1.0, mean=-0.7)  # |mean| > 0.5: fail
    w.run(e["e3"], 1.5, profile=w.profile2)  # no tolerance for profile2
    return w, d, e


def test_it_counts_devices_by_verdict(mixed):
    s = summary(StatsFilter())
    # Hand count from the fixture: 13 devices, d4 d5 d9 d10 pending.
    assert (s.devices, s.tested, s.pending) == (13, 9, 4)
    assert (s.passed, s.failed, s.no_tolerance) == (5, 3, 1)
    assert s.pass_rate == pytest.approx(5 / 8, abs=1e-12)


def test_it_uses_the_certified_run_and_otherwise_the_latest(mixed):
    _w, d, _e = mixed
    sigmas = dict(deciding_runs(StatsFilter()).values_list("device__serial", "sigma_deg"))
    assert sigmas[d["d2"].serial] == 0.40
    assert sigmas[d["d3"].serial] == 0.60
    assert sigmas[d["d6"].serial] == 0.80  # certified, although 0.90 came later
    assert d["d4"].serial not in sigmas


def test_it_counts_runs_by_state(mixed):
    s = summary(StatsFilter())
    # 16 runs made (one per w.run line); d4's invalid one is done but excluded, d4's queued
    # one in progress, d9's deterministic and d10's failed ones do not count: 12 count.
    assert s.runs.total == 16
    assert s.runs.excluded == 1
    assert s.runs.in_progress == 1
    assert s.runs.failed_analysis == 1
    assert s.runs.counting == 12


def test_it_groups_by_model_and_profile(mixed):
    w, _d, _e = mixed
    groups = {g.key: g for g in summary(StatsFilter()).groups}
    g = groups[(w.model.pk, w.profile.pk)]
    assert (g.n, g.passed, g.failed) == (6, 4, 2)
    assert g.sigma_limit == 0.5
    assert groups[(w.model2.pk, w.profile2.pk)].no_tolerance == 1


def test_a_bench_filter_changes_which_run_decides(mixed):
    w, _d, _e = mixed
    s = summary(StatsFilter(device_model=w.model.pk, bench=w.bench.pk))
    # On bench b1 only, d2's deciding run is its 0.70 (fail); d4 has runs on b1 (pending);
    # d5 has none and leaves the population. d1 d6 d7 pass; d2 d3 d8 fail.
    assert (s.devices, s.tested, s.pending) == (9, 6, 3)
    assert (s.passed, s.failed) == (3, 3)


def test_a_date_filter_keeps_whole_days(mixed):
    w, d, _e = mixed
    run = w.run(d["d5"], 0.1, at=T0 + dt.timedelta(days=30, hours=23, minutes=59))
    day = run.tested_at.date()
    s = summary(StatsFilter(date_from=day, date_to=day))
    assert (s.devices, s.tested, s.passed) == (1, 1, 1)
    assert summary(StatsFilter(date_to=day - dt.timedelta(days=1))).tested == 9


def test_a_tolerance_factor_applies_to_k_sigma(world):
    w = world
    w.tolerance.sigma_factor = 2.0  # limit 0.5 on 2σ: σ ≤ 0.25 passes
    w.tolerance.save()
    a = w.batch("K")
    w.run(w.device(a), 0.24)
    w.run(w.device(a), 0.26)
    s = summary(StatsFilter())
    assert (s.passed, s.failed) == (1, 1)
