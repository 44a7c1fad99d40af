#!/usr/bin/env python3
"""CI proves the README's run command (issue 17): ``make run`` on a fresh clone, as a newcomer.

In a temporary folder: ``git clone`` of this checkout's HEAD (with ``../shared`` beside it as a
link when this checkout has one, as the README's set-up does), then ``make run
ADDR=127.0.0.1:<free port>`` from a clean environment — no DATABASE_URL, broker, cache or
DYNERR_* setting of CI's; ``make run`` builds its own ``.venv`` from ``requirements.txt`` alone.
Then, each step polled against a generous deadline:

1. ``/healthz`` answers 200 (the venv is built, migrated, the demo loaded, the server up);
2. every module of ``analysis/`` and ``dynerr_web/`` imports in that runtime-only venv;
3. the login page is served;
4. a bench run is POSTed through the REST API with the demo operator's token, as in the README,
   and ends ``done``, analysed by ``make run``'s own local worker;
5. ``make run`` is still running (its worker and server are alive), and is stopped (its
   process group) within a deadline.

Exit 0, or 1 naming the step and showing the end of ``make run``'s output: a worker that
crashes (``runlocal`` then ends "the worker stopped"), a missing runtime dependency, a server
that never answers all fail here. Standard library only (it runs before any venv exists)::

    python3 .ci/smoke_make_run.py [--source DIR] [--keep]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
import uuid
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
# Deadlines, not expectations: an idle machine needs ~2 min to build the venv and ~1 min for
# the rest; a loaded CI host may need many times that.
START_DEADLINE_S = 1800
STEP_DEADLINE_S = 600
STOP_DEADLINE_S = 60
# What CI sets for its own tests and a fresh machine does not have.
DROP_PREFIXES = ("DYNERR_", "DJANGO_", "CELERY_", "PYTEST_", "GUNICORN_")
DROP = {
    "DATABASE_URL",
    "CACHE_URL",
    "SECRET_KEY",
    "SECRET_KEY_FILE",
    "SITE_URL",
    "ALLOWED_HOSTS",
    "CSRF_TRUSTED_ORIGINS",
    "AUDIT_HMAC_KEY",
    "AUDIT_HMAC_KEY_FILE",
    "MEDIA_ROOT",
    "STATIC_ROOT",
    "DEBUG",
    "VIRTUAL_ENV",
    "PYTHONPATH",
    "PYTHONHOME",
}

IMPORT_ALL = r"""
import importlib, os, pkgutil, sys
os.environ.setdefault("DJANGO_SETTINGS_MODULE", "dynerr_web.settings")
import django
django.setup()
names = []
for top in ("analysis", "dynerr_web"):
    pkg = importlib.import_module(top)
    names.append(top)
    names += [m.name for m in pkgutil.walk_packages(pkg.__path__, top + ".")
              if not m.name.endswith(".__main__")]  # a command line, not a module
failed = []
for name in names:
    try:
        importlib.import_module(name)
    except Exception as exc:  # every failure listed, not only the first
        failed.append(f"{name}: {type(exc).__name__}: {exc}")
print(f"{len(names)} modules imported, {len(failed)} failed")
print("\n".join(failed))
sys.exit(1 if failed or len(names) < 50 else 0)
"""


class SmokeFailure(Exception):
    pass


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _clean_env() -> dict[str, str]:
    return {
        k: v for k, v in os.environ.items() if k not in DROP and not k.startswith(DROP_PREFIXES)
    }


class MakeRun:
    def __init__(self, clone: Path, port: int, log: Path):
        self.log_path = log
        self._log = log.open("wb")
        self.proc = subprocess.Popen(  # noqa: S603
            ["make", "run", f"ADDR=127.0.0.1:{port}"],  # noqa: S607
            cwd=clone,
            env=_clean_env(),
            stdout=self._log,
            stderr=subprocess.STDOUT,
            start_new_session=True,  # its own process group: stopped as one below
        )

    def tail(self, n: int = 6000) -> str:
        self._log.flush()
        return self.log_path.read_bytes()[-n:].decode(errors="replace")

    def alive(self) -> None:
        if self.proc.poll() is not None:
            raise SmokeFailure(f"make run ended (exit code {self.proc.returncode})")

    def stop(self) -> int | None:
        """SIGTERM to the group (runlocal stops its worker and server), SIGKILL after a deadline."""
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=STOP_DEADLINE_S)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=STOP_DEADLINE_S)
                return None
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.proc.pid, signal.SIGKILL)  # anything of the group left behind
        self._log.close()
        return self.proc.returncode


def _request(url: str, *, data: bytes | None = None, headers: dict | None = None):
    req = urllib.request.Request(url, data=data, headers=headers or {})  # noqa: S310
    with urllib.request.urlopen(req, timeout=120) as resp:  # noqa: S310
        return resp.status, resp.read()


def _poll(what: str, make: MakeRun, check, deadline_s: float = STEP_DEADLINE_S):
    """Call check() until it returns a value (not None), while make run lives."""
    deadline = time.monotonic() + deadline_s
    last = ""
    while True:
        make.alive()
        try:
            got = check()
            if got is not None:
                return got
        except (OSError, urllib.error.URLError, ValueError) as exc:
            last = f" (last: {exc})"
        if time.monotonic() > deadline:
            raise SmokeFailure(f"{what}: not within {deadline_s:.0f} s{last}")
        time.sleep(1)


def _multipart(fields: dict[str, str], files: dict[str, Path]) -> tuple[bytes, str]:
    boundary = uuid.uuid4().hex
    out = bytearray()
    for name, value in fields.items():
        out += (
            f'--{boundary}\r\nContent-Disposition: form-data; name="{name}"\r\n\r\n{value}\r\n'
        ).encode()
    for name, path in files.items():
        out += (
            f'--{boundary}\r\nContent-Disposition: form-data; name="{name}"; '
            f'filename="{path.name}"\r\nContent-Type: text/csv\r\n\r\n'
        ).encode()
        out += path.read_bytes() + b"\r\n"
    out += f"--{boundary}--\r\n".encode()
    return bytes(out), f"multipart/form-data; boundary={boundary}"


def _run(args: list[str], clone: Path, env: dict, what: str) -> subprocess.CompletedProcess:
    """A command in the clone's runtime venv; its output shown when it fails."""
    r = subprocess.run(  # noqa: S603
        args, cwd=clone, env=env, capture_output=True, text=True, timeout=STEP_DEADLINE_S
    )
    if r.returncode != 0:
        raise SmokeFailure(f"{what}: exit {r.returncode}:\n{r.stdout[-4000:]}{r.stderr[-4000:]}")
    return r


