"""The production stack's files: every pulled image pinned by digest, Redis behind a password
(issue 19), and ``make run``'s SITE_URL from its ADDR (issue 17). ``deploy/check_compose.py``
(CI runs it) must refuse what these guarantees forbid, so each refusal is tried on a copy of
the files with the fault put in."""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location(
    "check_compose", ROOT / "deploy" / "check_compose.py"
)
check_compose = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(check_compose)


@pytest.fixture
def project(tmp_path):
    for name in (
        "docker-compose.yml",
        "Dockerfile",
        ".env.example",
        "requirements.txt",
        "requirements.lock",
    ):
        shutil.copy(ROOT / name, tmp_path / name)
    shutil.copytree(ROOT / "deploy", tmp_path / "deploy")
    return tmp_path


def _edit_compose(root: Path, edit) -> None:
    path = root / "docker-compose.yml"
    compose = yaml.safe_load(path.read_text())
    edit(compose)
    path.write_text(yaml.safe_dump(compose))


def test_the_shipped_files_pass(project):
    assert check_compose.problems(project) == []


@pytest.mark.parametrize(
    ("service", "image"),
    [("db", "postgres:16"), ("redis", "redis:7"), ("proxy", "caddy:2"), ("db", "postgres")],
)
def test_a_tag_only_image_is_refused(project, service, image):
    _edit_compose(project, lambda c: c["services"][service].__setitem__("image", image))
    bad = check_compose.problems(project)
    assert any("not pinned by digest" in p and service in p for p in bad), bad


def test_an_image_written_with_its_digest_passes(project):
    digest = "postgres:16@sha256:" + "a" * 64
    _edit_compose(project, lambda c: c["services"]["db"].__setitem__("image", digest))
    assert check_compose.problems(project) == []


def test_a_digest_variable_that_env_example_shows_as_a_tag_is_refused(project):
    path = project / ".env.example"
    text = path.read_text()
    assert "REDIS_IMAGE=redis:7@sha256:" in text
    path.write_text(
        text.replace(
            "REDIS_IMAGE=redis:7@sha256:FILL-IN-THE-DIGEST-YOU-REVIEWED", "REDIS_IMAGE=redis:7"
        )
    )
    assert any("REDIS_IMAGE" in p for p in check_compose.problems(project))


def test_every_pulled_image_is_a_variable_compose_requires():
    compose = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
    for service, var in check_compose.PULLED_IMAGES.items():
        assert compose["services"][service]["image"].startswith(f"${{{var}:?")


def test_redis_without_a_password_is_refused(project):
    _edit_compose(
        project,
        lambda c: c["services"]["redis"].__setitem__("command", "redis-server --appendonly yes"),
    )
    assert any("requirepass" in p for p in check_compose.problems(project))


def test_a_password_in_a_redis_url_or_a_shared_database_is_refused(project):
    def edit(c):
        env = c["x-app"]["environment"]
        env["CACHE_URL"] = "redis://redis:6379/0"  # the broker's database
        for n in check_compose.APP_SERVICES:
            c["services"][n].setdefault("environment", {})["CACHE_URL"] = env["CACHE_URL"]

    _edit_compose(project, edit)
    assert any("database of its own" in p for p in check_compose.problems(project))

    def edit2(c):
        for n in check_compose.APP_SERVICES:
            c["services"][n]["environment"]["CELERY_BROKER_URL"] = "redis://:pw@redis:6379/0"

    _edit_compose(project, edit2)
    assert any("no password in a Redis URL" in p for p in check_compose.problems(project))


def _settings(env: dict) -> dict:
    code = (
        "import json, os; from django.conf import settings as s; "
        "print(json.dumps({'broker': s.CELERY_BROKER_URL, 'cache': s.CACHES['default'], "
        "'env': os.environ.get('CELERY_BROKER_URL')}))"
    )
    base = {k: v for k, v in os.environ.items() if not k.startswith(("PYTEST_", "REDIS_"))}
    base.update(DYNERR_ENV="dev", DJANGO_SETTINGS_MODULE="dynerr_web.settings", **env)
    r = subprocess.run(
        [sys.executable, "-c", "import django; django.setup(); " + code],
        cwd=ROOT,
        env=base,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert r.returncode == 0, r.stderr
    import json

    return json.loads(r.stdout)


def test_the_redis_password_file_reaches_the_broker_and_the_cache(tmp_path):
    secret = tmp_path / "redis_password"
    secret.write_text("p@ss/word:1\n")  # characters a URL must escape
    got = _settings(
        {
            "REDIS_PASSWORD_FILE": str(secret),
            "CELERY_BROKER_URL": "redis://redis:6379/0",
            "CACHE_URL": "redis://redis:6379/1",
        }
    )
    assert got["broker"] == "redis://:p%40ss%2Fword%3A1@redis:6379/0"
    # Celery reads the variable before its setting: it carries the password too.
    assert got["env"] == got["broker"]
    from redis.connection import parse_url

    assert parse_url(got["broker"])["password"] == "p@ss/word:1"
    assert got["cache"]["LOCATION"] == "redis://:p%40ss%2Fword%3A1@redis:6379/1"
    assert parse_url(got["cache"]["LOCATION"])["password"] == "p@ss/word:1"
    assert parse_url(got["cache"]["LOCATION"])["db"] == 1


def test_without_a_redis_password_the_urls_are_left_as_they_are(tmp_path):
    got = _settings(
        {"CELERY_BROKER_URL": "redis://redis:6379/0", "CACHE_URL": "redis://redis:6379/1"}
    )
    assert got["broker"] == "redis://redis:6379/0"
    assert got["cache"]["LOCATION"] == "redis://redis:6379/1"


def test_make_run_gives_the_server_and_the_demo_a_site_url_from_its_addr():
    env = {k: v for k, v in os.environ.items() if k != "SITE_URL"}
    r = subprocess.run(
        ["make", "-n", "run", "ADDR=127.0.0.1:8123"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    lines = [line for line in r.stdout.splitlines() if "runlocal" in line or "demo_data" in line]
    assert len(lines) == 2, r.stdout
    for line in lines:
        assert "SITE_URL=http://127.0.0.1:8123 " in line
    assert lines[-1].endswith("runlocal 127.0.0.1:8123")
    # A SITE_URL given (the name others reach the lab by) wins over ADDR.
    env["SITE_URL"] = "https://dynerr.lab.example"
    r = subprocess.run(
        ["make", "-n", "run", "ADDR=0.0.0.0:8123"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    assert "SITE_URL=https://dynerr.lab.example .venv/bin/python manage.py runlocal" in r.stdout


def test_ci_runs_schemathesis_with_30_examples_per_operation():
    # Issue 19: the API's schemathesis run in CI uses 30 examples per operation (10 by default
    # locally). Read as bash would: the exports in force when ``make test`` runs.
    script = (ROOT / ".ci" / "run").read_text()
    before_tests = script.split("\nmake test\n", 1)[0]
    env = subprocess.run(
        [
            "bash",
            "-c",
            "\n".join(line for line in before_tests.splitlines() if line.startswith("export "))
            + '\nprintf %s "${DYNERR_SCHEMATHESIS_EXAMPLES:-}"',
        ],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    assert env.stdout == "30"
    test = (ROOT / "tests" / "web" / "api" / "test_schemathesis.py").read_text()
    assert 'os.environ.get("DYNERR_SCHEMATHESIS_EXAMPLES"' in test
