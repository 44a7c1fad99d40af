"""Reads: constant query counts, filters, and the sea-trial σ shown beside a bench result."""

from __future__ import annotations

import datetime as dt

import pytest

from dynerr_web.testing.benchruns import selectors
from dynerr_web.testing.benchruns.models import Status
from dynerr_web.testing.seatrials.models import SeaTrialReference
from dynerr_web.testing.seatrials.selectors import sea_trial_for
from tests.web import factories as F

pytestmark = pytest.mark.django_db


@pytest.fixture
def three_runs(django_capture_on_commit_callbacks):
    program = F.make_program(duration_s=300)
    with django_capture_on_commit_callbacks(execute=True):
        runs = [
            F.make_run(program=program, sim=F.simulated_run(program=program, seed=s))[0]
            for s in (1, 2, 3)
        ]
    return program, runs


def test_the_run_list_is_one_query_whatever_its_length(three_runs, django_assert_num_queries):
    with django_assert_num_queries(1):
        rows = [
            (
                r.device.serial,
                r.device.device_model.device_type.kind,
                r.bench.code,
                r.program.code,
                r.operator.username,
                r.result.sigma_deg,
            )
            for r in selectors.bench_run_list()
        ]
    assert len(rows) == 3


def test_the_run_list_filters(three_runs):
    _, runs = three_runs
    assert selectors.bench_run_list(filters={"device": runs[0].device_id}).count() == 1
    assert selectors.bench_run_list(filters={"status": Status.DONE}).count() == 3
    assert selectors.bench_run_list(filters={"status": Status.FAILED}).count() == 0
    today = runs[0].tested_at.date()
    assert selectors.bench_run_list(filters={"tested_from": today.isoformat()}).count() == 3
    assert (
        selectors.bench_run_list(
            filters={"tested_to": (today - dt.timedelta(days=1)).isoformat()}
        ).count()
        == 0
    )
    assert selectors.bench_run_list(filters={"motion_valid": "true"}).count() == 3
    mine = selectors.bench_run_list(user=runs[1].operator, filters={"mine": True})
    assert list(mine) == [runs[1]]


def test_the_sea_trial_for_a_model_and_profile_prefers_the_exact_profile(three_runs):
    program, runs = three_runs
    model = runs[0].device.device_model
    profile = program.profile

    def trial(name, prof, status=Status.DONE):
        return SeaTrialReference.objects.create(
            name=name,
            device_model=model,
            vessel="v",
            axis="roll",
            reference_instrument="INS",
            trial_date=dt.date(2025, 1, 1),
            profile=prof,
            status=status,
            sigma_deg=0.28,
        )

    assert sea_trial_for(device_model=model, profile=profile) is None
    trial("queued", profile, status=Status.QUEUED)
    other = trial("other profile", F.make_profile())
    assert sea_trial_for(device_model=model, profile=profile) is None
    exact = trial("exact", profile)
    assert sea_trial_for(device_model=model, profile=profile) == exact
    assert sea_trial_for(device_model=model, profile=other.profile) == other
