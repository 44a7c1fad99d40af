"""The maintained CountingRun rows equal a from-scratch computation after every kind of write."""

import datetime as dt

import pytest

from dynerr_web.certification.models import Certificate
from dynerr_web.insight.stats import maintenance, selectors
from dynerr_web.insight.stats.filters import StatsFilter
from dynerr_web.insight.stats.models import CountingRun
from dynerr_web.testing.benchruns.models import Status

from .world import T0


def _maintained():
    return sorted(CountingRun.objects.values_list(*maintenance.COLUMNS))


def _assert_exact():
    # Truth: the rows recomputed from the runs and certificates (maintenance.computed_rows),
    # and the counting runs of the BenchRun-based selector (an independent query).
    assert _maintained() == maintenance.computed_rows()
    assert {r[0] for r in _maintained()} == set(
        selectors.counting_runs(StatsFilter()).values_list("pk", flat=True)
    )


def test_maintained_rows_follow_runs_certificates_and_devices(world):
    batch, other = world.batch("A"), world.batch("B")
    d1, d2 = world.device(batch), world.device(batch)
    r1 = world.run(d1, 0.30)
    r2 = world.run(d1, 0.40)  # later: deciding
    world.run(d2, 0.20, motion_valid=False)  # does not count
    world.run(d2, None, status=Status.RUNNING)  # not done: does not count
    _assert_exact()
    assert CountingRun.objects.get(run=r2).deciding
    cert = world.certificate(r1, "pass")  # certified beats latest
    _assert_exact()
    assert CountingRun.objects.get(run=r1).deciding
    assert not CountingRun.objects.get(run=r2).deciding
    cert.state, cert.revoked_at, cert.revoke_reason = (
        Certificate.State.REVOKED,
        cert.issued_at,
        "wrong serial",
    )
    cert.save()  # revoked: the latest decides again
    _assert_exact()
    assert CountingRun.objects.get(run=r2).deciding
    invalid = world.run(d2, 0.25, motion_valid=False, at=T0 + dt.timedelta(days=30))
    world.certificate(invalid, "fail")  # an issued certificate makes it count
    _assert_exact()
    assert CountingRun.objects.get(run=invalid).deciding
    running = world.run(d1, None, status=Status.RUNNING, at=T0 + dt.timedelta(days=40))
    running.status, running.sigma_deg, running.mean_deg = Status.DONE, 0.5, 0.0
    running.save()  # analysis finished: counts and decides
    _assert_exact()
    assert CountingRun.objects.get(run=running).deciding
    d1.batch = other
    d1.save()  # the device moved batch
    _assert_exact()
    assert set(CountingRun.objects.filter(device=d1).values_list("batch_id", flat=True)) == {
        other.pk
    }


def test_rebuild_gives_the_maintained_rows(world):
    batch = world.batch("R")
    for i in range(4):
        d = world.device(batch)
        r = world.run(d, 0.2 + 0.05 * i)
        world.run(d, 0.3)
        if i % 2:
            world.certificate(r, "fail")
    before = _maintained()
    assert maintenance.rebuild(chunk=3) == len(before) == 8
    assert _maintained() == before


def _tallies():
    from dynerr_web.insight.stats.models import RunTally

    return sorted(RunTally.objects.values_list(*maintenance.TALLY_COLUMNS))


def _same_tallies(got, want):
    # Counts and min/max exactly; Σσ and Σσ² as SQL SUM gives them, whose order of addition
    # PostgreSQL does not fix (equal up to the last bits of a double).
    assert len(got) == len(want)
    for g, w in zip(got, want, strict=True):
        for name, a, b in zip(maintenance.TALLY_COLUMNS, g, w, strict=True):
            if isinstance(b, float) and name in ("sigma_sum", "sigma_sq_sum"):
                assert a == pytest.approx(b, rel=1e-12), name
            else:
                assert a == b, name


def test_a_deferred_block_writes_once_what_the_saves_one_by_one_would_leave(world):
    """``maintenance.deferred``: nothing is rewritten inside the block, and after it the rows
    and tallies are the from-scratch ones (truth: computed_rows, computed_tallies), as after
    the same writes one by one — the old batch of a device moved out of it included."""
    batch, alone, other = world.batch("A"), world.batch("C"), world.batch("B")
    d1, d2, d3 = world.device(batch), world.device(batch), world.device(alone)
    world.run(d1, 0.30)
    world.run(d3, 0.25)
    before_rows, before_tallies = _maintained(), _tallies()
    with maintenance.deferred():
        r = world.run(d1, 0.40)
        world.run(d2, 0.20)
        world.certificate(r, "pass")
        d3.batch = other
        d3.save()  # moved: batch C's tallies lose its run, batch B's gain it
        world.run(d2, None, status=Status.RUNNING)  # only the runs-by-state tallies move
        assert (_maintained(), _tallies()) == (before_rows, before_tallies)  # not yet
    _assert_exact()
    _same_tallies(_tallies(), sorted(maintenance.computed_tallies()))
    assert alone.pk not in {t[1] for t in _tallies()}
