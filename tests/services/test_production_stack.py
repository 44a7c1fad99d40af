"""The production stack's commands, run as its containers run them, on the local PostgreSQL.

No Docker engine here: this starts the same commands docker-compose.yml gives each service —
``migrate`` (``manage.py migrate`` + ``db_runtime_role`` as the owner), the Dockerfile's
``collectstatic``, and ``web`` (gunicorn with deploy/gunicorn.conf.py under production
settings, connected as the restricted runtime role, secrets read from files) — then runs the
web service's own healthcheck command from docker-compose.yml against it, and checks what
the runtime role may not do. A database and a role of its own are created and dropped.

Needs PostgreSQL (``DYNERR_STACK_PG``, default: the server of ``DATABASE_URL``, else
postgres://postgres@127.0.0.1:5432) and Redis for the shared cache (``DYNERR_STACK_REDIS``,
default redis://127.0.0.1:6379/7). With ``DYNERR_REQUIRE_SERVICES=1`` (CI) a missing service
is a failure, not a skip.
"""

from __future__ import annotations

import http.client
import os
import re
import secrets
import socket
import subprocess
import sys
import time
from pathlib import Path
from urllib.parse import urlsplit

import pytest
import yaml

pytestmark = pytest.mark.services

REPO = Path(__file__).resolve().parents[2]
REQUIRED = os.environ.get("DYNERR_REQUIRE_SERVICES") == "1"
HOST = "dynerr.example.com"


def _unavailable(reason: str):
    if REQUIRED:
        pytest.fail(f"DYNERR_REQUIRE_SERVICES=1 but {reason}")
    pytest.skip(reason)


def _server_url() -> str:
    if os.environ.get("DYNERR_STACK_PG"):
        return os.environ["DYNERR_STACK_PG"].rstrip("/")
    url = os.environ.get("DATABASE_URL", "")
    if url.startswith(("postgres://", "postgresql://")):
        parts = urlsplit(url)
        return f"postgres://{parts.netloc}"
    return "postgres://postgres@127.0.0.1:5432"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _manage(env: dict, *args: str, timeout: int = 1800) -> subprocess.CompletedProcess:
    r = subprocess.run(
        [sys.executable, "manage.py", *args],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )
    assert r.returncode == 0, f"manage.py {' '.join(args)}:\n{r.stdout}\n{r.stderr}"
    return r


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    psycopg = pytest.importorskip("psycopg")
    server = _server_url()
    try:
        admin = psycopg.connect(f"{server}/postgres", autocommit=True, connect_timeout=5)
    except Exception as exc:
        _unavailable(f"PostgreSQL at {server} does not answer: {exc}")
    redis_url = os.environ.get("DYNERR_STACK_REDIS", "redis://127.0.0.1:6379/7")
    try:
        import redis

        redis.Redis.from_url(redis_url, socket_timeout=3).ping()
    except Exception as exc:
        admin.close()
        _unavailable(f"Redis at {redis_url} does not answer: {exc}")

    tag = f"{os.getpid()}_{secrets.token_hex(3)}"
    db, role = f"dynerr_stack_{tag}", f"dynerr_stack_app_{tag}"
    admin.execute(f'CREATE DATABASE "{db}"')
    tmp = tmp_path_factory.mktemp("stack")
    secret_dir = tmp / "run-secrets"
    secret_dir.mkdir()
    (secret_dir / "secret_key").write_text(secrets.token_urlsafe(64))
    (secret_dir / "audit_hmac_key").write_text(secrets.token_urlsafe(48))
    app_password = secrets.token_urlsafe(24)
    (secret_dir / "db_app_password").write_text(app_password)
    owner = urlsplit(server)
    base = {
        k: v
        for k, v in os.environ.items()
        if k
        not in {
            "PYTEST_VERSION",
            "DATABASE_URL",
            "DYNERR_ENV",
            "CELERY_BROKER_URL",
            "CACHE_URL",
            "MEDIA_ROOT",
            "STATIC_ROOT",
            "DJANGO_SETTINGS_MODULE",
        }
    }
    common = dict(
        base,
        DYNERR_ENV="prod",
        SECRET_KEY_FILE=str(secret_dir / "secret_key"),
        AUDIT_HMAC_KEY_FILE=str(secret_dir / "audit_hmac_key"),
        ALLOWED_HOSTS=HOST,
        CSRF_TRUSTED_ORIGINS=f"https://{HOST}",
        SITE_URL=f"https://{HOST}",
        CACHE_URL=redis_url,
        CELERY_BROKER_URL=redis_url,
        DYNERR_VAR_DIR=str(tmp / "var"),
        MEDIA_ROOT=str(tmp / "var" / "media"),
        STATIC_ROOT=str(tmp / "static"),
        NUM_PROXIES="1",
    )
    owner_env = dict(common, DATABASE_URL=f"{server}/{db}")
    app_env = dict(
        common,
        DATABASE_URL=f"postgres://{role}@{owner.hostname}:{owner.port or 5432}/{db}",
        DATABASE_PASSWORD_FILE=str(secret_dir / "db_app_password"),
    )
    proc = None
    try:
        # The compose "migrate" service, as the owner.
        _manage(owner_env, "migrate", "--noinput", "-v0")
        out = _manage(
            owner_env,
            "db_runtime_role",
            "--role",
            role,
            "--password-file",
            str(secret_dir / "db_app_password"),
        ).stdout
        # The Dockerfile's build step.
        _manage(owner_env, "collectstatic", "--noinput", "-v0")
        # The compose "web" service, as the runtime role.
        port = _free_port()
        env = dict(
            app_env, GUNICORN_BIND=f"127.0.0.1:{port}", GUNICORN_WORKERS="2", GUNICORN_THREADS="2"
        )
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "gunicorn",
                "-c",
                "deploy/gunicorn.conf.py",
                "dynerr_web.wsgi:application",
            ],
            cwd=REPO,
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=open(tmp / "gunicorn.log", "w"),  # noqa: SIM115
        )
        # Ready when /healthz answers, not when the port accepts: gunicorn's master listens
        # before its workers have imported the app (slow on a loaded machine). Polled, with a
        # deadline far beyond an idle start (~3 s).
        _wait_until_healthy(port, proc, tmp / "gunicorn.log")
        yield {
            "port": port,
            "db": db,
            "role": role,
            "server": server,
            "owner_env": owner_env,
            "app_password": app_password,
            "grant_output": out,
            "log": tmp / "gunicorn.log",
        }
    finally:
        if proc is not None:
            proc.terminate()
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
        admin.execute(f'DROP DATABASE IF EXISTS "{db}" WITH (FORCE)')
        admin.execute(f'DROP ROLE IF EXISTS "{role}"')
        admin.close()


