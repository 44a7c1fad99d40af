"""Recovery in minutes: a run whose worker stopped writing its heartbeat is shown as stalled
and re-queued by the sweep after DYNERR_STALE_RUN_SECONDS; a live one is left alone; a queued
run is re-sent at most once per DYNERR_QUEUED_RESEND_SECONDS. (The same with a real worker,
Redis and PostgreSQL: tests/services/test_fault_recovery.py.)"""

from __future__ import annotations

import datetime as dt
import time

import pytest
from django.conf import settings
from django.urls import reverse
from django.utils import timezone

from dynerr_web import celery
from dynerr_web.core import jobs, roles
from dynerr_web.testing.benchruns import services
from dynerr_web.testing.benchruns.models import BenchRun, Status
from tests.web import factories as F

pytestmark = pytest.mark.django_db


def _ago(seconds: float):
    return timezone.now() - dt.timedelta(seconds=seconds)


@pytest.fixture
def program():
    return F.make_program()


def test_the_shipped_settings_recover_within_two_minutes():
    # A lost worker is found after the stale time plus at most one sweep period.
    assert settings.DYNERR_STALE_RUN_SECONDS + settings.DYNERR_SWEEP_SECONDS <= 120
    assert settings.DYNERR_STALE_RUN_SECONDS >= 3 * settings.DYNERR_HEARTBEAT_SECONDS
    assert (
        settings.CELERY_BEAT_SCHEDULE["requeue-stale-runs"]["schedule"]
        == settings.DYNERR_SWEEP_SECONDS
    )


def test_the_redis_visibility_timeout_outlasts_the_task_time_limit(monkeypatch):
    import importlib

    import dynerr_web.settings as mod

    monkeypatch.setenv("CELERY_BROKER_URL", "redis://127.0.0.1:6399/0")
    try:
        fresh = importlib.reload(mod)
        assert (
            fresh.CELERY_BROKER_TRANSPORT_OPTIONS["visibility_timeout"]
            > fresh.CELERY_TASK_TIME_LIMIT
        )
    finally:
        monkeypatch.delenv("CELERY_BROKER_URL")
        importlib.reload(mod)


def test_a_run_without_a_heartbeat_is_stalled_shown_and_requeued(
    program, client, django_capture_on_commit_callbacks
):
    sim = F.simulated_run(program=program)
    run, _ = F.make_run(program=program, sim=sim)
    BenchRun.objects.filter(pk=run.pk).update(
        status=Status.RUNNING, attempts=1, started_at=_ago(600), heartbeat_at=_ago(90)
    )
    run.refresh_from_db()
    assert run.stalled == "worker_lost"
    client.force_login(F.make_user(role=roles.MANAGER))
    page = client.get(reverse("benchruns:run_detail", args=[run.pk])).content.decode()
    assert 'data-stalled="worker_lost"' in page and "put back in the queue" in page
    listing = client.get(reverse("benchruns:run_list")).content.decode()
    assert 'data-stalled="worker_lost"' in listing
    live = client.get(reverse("benchruns:run_status", args=[run.pk])).json()
    assert live["stalled"] == "worker_lost" and "re-queued automatically" in live["message"]
    with django_capture_on_commit_callbacks(execute=True):
        assert services.bench_run_requeue_stale() == 1
    run.refresh_from_db()
    assert run.status == Status.DONE and run.attempts == 2 and run.stalled == ""
    # Reference: the simulator's analytic σ.
    assert run.sigma_deg == pytest.approx(sim.sigma_analytic, rel=0.05)


def test_a_run_with_a_fresh_heartbeat_is_left_to_its_worker(program):
    run, _ = F.make_run(program=program)
    # Started long ago (a long analysis) but its worker wrote a heartbeat 5 s ago.
    BenchRun.objects.filter(pk=run.pk).update(
        status=Status.RUNNING, attempts=1, started_at=_ago(3600), heartbeat_at=_ago(5)
    )
    assert services.bench_run_requeue_stale() == 0
    run.refresh_from_db()
    assert run.status == Status.RUNNING and run.stalled == ""


def test_a_queued_run_is_resent_once_per_period(program, monkeypatch):
    run, _ = F.make_run(program=program)
    sent = []
    monkeypatch.setattr(jobs, "send_task_on_commit", lambda *a: sent.append(a))
    assert services.bench_run_requeue_stale() == 0  # just queued: its message is on its way
    BenchRun.objects.filter(pk=run.pk).update(queued_at=_ago(300))
    run.refresh_from_db()
    assert run.stalled == "not_picked_up"
    assert services.bench_run_requeue_stale() == 1
    assert services.bench_run_requeue_stale() == 0  # the queue time was reset by the re-send
    assert sent == [("benchruns.analyse_run", run.pk)]


@pytest.mark.django_db(transaction=True)
def test_the_heartbeat_thread_beats_while_the_analysis_runs(program, settings):
    settings.CELERY_TASK_ALWAYS_EAGER = False  # as in a worker
    run, _ = F.make_run(program=program)
    BenchRun.objects.filter(pk=run.pk).update(status=Status.RUNNING, heartbeat_at=_ago(600))
    # Polled until the thread has beaten (a few ms when idle), with a deadline for a loaded
    # machine: the verdict is "it beats", never "it beat within half a second".
    with services.heartbeat(BenchRun, run.pk, interval_s=0.05):
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            run.refresh_from_db()
            if (timezone.now() - run.heartbeat_at).total_seconds() < 300:
                break
            time.sleep(0.05)
    run.refresh_from_db()
    assert (timezone.now() - run.heartbeat_at).total_seconds() < 300, "no heartbeat"


def test_the_workers_own_sweep_is_a_worker_step_and_never_raises(monkeypatch):
    assert celery.StaleWorkSweep in celery.app.steps["worker"]

    def boom(**kw):
        raise RuntimeError("database away")

    monkeypatch.setattr(jobs, "requeue_stale_jobs", boom)
    assert celery.sweep_stale_work() == 0
