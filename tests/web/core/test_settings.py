"""Settings fail loudly on what they cannot use, and production refuses insecure defaults."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]


def _check(env: dict, *args: str) -> subprocess.CompletedProcess:
    base = {k: v for k, v in os.environ.items() if k not in {"PYTEST_VERSION", "DATABASE_URL"}}
    base.update(env)
    return subprocess.run(
        [sys.executable, "manage.py", "check", *args],
        cwd=ROOT,
        env=base,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )


PROD = {
    "DYNERR_ENV": "prod",
    "SECRET_KEY": "k" * 20 + "-production-secret-from-the-environment-0123456789",
    "ALLOWED_HOSTS": "dynerr.example.org",
    "AUDIT_HMAC_KEY": "audit-hmac-key-from-a-secret-file-0123456789",
    "DYNERR_VAR_DIR": "/tmp/dynerr-settings-test",
    "CACHE_URL": "redis://127.0.0.1:6379/7",
}


def test_production_without_a_secret_key_refuses_to_start():
    env = dict(PROD)
    env["SECRET_KEY"] = ""
    r = _check(env)
    assert r.returncode != 0
    assert "SECRET_KEY" in r.stderr


def test_production_without_allowed_hosts_refuses_to_start():
    env = dict(PROD)
    env["ALLOWED_HOSTS"] = ""
    r = _check(env)
    assert r.returncode != 0 and "ALLOWED_HOSTS" in r.stderr


def test_production_without_an_audit_hmac_key_refuses_to_start():
    env = dict(PROD)
    env["AUDIT_HMAC_KEY"] = ""
    r = _check(env)
    assert r.returncode != 0 and "AUDIT_HMAC_KEY" in r.stderr


def test_the_audit_hmac_key_may_come_from_a_secret_file(tmp_path):
    key = tmp_path / "audit_hmac_key"
    key.write_text("k" * 40 + "\n")
    env = dict(PROD)
    env["AUDIT_HMAC_KEY"] = ""
    env["AUDIT_HMAC_KEY_FILE"] = str(key)
    r = _check(env)
    assert r.returncode == 0, r.stderr


def test_an_unknown_environment_name_is_refused():
    r = _check({"DYNERR_ENV": "staging"})
    assert r.returncode != 0 and "DYNERR_ENV" in r.stderr


def test_check_deploy_is_clean_under_production_settings():
    r = _check(PROD, "--deploy", "--fail-level", "WARNING")
    assert r.returncode == 0, r.stdout + r.stderr


def test_production_refuses_a_per_process_cache():
    # Lockout and throttle counters in one gunicorn worker's memory are no lockout at all.
    for url in ("", "locmemcache://", "dummycache://"):
        env = dict(PROD)
        env["CACHE_URL"] = url
        r = _check(env)
        assert r.returncode != 0 and "CACHE_URL" in r.stderr, url


def test_sessions_end_with_the_browser_and_after_an_idle_hour(settings):
    assert settings.SESSION_EXPIRE_AT_BROWSER_CLOSE is True
    assert settings.SESSION_SAVE_EVERY_REQUEST is True  # renewed per request: an idle timeout
    assert settings.SESSION_COOKIE_AGE == 3600