STARTUP_DEADLINE_S = 900
# A read timeout for one request: a deadline for a loaded machine, not a measure of speed.
REQUEST_TIMEOUT_S = 120


def _wait_until_healthy(port: int, proc: subprocess.Popen, log: Path) -> None:
    deadline = time.monotonic() + STARTUP_DEADLINE_S
    while True:
        assert proc.poll() is None, f"gunicorn exited {proc.returncode}:\n{log.read_text()}"
        try:
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=REQUEST_TIMEOUT_S)
            conn.request("GET", "/healthz", headers={"Host": "127.0.0.1"})
            if conn.getresponse().status == 200:
                conn.close()
                return
            conn.close()
        except OSError:
            pass
        assert time.monotonic() < deadline, (
            f"/healthz did not answer 200 within {STARTUP_DEADLINE_S} s:\n{log.read_text()}"
        )
        time.sleep(0.3)


def _get(port: int, path: str, host: str, headers: dict | None = None, method="GET", body=None):
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=REQUEST_TIMEOUT_S)
    conn.request(method, path, body=body, headers={"Host": host, **(headers or {})})
    resp = conn.getresponse()
    data = resp.read()
    conn.close()
    return resp, data


def test_the_web_healthcheck_of_the_compose_file_passes(stack):
    compose = yaml.safe_load((REPO / "docker-compose.yml").read_text())
    check = compose["services"]["web"]["healthcheck"]
    test = check["test"]
    assert test[0] == "CMD"
    argv = [
        sys.executable
        if a == "python"
        else a.replace("127.0.0.1:8000", f"127.0.0.1:{stack['port']}")
        for a in test[1:]
    ]
    # As Docker runs it: the container is unhealthy only after `retries` failed attempts in
    # a row (the command's own urlopen timeout is the production value, kept as written; a
    # loaded machine may miss one attempt, as a loaded host may). The process itself gets a
    # generous deadline.
    failures = []
    for _ in range(int(check["retries"])):
        r = subprocess.run(argv, capture_output=True, text=True, timeout=300, check=False)
        if r.returncode == 0:
            break
        failures.append(r.stderr[-1000:])
    else:
        raise AssertionError("\n".join(failures) + stack["log"].read_text()[-3000:])


def test_healthz_is_neither_redirected_nor_host_checked(stack):
    resp, data = _get(stack["port"], "/healthz", "127.0.0.1")
    assert resp.status == 200 and b'"ok"' in data


def test_the_app_redirects_plain_http_and_serves_behind_the_proxy(stack):
    resp, _ = _get(stack["port"], "/login/", HOST)
    assert resp.status == 301 and resp.getheader("Location") == f"https://{HOST}/login/"
    resp, data = _get(stack["port"], "/login/", HOST, {"X-Forwarded-Proto": "https"})
    assert resp.status == 200 and b'name="password"' in data
    assert "Strict-Transport-Security" in resp.headers
    assert "script-src 'self'" in resp.getheader("Content-Security-Policy")
    resp, _ = _get(stack["port"], "/login/", "evil.example", {"X-Forwarded-Proto": "https"})
    assert resp.status == 400  # ALLOWED_HOSTS still holds everywhere but /healthz


