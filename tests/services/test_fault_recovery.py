"""Faults of the environment, on the real PostgreSQL, a Redis of the test's own and real
workers: nothing uploaded is lost, and stuck work is finished within minutes.

(a) the broker down during an upload: the file is kept, the client gets its 201, and the run
    finishes once the broker is back (the worker's own sweep re-sends it);
(b) a whole worker SIGKILLed mid-analysis: its heartbeat stops, another worker's sweep
    re-queues the run after ``DYNERR_STALE_RUN_SECONDS``, and it ends ``done`` exactly once;
(c) a Redis restart loses the queued messages: the sweep re-sends them and every run ends
    ``done``.

The analytic σ of the simulator is the truth each result is checked against.
"""

from __future__ import annotations

import hashlib
import time

import pytest
from rest_framework.test import APIClient

from dynerr_web.testing.benchruns.models import AnalysisResult, BenchRun, Status
from tests.web import factories as F

from .conftest import broker_of_this_process

pytestmark = pytest.mark.services


def _wait(run_id: int, want, timeout: float, worker=None) -> BenchRun:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        run = BenchRun.objects.get(pk=run_id)
        if run.status in want:
            return run
        time.sleep(0.1)
    tail = worker.tail() if worker is not None else ""
    raise AssertionError(
        f"run {run_id} still {BenchRun.objects.get(pk=run_id).status} after {timeout} s\n{tail}"
    )


def test_an_upload_while_the_broker_is_down_keeps_its_file_and_finishes_later(own_redis, workers):
    program = F.make_program(duration_s=300)
    device = F.make_device()
    sim = F.simulated_run(program=program, seed=31)
    api = APIClient()
    api.force_authenticate(F.make_user())
    own_redis.stop()  # the broker is down when the upload's transaction commits
    with broker_of_this_process(own_redis.url):
        t0 = time.monotonic()
        resp = api.post(
            "/api/v1/bench-runs/",
            {
                "device": device.serial,
                "bench": program.bench.code,
                "program": program.code,
                "method": "spectral",
                "log": F.simulated_csv(sim),
            },
            format="multipart",
        )
        upload_s = time.monotonic() - t0
    assert resp.status_code == 201, resp.content
    assert upload_s < 30, f"the upload waited {upload_s:.1f} s for the broker"
    run = BenchRun.objects.get(pk=resp.json()["id"])
    assert run.status == Status.QUEUED
    raw = run.raw_files.get()
    with raw.file.open("rb") as fh:  # truth: the stored bytes hash to the committed SHA-256
        assert hashlib.sha256(fh.read()).hexdigest() == raw.sha256

    own_redis.start()  # the broker is back; the message was never sent
    worker = workers.start(own_redis.url, DYNERR_QUEUED_RESEND_SECONDS=5, DYNERR_SWEEP_SECONDS=3)
    run = _wait(run.pk, {Status.DONE, Status.FAILED}, timeout=600, worker=worker)
    assert run.status == Status.DONE, run.error
    assert run.attempts == 1
    # Reference: the simulator's analytic σ.
    assert run.result.sigma_deg == pytest.approx(sim.sigma_analytic, rel=0.05)


def _wait_ready(worker, timeout: float = 600.0) -> float:
    """Wall-clock time (s) by which the worker logged "ready", polled with a generous deadline."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if " ready." in worker.tail(10**6):
            return time.time()
        assert worker.proc.poll() is None, worker.tail()
        time.sleep(0.2)
    raise AssertionError(f"the worker was not ready after {timeout} s\n{worker.tail()}")


def test_a_whole_worker_killed_mid_analysis_ends_done_exactly_once(own_redis, workers):
    program = F.make_program(duration_s=300)
    # 300 s at 1 kHz: reading and analysing the 9 MB log takes long enough to kill the worker.
    sim = F.simulated_run(program=program, fs=1000.0, seed=21)
    # The shipped stale time (60 s) and sweep period (60 s); the first worker beats every 2 s
    # so the test sees its heartbeat thread at work before killing it.
    # It also holds the analysis 30 s (DYNERR_TEST_ANALYSIS_DELAY_S, test settings only): the
    # readers are fast enough now that the analysis could end before the kill.
    first = workers.start(
        own_redis.url, DYNERR_HEARTBEAT_SECONDS=2, DYNERR_TEST_ANALYSIS_DELAY_S=30
    )
    with broker_of_this_process(own_redis.url):
        run, _ = F.make_run(program=program, sim=sim)
    running = _wait(run.pk, {Status.RUNNING}, timeout=600, worker=first)
    deadline = time.monotonic() + 60
    while running.heartbeat_at <= running.started_at and time.monotonic() < deadline:
        time.sleep(0.1)
        running.refresh_from_db()
    assert running.status == Status.RUNNING, "the analysis ended before it could be killed"
    assert running.heartbeat_at > running.started_at, "no heartbeat from the worker"
    killed_at = time.monotonic()
    first.kill_all()
    last_beat = BenchRun.objects.get(pk=run.pk)
    assert last_beat.status == Status.RUNNING
    # The message stays unacknowledged in Redis (redelivered only after the visibility
    # timeout); a second worker's sweep finds the run whose heartbeat stopped.
    second = workers.start(own_redis.url)
    ready_at = _wait_ready(second)
    run = _wait(run.pk, {Status.DONE, Status.FAILED}, timeout=900, worker=second)
    recovered_s = time.monotonic() - killed_at
    assert run.status == Status.DONE, run.error
    print(f"recovered {recovered_s:.0f} s after the SIGKILL")
    # The guarantee, independent of how long a loaded machine takes to boot the worker or to
    # analyse: once a worker runs, the run is taken up again within one sweep period after
    # its heartbeat went stale (60 s + 60 s), plus a margin for the pickup itself.
    stale_from = last_beat.heartbeat_at.timestamp() + 60
    restarted_after_s = run.started_at.timestamp() - max(ready_at, stale_from)
    assert restarted_after_s < 60 + 60, f"taken up {restarted_after_s:.0f} s late"
    assert run.attempts == 2
    assert AnalysisResult.objects.filter(run=run).count() == 1
    # Reference: the simulator's analytic σ.
    assert run.result.sigma_deg == pytest.approx(sim.sigma_analytic, rel=0.05)


def test_queued_runs_lost_with_a_redis_restart_end_done(own_redis, workers):
    program = F.make_program(duration_s=300)
    sims = [F.simulated_run(program=program, seed=s) for s in (41, 42, 43)]
    with broker_of_this_process(own_redis.url):
        runs = [F.make_run(program=program, sim=sim)[0] for sim in sims]
    # No worker yet: the three messages wait in Redis, which restarts and loses them.
    assert own_redis.client().llen("celery") == 3
    own_redis.stop()
    own_redis.start()
    assert own_redis.client().llen("celery") == 0
    worker = workers.start(own_redis.url, DYNERR_QUEUED_RESEND_SECONDS=10, DYNERR_SWEEP_SECONDS=3)
    for run, sim in zip(runs, sims, strict=True):
        run = _wait(run.pk, {Status.DONE, Status.FAILED}, timeout=600, worker=worker)
        assert run.status == Status.DONE, run.error
        assert AnalysisResult.objects.filter(run=run).count() == 1
        # Reference: the simulator's analytic σ.
        assert run.result.sigma_deg == pytest.approx(sim.sigma_analytic, rel=0.05)
