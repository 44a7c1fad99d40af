"""Create or refresh the restricted PostgreSQL role the application runs as.

Run as the database owner after ``migrate`` (the compose ``migrate`` service does both)::

    python manage.py db_runtime_role --role dynerr_app --password-file /run/secrets/db_app_password

The role may log in and SELECT, INSERT, UPDATE, DELETE rows and use the sequences of the
tables in the schema — nothing else: no TRUNCATE (it fires no row trigger, so it would bypass
the append-only audit, result and certificate triggers), no REFERENCES or TRIGGER, no DDL
(it owns nothing and may not CREATE in the schema). Default privileges give it the same on the
tables later migrations create. Running it again only re-grants and, with a password, resets
the password.

The capture table ``core_auditcapture`` is the exception: the role may only read it. Its rows
are written by the capture triggers' SECURITY DEFINER functions, and a change is marked as
recorded by the reconciler only through ``dynerr_capture_reconcile()`` (EXECUTE granted
here), whose link to the audit entry the table's guard checks (``core.capture``): the role
can neither forge a capture nor mark its own change as recorded.
"""

from __future__ import annotations

import re
from pathlib import Path

from django.core.management.base import BaseCommand, CommandError
from django.db import connection, transaction

from dynerr_web.core.capture import CAPTURE_TABLE, RECONCILE_FUNCTION

_NAME = re.compile(r"^[a-z_][a-z0-9_]{0,62}$")


class Command(BaseCommand):
    help = "Create/refresh the restricted runtime PostgreSQL role (SELECT/INSERT/UPDATE/DELETE)."

    def add_arguments(self, parser):
        parser.add_argument("--role", default="dynerr_app", help="role name (default dynerr_app)")
        parser.add_argument(
            "--password-file",
            default="",
            help="file holding the role's password (a compose secret)",
        )
        parser.add_argument("--schema", default="public")

    def handle(self, *args, role, password_file, schema, **opts):
        if connection.vendor != "postgresql":
            raise CommandError("db_runtime_role needs PostgreSQL (DATABASE_URL=postgres://…)")
        for what, name in (("role", role), ("schema", schema)):
            if not _NAME.match(name):
                raise CommandError(f"--{what} {name!r} is not a plain lower-case SQL name")
        password = None
        if password_file:
            try:
                password = Path(password_file).read_text().strip()
            except OSError as exc:
                raise CommandError(f"--password-file {password_file}: {exc}") from exc
            if len(password) < 16:
                raise CommandError("the runtime role's password must have 16 characters or more")
        owner = connection.settings_dict["USER"] or ""
        if owner == role:
            raise CommandError("run this as the owner of the tables, not as the runtime role")
        with transaction.atomic(), connection.cursor() as cur:
            cur.execute("SELECT 1 FROM pg_roles WHERE rolname = %s", [role])
            if cur.fetchone() is None:
                cur.execute(
                    f'CREATE ROLE "{role}" LOGIN NOSUPERUSER NOCREATEDB NOCREATEROLE '
                    "NOINHERIT NOREPLICATION NOBYPASSRLS"
                )
            else:
                cur.execute(
                    f'ALTER ROLE "{role}" LOGIN NOSUPERUSER NOCREATEDB NOCREATEROLE '
                    "NOINHERIT NOREPLICATION NOBYPASSRLS"
                )
            if password is not None:
                cur.execute(f'ALTER ROLE "{role}" PASSWORD %s', [password])
            cur.execute("SELECT current_database()")
            db = cur.fetchone()[0]
            q = f'"{schema}"'
            r = f'"{role}"'
            for sql in (
                f'GRANT CONNECT ON DATABASE "{db}" TO {r}',
                f"REVOKE CREATE ON SCHEMA {q} FROM PUBLIC",
                f"REVOKE ALL ON SCHEMA {q} FROM {r}",
                f"GRANT USAGE ON SCHEMA {q} TO {r}",
                f"REVOKE ALL ON ALL TABLES IN SCHEMA {q} FROM {r}",
                f"GRANT SELECT, INSERT, UPDATE, DELETE ON ALL TABLES IN SCHEMA {q} TO {r}",
                f"REVOKE ALL ON ALL SEQUENCES IN SCHEMA {q} FROM {r}",
                f"GRANT USAGE, SELECT ON ALL SEQUENCES IN SCHEMA {q} TO {r}",
                f"ALTER DEFAULT PRIVILEGES IN SCHEMA {q} "
                f"GRANT SELECT, INSERT, UPDATE, DELETE ON TABLES TO {r}",
                f"ALTER DEFAULT PRIVILEGES IN SCHEMA {q} GRANT USAGE, SELECT ON SEQUENCES TO {r}",
            ):
                cur.execute(sql)
            capture = self._capture_only_through_reconciler(cur, q, r)
            cur.execute("SELECT count(*) FROM pg_tables WHERE schemaname = %s", [schema])
            n = cur.fetchone()[0]
        self.stdout.write(
            f"role {role}: SELECT/INSERT/UPDATE/DELETE on {n} tables of {schema} "
            f"in {db} (no TRUNCATE, no DDL){capture}{'; password set' if password else ''}"
        )

    @staticmethod
    def _capture_only_through_reconciler(cur, q: str, r: str) -> str:
        cur.execute(
            "SELECT to_regclass(%s), to_regprocedure(%s)",
            [
                f"{q}.{CAPTURE_TABLE}",
                f"{q}.{RECONCILE_FUNCTION}(bigint, bigint)",
            ],
        )
        table, function = cur.fetchone()
        if table is None or function is None:
            raise CommandError(
                "run migrate first: the audit capture table or its functions are missing"
            )
        cur.execute(f"REVOKE INSERT, UPDATE, DELETE ON {q}.{CAPTURE_TABLE} FROM {r}")
        cur.execute(f"GRANT EXECUTE ON FUNCTION {q}.{RECONCILE_FUNCTION}(bigint, bigint) TO {r}")
        return f"; {CAPTURE_TABLE} read-only (marked only through {RECONCILE_FUNCTION})"
