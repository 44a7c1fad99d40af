"""Helpers for the fault tests: a Redis of the test's own, a real worker on it, the broker of
this test process switched to it.

A test that stops or restarts its broker must not touch the shared Redis: it starts
``redis-server`` on a free port (no persistence, so a restart loses every message, as a
crashed broker does) and stops it by its PID.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from urllib.parse import quote

import pytest
from django.db import connection
from kombu import pools as kombu_pools

from dynerr_web import celery_app

REPO = Path(__file__).resolve().parents[2]
REQUIRED = os.environ.get("DYNERR_REQUIRE_SERVICES") == "1"


def unavailable(reason: str):
    if REQUIRED:
        pytest.fail(f"DYNERR_REQUIRE_SERVICES=1 but {reason}")
    pytest.skip(reason)


def worker_database_url() -> str:
    db = connection.settings_dict
    user = quote(db.get("USER") or "")
    password = quote(db.get("PASSWORD") or "")
    auth = f"{user}:{password}@" if password else (f"{user}@" if user else "")
    host = db.get("HOST") or "localhost"
    port = f":{db['PORT']}" if db.get("PORT") else ""
    return f"postgres://{auth}{host}{port}/{db['NAME']}"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class OwnRedis:
    """A ``redis-server`` on a free loopback port, started and stopped by this test only."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.port = _free_port()
        self.proc: subprocess.Popen | None = None

    @property
    def url(self) -> str:
        return f"redis://127.0.0.1:{self.port}/0"

    def start(self) -> None:
        binary = shutil.which("redis-server")
        if binary is None:
            unavailable("redis-server is not installed (the fault tests start their own)")
        self.proc = subprocess.Popen(
            [
                binary,
                "--port",
                str(self.port),
                "--bind",
                "127.0.0.1",
                "--save",
                "",
                "--appendonly",
                "no",
                "--dir",
                str(self.folder),
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        # Polled, with a deadline far beyond an idle start (milliseconds).
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            assert self.proc.poll() is None, f"redis-server exited {self.proc.returncode}"
            with (
                contextlib.suppress(OSError),
                socket.create_connection(("127.0.0.1", self.port), timeout=5),
            ):
                return
            time.sleep(0.05)
        raise AssertionError(f"redis-server did not start on port {self.port}")

    def client(self):
        import redis

        return redis.Redis(host="127.0.0.1", port=self.port, db=0)

    def stop(self) -> None:
        """SIGKILL, as a crashed broker: what it held in memory is lost."""
        if self.proc is not None and self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGKILL)
            self.proc.wait(timeout=120)
        self.proc = None


@pytest.fixture
def own_redis(tmp_path):
    folder = tmp_path / "redis"
    folder.mkdir()
    server = OwnRedis(folder)
    server.start()
    try:
        yield server
    finally:
        server.stop()


@pytest.fixture
def postgres(transactional_db):
    if connection.vendor != "postgresql":
        unavailable(f"DATABASE_URL is not PostgreSQL (engine {connection.vendor})")


@contextlib.contextmanager
def broker_of_this_process(url: str):
    """Send this process's tasks to `url` (not eagerly) meanwhile."""
    conf = celery_app.conf
    saved = (conf.broker_url, conf.task_always_eager)
    saved_env = os.environ.get("CELERY_BROKER_URL")
    # Celery reads the CELERY_BROKER_URL variable before its own setting.
    os.environ["CELERY_BROKER_URL"] = url

    def _reset_pools():
        # The app's pools come from kombu's process-wide registry keyed by broker: empty it,
        # so the next send connects to the broker now configured.
        kombu_pools.reset()
        celery_app._pool = None
        celery_app.amqp._producer_pool = None

    conf.broker_url, conf.task_always_eager = url, False
    _reset_pools()
    try:
        yield
    finally:
        conf.broker_url, conf.task_always_eager = saved
        if saved_env is None:
            os.environ.pop("CELERY_BROKER_URL", None)
        else:
            os.environ["CELERY_BROKER_URL"] = saved_env
        _reset_pools()


class Worker:
    """A ``celery worker`` process (in a session of its own, so the whole worker — main
    process and pool — can be killed at once)."""

    def __init__(self, *, broker_url: str, media_root: Path, log_path: Path, env: dict):
        self.log_path = log_path
        self._log = log_path.open("a")
        full_env = dict(
            os.environ,
            DATABASE_URL=worker_database_url(),
            DYNERR_ENV="test",
            CELERY_TASK_ALWAYS_EAGER="0",
            CELERY_BROKER_URL=broker_url,
            MEDIA_ROOT=str(media_root),
            PYTHONPATH=str(REPO),
            **env,
        )
        self.proc = subprocess.Popen(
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
                "--without-gossip",
                "--without-mingle",
                "-n",
                f"fault-{os.getpid()}-{time.monotonic_ns()}@%h",
            ],
            cwd=REPO,
            env=full_env,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )

    def kill_all(self) -> None:
        """SIGKILL the worker's main process and its pool at once (a host or container dying)."""
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(timeout=120)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=120)
            except subprocess.TimeoutExpired:
                self.kill_all()
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.proc.pid, signal.SIGKILL)  # any pool process left behind
        self._log.close()

    def tail(self, n: int = 4000) -> str:
        return self.log_path.read_text(errors="replace")[-n:]


@pytest.fixture
def workers(postgres, settings, tmp_path):
    """Start workers with ``workers.start(broker_url, **env)``; all are stopped at the end."""
    settings.MEDIA_ROOT = tmp_path / "media"
    started: list[Worker] = []

    class _Factory:
        media_root = settings.MEDIA_ROOT

        @staticmethod
        def start(broker_url: str, **env) -> Worker:
            w = Worker(
                broker_url=broker_url,
                media_root=settings.MEDIA_ROOT,
                log_path=tmp_path / f"worker-{len(started)}.log",
                env={k: str(v) for k, v in env.items()},
            )
            started.append(w)
            return w

    try:
        yield _Factory
    finally:
        for w in started:
            w.stop()