def _import_every_module(py: str, clone: Path, env: dict) -> str:
    what = "importing every module of analysis/ and dynerr_web/ in the runtime venv"
    return _run([py, "-c", IMPORT_ALL], clone, env, what).stdout.strip()


def _bench_run_through_the_api(py: str, clone: Path, env: dict, base: str, make: MakeRun):
    """The README's bench-controller example: a token, a simulated log, POST, then poll."""
    token = _run(
        [py, "manage.py", "drf_create_token", "operator"], clone, env, "drf_create_token"
    ).stdout.split()[2]
    log = clone.parent / "run.csv"
    simulate = ["simulate", "--device", "inclinometer", "--paper", "--seed", "2025"]
    _run(
        [py, "-m", "analysis", *simulate, "--fs", "20", "--duration", "900", "--out", str(log)],
        clone,
        env,
        "python -m analysis simulate",
    )
    auth = {"Authorization": f"Token {token}"}
    fields = {
        "device": "INC25A002",
        "bench": "roll-1",
        "program": "demo-roll-2025",
        "method": "spectral",
    }
    data, ctype = _multipart(fields, {"log": log})
    try:
        status, body = _request(
            f"{base}/api/v1/bench-runs/", data=data, headers={**auth, "Content-Type": ctype}
        )
    except urllib.error.HTTPError as exc:
        raise SmokeFailure(f"POST /api/v1/bench-runs/: {exc.code} {exc.read()[:2000]!r}") from exc
    if status != 201:
        raise SmokeFailure(f"POST /api/v1/bench-runs/: {status} {body[:2000]!r}")
    run = json.loads(body)

    def finished():
        got = json.loads(_request(f"{base}/api/v1/bench-runs/{run['id']}/", headers=auth)[1])
        return got if got["status"] in {"done", "failed"} else None

    got = _poll(f"bench run {run['id']} analysed by make run's worker", make, finished)
    if got["status"] != "done" or got["result"] is None:
        raise SmokeFailure(f"bench run {run['id']} ended {got['status']}: {got['error']}")
    return run["id"], got["result"]["sigma_deg"]


def smoke(source: Path, work: Path) -> dict[str, float]:
    timings: dict[str, float] = {}
    t0 = time.monotonic()

    def mark(name: str) -> None:
        timings[name] = round(time.monotonic() - t0, 1)
        print(f"  {timings[name]:7.1f} s  {name}", flush=True)

    clone = work / "dynerr"
    subprocess.run(  # noqa: S603
        ["git", "clone", "-q", "--no-hardlinks", str(source), str(clone)],  # noqa: S607
        check=True,
    )
    shared = source.parent / "shared"
    if shared.is_dir():
        (work / "shared").symlink_to(shared.resolve(), target_is_directory=True)
    mark("cloned")
    port = _free_port()
    base = f"http://127.0.0.1:{port}"
    make = MakeRun(clone, port, work / "make-run.log")
    py = str(clone / ".venv" / "bin" / "python")
    env = dict(_clean_env(), DYNERR_ENV="dev")
    try:
        _poll(
            "GET /healthz answers 200",
            make,
            lambda: True if _request(f"{base}/healthz")[0] == 200 else None,
            START_DEADLINE_S,
        )
        mark("make run serves /healthz (venv built from requirements.txt, demo loaded)")
        print("    " + _import_every_module(py, clone, env).replace("\n", "\n    "))
        mark("every module of analysis/ and dynerr_web/ imports in the runtime venv")
        status, body = _request(f"{base}/login/")
        if status != 200 or b'name="password"' not in body:
            raise SmokeFailure(f"the login page: {status} without a password field")
        mark("login page served")
        run_id, sigma = _bench_run_through_the_api(py, clone, env, base, make)
        mark(f"bench run {run_id} posted through the API and done (σ = {sigma:.3f}°)")
        make.alive()  # the worker and the server are still up after the work
    except BaseException:
        print("--- end of make run's output ---\n" + make.tail(), file=sys.stderr)
        make.stop()
        raise
    if make.stop() is None:
        raise SmokeFailure(f"make run did not stop within {STOP_DEADLINE_S} s of SIGTERM")
    mark("make run stopped")
    return timings


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--source", type=Path, default=REPO, help="the checkout to clone")
    parser.add_argument("--keep", action="store_true", help="keep the temporary folder")
    args = parser.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="dynerr-make-run-"))
    print(f"make run smoke test in {work}", flush=True)
    try:
        timings = smoke(args.source.resolve(), work)
    except (SmokeFailure, subprocess.SubprocessError) as exc:
        print(f"make run smoke test FAILED: {exc}", file=sys.stderr)
        return 1
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
    print(f"make run smoke test passed in {max(timings.values()):.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
