"""A run analysed end to end by a real Celery worker over Redis against PostgreSQL.

Runs when ``DATABASE_URL`` is PostgreSQL and ``CELERY_BROKER_URL`` is Redis. With
``DYNERR_REQUIRE_SERVICES=1`` (CI) a missing or unreachable service is a failure, not a skip.

The worker is a separate ``celery -A dynerr_web worker`` process on the test database (its name
passed through ``DATABASE_URL``) and the test's media folder; the test sends through the broker
(not eagerly) and waits for the worker to write the result.
"""

from __future__ import annotations

import datetime as dt
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from urllib.parse import quote

import pytest
from django.conf import settings
from django.db import connection
from django.utils import timezone

from dynerr_web import celery_app
from dynerr_web.testing.benchruns.models import BenchRun, Status
from dynerr_web.testing.benchruns.services import bench_run_requeue_stale
from tests.web import factories as F

pytestmark = pytest.mark.services

REPO = Path(__file__).resolve().parents[2]
REQUIRED = os.environ.get("DYNERR_REQUIRE_SERVICES") == "1"
QUEUE = "dynerr-services-test"


def _unavailable(reason: str):
    if REQUIRED:
        pytest.fail(f"DYNERR_REQUIRE_SERVICES=1 but {reason}")
    pytest.skip(reason)


@pytest.fixture
def services_ready(transactional_db):
    """PostgreSQL and Redis are configured and answer; otherwise fail (CI) or skip."""
    if connection.vendor != "postgresql":
        _unavailable(f"DATABASE_URL is not PostgreSQL (engine {connection.vendor})")
    broker = settings.CELERY_BROKER_URL
    if not broker.startswith(("redis://", "rediss://")):
        _unavailable(f"CELERY_BROKER_URL is not Redis ({broker.split('://')[0]}://)")
    try:
        with celery_app.connection_for_write() as conn:
            conn.ensure_connection(max_retries=2, interval_start=0.2, interval_step=0.2)
    except Exception as exc:
        _unavailable(f"the broker {broker} does not answer: {exc}")
    return broker


def _test_database_url() -> str:
    db = connection.settings_dict
    user = quote(db.get("USER") or "")
    password = quote(db.get("PASSWORD") or "")
    auth = f"{user}:{password}@" if password else (f"{user}@" if user else "")
    host = db.get("HOST") or "localhost"
    port = f":{db['PORT']}" if db.get("PORT") else ""
    return f"postgres://{auth}{host}{port}/{db['NAME']}"


@pytest.fixture
def worker(services_ready, settings, tmp_path):
    """A real worker process; the test sends tasks through the broker instead of eagerly."""
    # A queue of its own: no other worker on this broker takes the test's tasks. Messages an
    # aborted earlier session left there are dropped first.
    queue = QUEUE
    with celery_app.connection_for_write() as conn:
        conn.SimpleQueue(queue).clear()
    settings.MEDIA_ROOT = tmp_path / "media"
    env = dict(
        os.environ,
        DATABASE_URL=_test_database_url(),
        DYNERR_ENV="test",
        CELERY_TASK_ALWAYS_EAGER="0",
        MEDIA_ROOT=str(settings.MEDIA_ROOT),
        PYTHONPATH=str(REPO),
        # The worker's own sweep would send to the default queue, which this test's
        # worker does not read; the tests here call the sweep themselves.
        DYNERR_SWEEP_SECONDS="0",
    )
    log = (tmp_path / "worker.log").open("w")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "celery",
            "-A",
            "dynerr_web",
            "worker",
            "--loglevel=INFO",
            "--concurrency=1",
            "--pool=prefork",
            "-Q",
            queue,
            "--without-gossip",
            "--without-mingle",
            "-n",
            f"{queue}@%h",
        ],
        cwd=REPO,
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    conf = celery_app.conf
    saved = (conf.task_always_eager, conf.task_default_queue)
    conf.task_always_eager, conf.task_default_queue = False, queue
    try:
        yield proc
    finally:
        conf.task_always_eager, conf.task_default_queue = saved
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=120)
            except subprocess.TimeoutExpired:
                proc.kill()
        log.close()
        if proc.returncode not in (0, -signal.SIGTERM, None):
            print((tmp_path / "worker.log").read_text()[-4000:])


def _wait(run_id: int, want, timeout: float = 600.0) -> BenchRun:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        run = BenchRun.objects.get(pk=run_id)
        if run.status in want:
            return run
        time.sleep(0.05)
    raise AssertionError(
        f"run {run_id} still {BenchRun.objects.get(pk=run_id).status} after {timeout} s"
    )


def _children(pid: int) -> list[int]:
    path = Path(f"/proc/{pid}/task/{pid}/children")
    return [int(p) for p in path.read_text().split()] if path.exists() else []


def test_a_real_worker_analyses_a_run_to_the_analytic_sigma(worker):
    program = F.make_program(duration_s=300)
    run, sim = F.make_run(program=program)
    assert run.status == Status.QUEUED
    run = _wait(run.pk, {Status.DONE, Status.FAILED})
    assert run.status == Status.DONE, run.error
    result = run.result
    # Reference: the simulator's analytic σ inside the 95 % interval, and within 5 %.
    assert result.sigma_ci_low_deg <= sim.sigma_analytic <= result.sigma_ci_high_deg
    assert result.sigma_deg == pytest.approx(sim.sigma_analytic, rel=0.05)
    assert run.attempts == 1 and worker.poll() is None


def test_a_run_whose_worker_dies_mid_analysis_is_redelivered_not_stuck(worker):
    program = F.make_program(duration_s=300)
    # 300 s at 1 kHz: reading the 9 MB log takes the worker long enough to be killed mid-task.
    sim = F.simulated_run(program=program, fs=1000.0, seed=21)
    run, _ = F.make_run(program=program, sim=sim)
    _wait(run.pk, {Status.RUNNING}, timeout=600)
    children = _children(worker.pid)
    assert children, "the worker has no pool process"
    for pid in children:
        os.kill(pid, signal.SIGKILL)
    # acks_late + reject_on_worker_lost: the message goes back to the queue and the restarted
    # pool process analyses the run again.
    run = _wait(run.pk, {Status.DONE, Status.FAILED}, timeout=600)
    assert run.status == Status.DONE, run.error
    assert run.attempts == 2
    assert run.result.sigma_deg == pytest.approx(sim.sigma_analytic, rel=0.05)


def test_a_run_left_running_by_a_lost_worker_is_requeued(worker):
    program = F.make_program(duration_s=300)
    done, sim = F.make_run(program=program)
    _wait(done.pk, {Status.DONE})
    # As if a worker had died where Celery could not redeliver: "running" for hours, no result.
    stuck = BenchRun.objects.create(
        device=done.device,
        bench=done.bench,
        program=program,
        profile=program.profile,
        operator=done.operator,
        tested_at=timezone.now(),
        status=Status.RUNNING,
        attempts=1,
        started_at=timezone.now() - dt.timedelta(hours=3),
        queued_at=timezone.now(),
    )
    stuck.raw_files.set(done.raw_files.all())
    assert bench_run_requeue_stale(older_than_s=3600) == 1
    stuck = _wait(stuck.pk, {Status.DONE, Status.FAILED})
    assert stuck.status == Status.DONE and stuck.attempts == 2
    assert stuck.result.sigma_deg == pytest.approx(sim.sigma_analytic, rel=0.05)
