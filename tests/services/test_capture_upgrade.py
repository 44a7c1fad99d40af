"""A database migrated before the reconciler-only guard gets it on ``migrate`` (issue 19 item 1).

``core.0005_auditcapture`` installs the capture functions when it runs; a database that had
applied it under the earlier code kept the guard that let any role with UPDATE on
``core_auditcapture`` set ``entry_seq`` on an unreconciled row (the attack of the issue), and
had no ``dynerr_capture_reconcile()`` (the reconciler failed, ``db_runtime_role`` refused).
Here the test database is put back in that state — the earlier guard's text, the two
functions dropped, the runtime role granted UPDATE as the earlier ``db_runtime_role`` did — and
``manage.py migrate`` is run in a process of its own, as the upgrade does. Then the attack is
refused by the guard even with that grant, and ``db_runtime_role`` runs and takes the grant
away.

PostgreSQL only; with ``DYNERR_REQUIRE_SERVICES=1`` anything else fails.
"""

from __future__ import annotations

import io
import os
import secrets
import subprocess
import sys

import pytest
from django.core.management import call_command
from django.db import DatabaseError, connection, transaction

from dynerr_web.core import roles
from dynerr_web.core.capture import install_capture
from dynerr_web.core.models import AuditCapture
from tests.services.conftest import REPO, unavailable, worker_database_url
from tests.web import factories as F

pytestmark = pytest.mark.services

# core_auditcapture_guard() as core.0005 installed it before issue 19 (git 228473d).
OLD_GUARD = """CREATE OR REPLACE FUNCTION core_auditcapture_guard() RETURNS trigger
LANGUAGE plpgsql AS $$
BEGIN
  IF TG_OP = 'UPDATE' AND OLD.entry_seq IS NULL
     AND (to_jsonb(NEW) - 'entry_seq') = (to_jsonb(OLD) - 'entry_seq') THEN
    RETURN NEW;
  END IF;
  RAISE EXCEPTION USING ERRCODE = 'restrict_violation',
    MESSAGE = 'captured changes are append-only: ' || TG_OP || ' of capture ' || OLD.id
              || ' refused';
END $$"""


def _manage(*args: str) -> subprocess.CompletedProcess:
    env = {
        **os.environ,
        "DATABASE_URL": worker_database_url(),
        "DYNERR_ENV": "dev",
    }
    return subprocess.run(
        [sys.executable, "manage.py", *args],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )


def _functions() -> set[str]:
    with connection.cursor() as cur:
        cur.execute("SELECT proname FROM pg_proc WHERE proname LIKE 'dynerr_capture%%'")
        return {r[0] for r in cur.fetchall()}


@pytest.mark.django_db(transaction=True)
def test_an_old_database_gets_the_reconciler_only_guard_on_migrate():
    if connection.vendor != "postgresql":
        unavailable(f"DATABASE_URL is not PostgreSQL (engine {connection.vendor})")
    role = f"dynerr_up_{secrets.token_hex(4)}"
    try:
        # The state of a database migrated by the earlier code (core 0007 not applied).
        done = _manage("migrate", "core", "0006", "-v0")
        assert done.returncode == 0, done.stderr
        with connection.cursor() as cur:
            cur.execute(OLD_GUARD)
            cur.execute("DROP FUNCTION IF EXISTS dynerr_capture_reconcile(bigint, bigint)")
            cur.execute("DROP FUNCTION IF EXISTS dynerr_capture_link_ok(core_auditcapture, bigint)")
            cur.execute(f'CREATE ROLE "{role}" NOLOGIN NOINHERIT')
            cur.execute(
                f'GRANT SELECT, INSERT, UPDATE, DELETE ON ALL TABLES IN SCHEMA public TO "{role}"'
            )
        assert "dynerr_capture_reconcile" not in _functions()

        done = _manage("migrate", "-v0")
        assert done.returncode == 0, done.stderr
        assert {"dynerr_capture_reconcile", "dynerr_capture_link_ok"} <= _functions()

        F.make_user(role=roles.QA_OPERATOR)  # an unreconciled change (the user's INSERT)
        pending = AuditCapture.objects.filter(entry_seq__isnull=True).exclude(
            table_name="core_auditentry"
        )
        cid = pending.values_list("id", flat=True).first()
        assert cid is not None
        # Even with the earlier grant, the guard refuses marking a real change as nothing.
        with (
            pytest.raises(DatabaseError, match="does not record this change"),
            transaction.atomic(),
            connection.cursor() as cur,
        ):
            cur.execute(f'SET ROLE "{role}"')
            cur.execute("UPDATE core_auditcapture SET entry_seq = 0 WHERE id = %s", [cid])
        # And db_runtime_role now runs, leaving the role only the reconciler's function.
        out = io.StringIO()
        call_command("db_runtime_role", "--role", role, stdout=out)
        assert "core_auditcapture read-only" in out.getvalue()
        with (
            pytest.raises(DatabaseError, match="permission denied"),
            transaction.atomic(),
            connection.cursor() as cur,
        ):
            cur.execute(f'SET ROLE "{role}"')
            cur.execute("UPDATE core_auditcapture SET entry_seq = 0 WHERE id = %s", [cid])
        assert AuditCapture.objects.get(id=cid).entry_seq is None
    finally:
        install_capture()
        with connection.cursor() as cur:
            cur.execute("SELECT 1 FROM pg_roles WHERE rolname = %s", [role])
            if cur.fetchone():
                cur.execute(f'DROP OWNED BY "{role}"')
                cur.execute(f'DROP ROLE "{role}"')
