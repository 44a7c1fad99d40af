"""Non-conformance records opened by the control-chart run rules, and their disposition."""

import datetime as dt

import numpy as np
import pytest
from django.core.exceptions import PermissionDenied, ValidationError

from dynerr_web.core.models import AuditEntry
from dynerr_web.insight.stats.filters import StatsFilter
from dynerr_web.insight.stats.models import NonConformance
from dynerr_web.insight.stats.selectors import control_chart
from dynerr_web.insight.stats.services import (
    nonconformance_dispose,
    nonconformances_check,
    nonconformances_from_chart,
)
from dynerr_web.insight.stats.tasks import control_rules_check

from .world import T0, make_user, seed_group

CYCLE = np.array([0.3, -0.4, 1.2, 0.8, -1.1, -0.2])


@pytest.fixture
def runs(world):
    """Two batches of 20: the second's 6th device is 0.2° above a quiet cycle (beyond 3σ,
    see test_control_rules.py), so Western Electric rule 1 fires on it and nothing else."""
    x = 0.35 + 0.01 * np.resize(CYCLE, 40)
    x[25] += 0.2
    first = seed_group(world, x[:20], batch=world.batch("B1"))
    second = seed_group(world, x[20:], batch=world.batch("B2"), start=T0 + dt.timedelta(days=2))
    return first + second


def test_a_firing_rule_opens_one_record_for_the_batch_it_fired_in(world, runs):
    created = nonconformances_from_chart(chart=control_chart(StatsFilter()))
    (nc,) = created
    # truth: the planted point is the 6th device of batch B2
    assert (nc.batch.code, nc.rule, nc.first_run_id) == ("B2", "WE1", runs[25].pk)
    assert [p["run_id"] for p in nc.points] == [runs[25].pk] and nc.points[0]["seq"] == 26
    assert nc.opened_by is None and nc.disposition == "open"
    assert "WE1" in nc.description and "26" in nc.description


def test_checking_again_opens_nothing_new(world, runs):
    chart = control_chart(StatsFilter())
    assert len(nonconformances_from_chart(chart=chart)) == 1
    assert nonconformances_from_chart(chart=chart) == []
    assert nonconformances_check(device_model_id=world.model.pk, profile_id=None) == []
    assert NonConformance.objects.count() == 1


def test_the_task_checks_the_runs_model_and_is_idempotent(world, runs):
    assert control_rules_check(runs[0].pk) == 1
    assert control_rules_check(runs[0].pk) == 0
    assert NonConformance.objects.get().batch.code == "B2"


def test_a_model_without_rules_opens_nothing(world, runs):
    world.model.control_rules = "none"
    world.model.save()
    assert nonconformances_check(device_model_id=world.model.pk, profile_id=None) == []


def test_a_qa_lead_sets_the_disposition_with_reason_and_it_is_audited(world, runs):
    (nc,) = nonconformances_from_chart(chart=control_chart(StatsFilter()))
    lead = make_user("lead", "qa_lead")
    nc = nonconformance_dispose(
        nonconformance=nc, disposition="retest", reason="bench b1 re-levelled", user=lead
    )
    assert (nc.disposition, nc.disposition_by, nc.disposition_reason) == (
        "retest",
        lead,
        "bench b1 re-levelled",
    )
    assert nc.disposition_at is not None
    actions = list(
        AuditEntry.objects.filter(model="stats.nonconformance", object_pk=str(nc.pk))
        .order_by("seq")
        .values_list("action", "actor_id")
    )
    assert actions == [("create", None), ("update", lead.pk)]


def test_only_leads_dispose_and_a_reason_is_required(world, runs):
    (nc,) = nonconformances_from_chart(chart=control_chart(StatsFilter()))
    with pytest.raises(PermissionDenied):
        nonconformance_dispose(
            nonconformance=nc, disposition="scrap", reason="x", user=make_user("mgr", "manager")
        )
    lead = make_user("lead", "qa_lead")
    with pytest.raises(ValidationError) as e:
        nonconformance_dispose(nonconformance=nc, disposition="scrap", reason=" ", user=lead)
    assert e.value.error_dict["disposition_reason"][0].code == "reason_required"
    with pytest.raises(ValidationError) as e:
        nonconformance_dispose(nonconformance=nc, disposition="open", reason="y", user=lead)
    assert e.value.error_dict["disposition"][0].code == "invalid_disposition"


def test_a_run_finishing_opens_the_record_after_the_commit(
    world, django_capture_on_commit_callbacks
):
    x = 0.35 + 0.01 * np.resize(CYCLE, 30)
    x[29] += 0.2  # truth: the last device, beyond 3σ, is the only signal (WE1)
    with django_capture_on_commit_callbacks(execute=True) as callbacks:
        runs = seed_group(world, x[:29], batch=world.batch("B3"))
    assert len(callbacks) == 29 and NonConformance.objects.count() == 0
    with django_capture_on_commit_callbacks(execute=True):  # Celery is eager in tests
        last = world.run(
            world.device(world.batch("B4")), float(x[29]), at=T0 + dt.timedelta(hours=29)
        )
    (nc,) = NonConformance.objects.all()
    assert (nc.batch.code, nc.rule, nc.first_run_id) == ("B4", "WE1", last.pk)
    assert runs[0].pk != last.pk


def test_a_queued_run_does_not_check_the_chart(world, django_capture_on_commit_callbacks):
    with django_capture_on_commit_callbacks(execute=False) as callbacks:
        world.run(world.device(), None, status="queued")
    assert callbacks == []
