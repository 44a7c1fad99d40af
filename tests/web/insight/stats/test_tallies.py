"""The maintained RunTally rows equal a from-scratch computation after every kind of write, and
the figures read from them equal those a scan of the runs gives."""

import datetime as dt
from unittest import mock

import pytest

from dynerr_web.certification.models import Certificate, Tolerance
from dynerr_web.insight.stats import maintenance, selectors
from dynerr_web.insight.stats.filters import StatsFilter
from dynerr_web.insight.stats.models import CountingRun, RunTally
from dynerr_web.testing.benchruns.models import BenchRun, Status

from .world import T0


def _maintained():
    return sorted(
        RunTally.objects.values_list(*maintenance.TALLY_COLUMNS), key=maintenance._tally_key
    )


def _filters(world):
    batches = sorted({b for b in RunTally.objects.values_list("batch_id", flat=True) if b})
    return [
        StatsFilter(),
        StatsFilter(device_model=world.model.pk),
        StatsFilter(device_model=world.model2.pk),
        StatsFilter(profile=world.profile.pk),
        StatsFilter(profile=world.profile2.pk),
        StatsFilter(bench=world.bench2.pk),
        StatsFilter(device_model=world.model.pk, profile=world.profile.pk),
        *(StatsFilter(batch=b) for b in batches[:3]),
    ]


def _scanned(f):
    """The per-bench rows and run counts computed from the runs (tallies not used)."""
    with mock.patch.object(selectors.statement, "_tallied", lambda f: False):
        return selectors.bench_comparison(f), selectors.summary(f).runs


def _bench_figures(rows):
    return [(b.device_model_id, b.profile_id, b.bench_id, b.runs, b.passed, b.failed) for b in rows]


def _assert_exact(world):
    assert _maintained() == maintenance.computed_tallies()
    for f in _filters(world):
        assert selectors.statement._tallied(f)
        benches, runs = selectors.bench_comparison(f), selectors.summary(f).runs
        scan_benches, scan_runs = _scanned(f)
        assert runs == scan_runs, f
        assert _bench_figures(benches) == _bench_figures(scan_benches), f
        for b, s in zip(benches, scan_benches, strict=True):
            # Sums of σ added per batch first: equal up to the last bits of a double.
            for name in ("mean_sigma", "sd_sigma", "delta_pct"):
                got, want = getattr(b, name), getattr(s, name)
                assert (got is None) == (want is None), (f, name)
                if want is not None:
                    assert got == pytest.approx(want, rel=1e-9, abs=1e-12), (f, name)


def test_tallies_follow_runs_certificates_devices_and_tolerances(world):
    batch, other = world.batch("A"), world.batch("B", model=world.model2)
    d1, d2, d3 = world.device(batch), world.device(batch), world.device(other)
    loose = world.device(None)  # a device without a batch
    r1 = world.run(d1, 0.30)
    world.run(d1, 0.60, bench=world.bench2)  # over the limit: fails
    world.run(d2, 0.20, motion_valid=False)  # excluded
    world.run(d2, None, status=Status.RUNNING)  # in progress
    world.run(d2, None, status=Status.FAILED)  # analysis failed
    world.run(d3, 1.5, mean=0.7, profile=world.profile)  # mean over its limit
    world.run(d3, 1.0, profile=world.profile2)  # no tolerance
    world.run(loose, 0.25, profile=world.profile2)
    world.run(loose, 0.35, bench=world.bench2, at=T0 + dt.timedelta(days=2))
    _assert_exact(world)
    assert RunTally.objects.filter(batch=None).exists()

    cert = world.certificate(r1, "fail")  # the certificate's verdict, not σ's
    _assert_exact(world)
    cert.state, cert.revoked_at, cert.revoke_reason = (
        Certificate.State.REVOKED,
        cert.issued_at,
        "wrong serial",
    )
    cert.save()  # revoked: σ against the tolerance again
    _assert_exact(world)
    invalid = world.run(d2, 0.28, motion_valid=False, at=T0 + dt.timedelta(days=30))
    world.certificate(invalid, "pass")  # an issued certificate makes it count
    _assert_exact(world)

    running = BenchRun.objects.get(device=d2, status=Status.RUNNING)
    running.status, running.sigma_deg, running.mean_deg = Status.DONE, 0.45, 0.0
    running.save()  # analysis finished: now counts
    _assert_exact(world)
    # a deleted run leaves the tallies (one still analysing: a finished run's result is
    # protected, so a finished run is never deleted)
    extra = world.run(d3, None, status=Status.RUNNING, profile=world.profile)
    _assert_exact(world)
    extra.delete()
    _assert_exact(world)

    d1.batch = other
    d1.save()  # moved batch: both batches rewritten
    _assert_exact(world)
    d2.device_model = world.model2
    d2.save()  # another model: other tolerances apply
    _assert_exact(world)
    loose.batch = batch
    loose.save()  # from no batch into one
    _assert_exact(world)
    assert not RunTally.objects.filter(batch=None).exists()

    tighter = Tolerance.objects.create(
        device_model=world.model,
        profile=world.profile,
        name="IN-1 roll, tighter",
        sigma_limit_deg=0.26,
    )
    _assert_exact(world)  # the newest tolerance decides
    tighter.sigma_factor = 0.5
    tighter.save()
    _assert_exact(world)
    tighter.active = False
    tighter.save()  # inactive: the older one again
    _assert_exact(world)
    Tolerance.objects.create(
        device_model=world.model2, profile=world.profile2, name="MC-2 roll 6", sigma_limit_deg=1.1
    )
    _assert_exact(world)  # no tolerance → a verdict
    tighter.delete()
    _assert_exact(world)