def _login(port: int, username: str, password: str, client: str) -> int:
    headers = {"X-Forwarded-Proto": "https", "X-Forwarded-For": client}
    resp, data = _get(port, "/login/", HOST, headers)
    token = re.search(rb'name="csrfmiddlewaretoken" value="([^"]+)"', data).group(1).decode()
    cookie = re.search(r"csrftoken=([^;]+)", resp.getheader("Set-Cookie")).group(1)
    body = f"csrfmiddlewaretoken={token}&username={username}&password={password}"
    resp, _ = _get(
        port,
        "/login/",
        HOST,
        {
            **headers,
            "Cookie": f"csrftoken={cookie}",
            "Referer": f"https://{HOST}/login/",
            "Content-Type": "application/x-www-form-urlencoded",
        },
        method="POST",
        body=body,
    )
    return resp.status


def test_the_lockout_holds_across_gunicorn_workers(stack):
    # Truth: the limit (5) is counted in the shared Redis cache, so whichever of the two
    # workers takes a request, the right password after 12 wrong ones is refused (200, the
    # form again); from another client address the same name still logs in (302).
    user = f"lead{secrets.token_hex(3)}"
    _manage(
        stack["owner_env"],
        "shell",
        "-c",
        "from django.contrib.auth.models import User; "
        f"User.objects.create_user({user!r}, password='right-Passw0rd-1')",
    )
    codes = [_login(stack["port"], user, "wrong", "203.0.113.66") for _ in range(12)]
    assert codes == [200] * 12
    assert _login(stack["port"], user, "right-Passw0rd-1", "203.0.113.66") == 200
    assert _login(stack["port"], user, "right-Passw0rd-1", "198.51.100.7") == 302


def test_the_runtime_role_can_use_rows_but_not_truncate_or_change_the_schema(stack):
    import psycopg
    from psycopg import errors

    owner = urlsplit(stack["server"])
    dsn = (
        f"postgresql://{stack['role']}:{stack['app_password']}@{owner.hostname}:"
        f"{owner.port or 5432}/{stack['db']}"
    )
    with psycopg.connect(dsn, autocommit=True) as conn:
        assert conn.execute("SELECT count(*) FROM core_auditentry").fetchone()[0] >= 1
        for sql, err in (
            ("TRUNCATE core_auditentry", errors.InsufficientPrivilege),
            ("TRUNCATE certificates_certificate CASCADE", errors.InsufficientPrivilege),
            ("CREATE TABLE x (i int)", errors.InsufficientPrivilege),
            ("DROP TABLE core_auditentry", errors.InsufficientPrivilege),
            ("ALTER TABLE core_auditentry DISABLE TRIGGER ALL", errors.InsufficientPrivilege),
            # Issue 19: the role may not mark its own captured changes as recorded.
            (
                "UPDATE core_auditcapture SET entry_seq = 0 WHERE entry_seq IS NULL",
                errors.InsufficientPrivilege,
            ),
            ("DELETE FROM core_auditcapture", errors.InsufficientPrivilege),
        ):
            with pytest.raises(err):
                conn.execute(sql)
        # The append-only trigger still refuses rewriting the trail.
        with pytest.raises(errors.Error):
            conn.execute("UPDATE core_auditentry SET reason = 'x'")
        row = conn.execute(
            "SELECT rolsuper, rolcreatedb, rolcreaterole FROM pg_roles WHERE rolname = %s",
            [stack["role"]],
        ).fetchone()
        assert row == (False, False, False)
    assert "no TRUNCATE" in stack["grant_output"]
    assert "core_auditcapture read-only" in stack["grant_output"]


def test_the_beat_healthcheck_follows_the_schedule_files_age(tmp_path):
    script = REPO / "deploy" / "beat_healthcheck.py"
    schedule = tmp_path / "celerybeat-schedule"

    def run():
        return subprocess.run(
            [sys.executable, str(script), str(schedule), "900"],
            capture_output=True,
            text=True,
            check=False,
        ).returncode

    assert run() == 1  # no file: beat never ran
    (tmp_path / "celerybeat-schedule.dat").write_bytes(b"x")  # dbm.dumb's file set
    assert run() == 0
    old = time.time() - 1000
    os.utime(tmp_path / "celerybeat-schedule.dat", (old, old))
    assert run() == 1


def test_the_compose_file_passes_its_structural_check():
    r = subprocess.run(
        [sys.executable, "deploy/check_compose.py"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=False,
    )
    assert r.returncode == 0, r.stderr
