"""Serve the app on this machine with a real Celery worker and no Redis.

``python manage.py runlocal`` first sweeps for work a previous session left behind (runs
``running`` with no worker, or ``queued`` with no message: a killed ``make run``), then starts
three processes (DEBUG off unless ``--debug`` or ``DEBUG=true``):
a Celery worker (with the beat schedule embedded; the worker also sweeps by
itself every ``DYNERR_SWEEP_SECONDS``, so ``--no-beat`` still recovers stale work) on the
broker in ``CELERY_BROKER_URL`` — by default Celery's filesystem transport under
``var/broker`` — Django's development server on 127.0.0.1:8000, and the listener of live runs
(``bench_listen``, UDP 10110 and TCP 10111 unless ``--listen-udp/--listen-tcp 0``). Ctrl-C
stops them all.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

from django.conf import settings
from django.core.management.base import BaseCommand, CommandError

from dynerr_web.core.jobs import requeue_stale_jobs


class Command(BaseCommand):
    help = "Run the development server and a local Celery worker (no Redis needed)."

    def add_arguments(self, parser):
        parser.add_argument("addrport", nargs="?", default="127.0.0.1:8000")
        parser.add_argument(
            "--concurrency", type=int, default=1, help="worker processes (default 1)"
        )
        parser.add_argument(
            "--no-beat", action="store_true", help="do not embed the beat scheduler in the worker"
        )
        parser.add_argument(
            "--listen-udp", type=int, default=10110, help="live runs' UDP port (0: none)"
        )
        parser.add_argument(
            "--listen-tcp", type=int, default=10111, help="live runs' TCP port (0: none)"
        )
        parser.add_argument(
            "--debug",
            action="store_true",
            help="Django's DEBUG pages (off by default: a demo shows the "
            "lab's own 403/404 pages, never a debug traceback)",
        )

    def handle(
        self,
        *args,
        addrport,
        concurrency,
        no_beat,
        debug=False,
        listen_udp=10110,
        listen_tcp=10111,
        **opts,
    ):
        if settings.CELERY_TASK_ALWAYS_EAGER:
            raise CommandError(
                "CELERY_TASK_ALWAYS_EAGER is on: there would be nothing for the "
                "worker to do. Unset it (DYNERR_ENV=dev)."
            )
        var = settings.VAR_DIR
        var.mkdir(parents=True, exist_ok=True)
        base = str(settings.BASE_DIR)
        env = dict(
            os.environ,
            DYNERR_ENV=settings.DYNERR_ENV,
            DJANGO_SETTINGS_MODULE=os.environ.get("DJANGO_SETTINGS_MODULE", "dynerr_web.settings"),
            PYTHONPATH=os.pathsep.join(p for p in (base, os.environ.get("PYTHONPATH")) if p),
        )
        # DEBUG only when asked (--debug, or DEBUG=true in the environment); static files
        # are then served by WhiteNoise from STATIC_ROOT (make run collects them first).
        env["DEBUG"] = "true" if debug else os.environ.get("DEBUG", "false")
        worker_cmd = [
            sys.executable,
            "-m",
            "celery",
            "-A",
            "dynerr_web",
            "worker",
            "--loglevel=INFO",
            f"--concurrency={concurrency}",
            "--without-gossip",
            "--without-mingle",
            "--without-heartbeat",
            "-n",
            "local@%h",
        ]
        if not no_beat:
            worker_cmd += ["--beat", f"--schedule={var / 'celerybeat-schedule'}"]
        server_cmd = [
            sys.executable,
            str(settings.BASE_DIR / "manage.py"),
            "runserver",
            addrport,
            "--noreload",
        ]
        # The listener of live runs (UDP/TCP sentences into their journals).
        listener_cmd = _listener_cmd(listen_udp, listen_tcp)
        # Nothing runs yet, so whatever is "running" lost its worker with the last session.
        n = requeue_stale_jobs(older_than_s=0)
        if n:
            self.stdout.write(f"{n} analyses left by the last session are queued again")
        self.stdout.write(f"worker: broker {settings.CELERY_BROKER_URL}")
        # Both run in var/: kombu's filesystem transport keeps its exchange table in a
        # "control" folder under the working directory, which must not land in the checkout.
        worker = subprocess.Popen(worker_cmd, env=env, cwd=var)  # noqa: S603
        server = subprocess.Popen(server_cmd, env=env, cwd=var)  # noqa: S603
        self.stdout.write(
            self.style.SUCCESS(
                f"dynerr on http://{addrport}/ (worker pid {worker.pid}); Ctrl-C stops both"
            )
        )
        procs = {"worker": worker, "server": server}
        if listener_cmd:
            procs["listener"] = subprocess.Popen(listener_cmd, env=env, cwd=var)  # noqa: S603

        def _stop(signum, frame):
            raise KeyboardInterrupt

        signal.signal(signal.SIGTERM, _stop)  # `kill <pid>` stops both children too
        try:
            while True:
                for name, p in procs.items():
                    if p.poll() is not None:
                        raise CommandError(f"the {name} stopped (exit code {p.returncode})")
                time.sleep(0.5)
        except KeyboardInterrupt:
            self.stdout.write("stopping…")
        finally:
            for p in procs.values():
                if p.poll() is None:
                    p.send_signal(signal.SIGTERM)
            deadline = time.monotonic() + 15
            for p in procs.values():
                try:
                    p.wait(timeout=max(0.1, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    p.kill()


def _listener_cmd(udp: int, tcp: int) -> list[str]:
    """``manage.py bench_listen`` on the given ports (0: not that one); [] for neither."""
    cmd = [sys.executable, str(settings.BASE_DIR / "manage.py"), "bench_listen"]
    if udp:
        cmd += ["--udp", str(udp)]
    if tcp:
        cmd += ["--tcp", str(tcp)]
    return cmd if (udp or tcp) else []