def test_rebuild_gives_the_maintained_tallies(world):
    batch = world.batch("R")
    for i in range(4):
        d = world.device(batch)
        r = world.run(d, 0.2 + 0.05 * i, bench=world.bench2 if i % 2 else None)
        world.run(d, 0.3, status=Status.FAILED if i == 3 else Status.DONE)
        if i % 2:
            world.certificate(r, "fail")
    world.run(world.device(None), 0.4)
    before = _maintained()
    assert len(before) == 3
    RunTally.objects.all().delete()
    assert maintenance.rebuild_tallies(chunk=1) == 3
    assert _maintained() == before
    maintenance.rebuild(chunk=2)
    assert _maintained() == before


def test_an_operator_or_date_filter_reads_the_runs(world):
    batch = world.batch("F")
    world.run(world.device(batch), 0.3, operator=world.operator2)
    world.run(world.device(batch), 0.4)
    for f in (
        StatsFilter(operator=world.operator2.pk),
        StatsFilter(date_from=T0.date()),
        StatsFilter(date_to=T0.date()),
    ):
        assert not selectors.statement._tallied(f)
    assert selectors.summary(StatsFilter(operator=world.operator2.pk)).runs.total == 1
    assert selectors.summary(StatsFilter()).runs.total == 2


def _counting_rows_exact():
    maintained = sorted(CountingRun.objects.values_list(*maintenance.COLUMNS))
    assert maintained == sorted(maintenance.computed_rows())


def test_a_run_that_counts_where_it_did_rewrites_no_tally(world, monkeypatch):
    # queued and running are both "in progress": that step (every run's first in the worker)
    # and a save that changes nothing the tallies hold recompute nothing; a step to another
    # column does, and after each the maintained rows are those of a scan.
    d = world.device(world.batch("A"))
    world.run(d, 0.30)
    calls: list = []
    real = maintenance.computed_tallies

    def counted(scope=None):
        if scope is not None:  # None: the from-scratch scan of _assert_exact
            calls.append(scope)
        return real(scope)

    monkeypatch.setattr(maintenance, "computed_tallies", counted)
    run = world.run(d, None, status=Status.QUEUED)
    assert len(calls) == 1  # a new run counts
    calls.clear()
    run.status = Status.RUNNING
    run.save()
    run.error = "retry"
    run.save()
    assert calls == []
    _assert_exact(world)
    run.status = Status.FAILED
    run.save()
    assert len(calls) == 1
    _assert_exact(world)
    calls.clear()
    run.profile = world.profile2  # the same column in another tally row
    run.save()
    assert len(calls) == 1
    _assert_exact(world)


def test_a_run_not_done_before_or_after_its_save_rewrites_only_the_tallies(world, monkeypatch):
    d = world.device(world.batch("A"))
    done = world.run(d, 0.30)
    calls: list = []
    real = maintenance.computed_rows

    def counted(device_ids=None):
        calls.append(device_ids)
        return real(device_ids)

    monkeypatch.setattr(maintenance, "computed_rows", counted)
    run = world.run(d, None, status=Status.QUEUED)
    for state in (Status.RUNNING, Status.FAILED):
        run.status = state
        run.save()
        _assert_exact(world)  # the runs by state follow
    assert calls == []  # no counting row was recomputed for a run that never counted
    _counting_rows_exact()

    run.status, run.sigma_deg, run.mean_deg = Status.DONE, 0.40, 0.0
    run.save()  # done: now it counts and decides the device
    assert calls, "a run that became done must rewrite its device's counting rows"
    _counting_rows_exact()
    _assert_exact(world)

    calls.clear()
    done.status = Status.QUEUED  # a finished run sent back: its counting row goes
    done.save()
    assert calls
    _counting_rows_exact()
    _assert_exact(world)
