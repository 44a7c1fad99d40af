"""The README's shell commands run as written on the `make run` set-up."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _manage_py_lines() -> list[str]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```sh\n(.*?)```", text, re.S)
    return [
        line
        for b in blocks
        for line in b.splitlines()
        if "manage.py" in line and not line.lstrip().startswith("#")
    ]


def _manage_py_check(**extra) -> subprocess.CompletedProcess:
    env = {
        k: v
        for k, v in os.environ.items()
        if k
        not in {
            "DYNERR_ENV",
            "SECRET_KEY",
            "SECRET_KEY_FILE",
            "PYTEST_VERSION",
            "PYTEST_CURRENT_TEST",
            "ALLOWED_HOSTS",
            "DATABASE_URL",
        }
    }
    env.update(extra)
    return subprocess.run(
        [sys.executable, "manage.py", "check"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )


def test_manage_py_on_a_developer_machine_uses_the_dev_defaults():
    proc = _manage_py_check(DYNERR_VAR_DIR="/tmp/dynerr-readme-test")
    assert proc.returncode == 0, proc.stderr


def test_manage_py_on_a_host_with_a_production_secret_stays_in_production():
    # A secret but no ALLOWED_HOSTS: production refuses to start, so it was not dev.
    proc = _manage_py_check(SECRET_KEY="s" * 20 + "-a-production-secret-0123456789abcdefghij")
    assert proc.returncode != 0
    assert "ALLOWED_HOSTS" in proc.stderr


def test_every_readme_manage_py_command_names_its_environment():
    lines = _manage_py_lines()
    assert lines, "the README shows manage.py commands"
    for line in lines:
        # In the containers .env sets DYNERR_ENV; on the host the command must say dev.
        assert "docker compose" in line or "DYNERR_ENV=" in line, line
