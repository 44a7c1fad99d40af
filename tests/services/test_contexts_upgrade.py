"""A database made before the contexts migrates forward with nothing but content-type renames
(issue 20 item 1), and keeps every stored hash.

``tests/fixtures/db_before_contexts.sql.gz`` is ``pg_dump --inserts`` of a PostgreSQL database
that the code before the contexts (git d8c55ee: thirteen apps) migrated and filled with
``manage.py demo_data`` (every kind of record the lab keeps, its audit trail and captures, the
content MACs under the demo's key). Here it is loaded into a database of its own and today's
code migrates it, in a process of its own as an upgrade does: first each context to its
``0002_content_types`` (the contexts' step), then to the latest migration. Then:

- the contexts' step runs only the five ``<context>.0002_content_types`` and changes no
  table: each context's ``0001`` is recorded as applied, never run, because every migration
  it ``replaces`` is;
- after the migrations added since (lab 0003 …), the schema (columns, constraints, indexes,
  triggers, functions) equals that of a database created from nothing by today's migrations;
- the audit chain verifies (``verify_audit_chain``), every stored hash and MAC is the one the
  old code wrote, and each verifies under today's code;
- the content types carry the context labels, so the roles' permissions and the admin log
  still point at their models.

PostgreSQL only; with ``DYNERR_REQUIRE_SERVICES=1`` anything else fails.
"""

from __future__ import annotations

import gzip
import os
import re
import secrets
import subprocess
import sys
from urllib.parse import urlsplit, urlunsplit

import psycopg
import pytest
from django.db import connection

from tests.services.conftest import REPO, unavailable, worker_database_url

pytestmark = pytest.mark.services

DUMP = REPO / "tests" / "fixtures" / "db_before_contexts.sql.gz"
CONTEXTS = ("registry", "lab", "testing", "certification", "insight")
FORMER_APPS = (
    "devices",
    "benches",
    "seastates",
    "standards",
    "benchruns",
    "references",
    "certificates",
    "stats",
    "notifications",
)

# What the schema is, read from the catalogue (no pg_dump needed): one row per column,
# constraint, index, trigger and dynerr function.
SCHEMA_QUERIES = (
    """SELECT table_name, column_name, data_type, is_nullable, coalesce(column_default, '')
       FROM information_schema.columns WHERE table_schema = 'public'""",
    """SELECT c.conrelid::regclass::text, c.conname, pg_get_constraintdef(c.oid)
       FROM pg_constraint c JOIN pg_namespace n ON n.oid = c.connamespace
       WHERE n.nspname = 'public'""",
    "SELECT tablename, indexname, indexdef FROM pg_indexes WHERE schemaname = 'public'",
    """SELECT tgrelid::regclass::text, tgname, pg_get_triggerdef(oid)
       FROM pg_trigger WHERE NOT tgisinternal""",
    """SELECT p.proname, pg_get_functiondef(p.oid) FROM pg_proc p
       JOIN pg_namespace n ON n.oid = p.pronamespace WHERE n.nspname = 'public'""",
)
# The stored hashes and MACs an auditor relies on.
HASH_QUERIES = {
    "audit": "SELECT seq, prev_hash, hash, mac FROM core_auditentry ORDER BY seq",
    "results": "SELECT id, content_sha256, content_mac FROM benchruns_analysisresult ORDER BY id",
    "raw files": "SELECT id, sha256, content_mac FROM benchruns_rawfile ORDER BY id",
    "certificates": """SELECT id, number, record_sha256, pdf_sha256, signature_hash, content_mac,
                       state_mac
                       FROM certificates_certificate ORDER BY id""",
    "captures": "SELECT id, table_name, row_pk, entry_seq FROM core_auditcapture ORDER BY id",
}
MAC_CHECK = """
from dynerr_web.certification.models import Certificate
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.testing.benchruns.models import AnalysisResult
rows = [*AnalysisResult.objects.all(), *RawFile.objects.all()]
bad = [r.pk for r in rows if r.content_mac != r.expected_mac()]
certs = Certificate.objects.exclude(content_mac="")
bad += [c.pk for c in certs if not c.mac_ok() or (c.state_mac and not c.state_mac_ok())]
print(len(rows) + certs.count(), len(bad))
"""


def _url(name: str) -> str:
    parts = urlsplit(worker_database_url())
    return urlunsplit(parts._replace(path=f"/{name}"))


def _admin(sql: str) -> None:
    with psycopg.connect(_url("postgres"), autocommit=True) as conn:
        conn.execute(sql)


def _manage(db: str, *args: str, var_dir) -> subprocess.CompletedProcess:
    env = {**os.environ, "DATABASE_URL": _url(db), "DYNERR_ENV": "dev"}
    env["DYNERR_VAR_DIR"] = str(var_dir)
    return subprocess.run(
        [sys.executable, "manage.py", *args],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )


def _rows(db: str, queries) -> list[set[tuple]]:
    with psycopg.connect(_url(db)) as conn:
        return [set(conn.execute(q).fetchall()) for q in queries]


def _canonical(rows: set[tuple]) -> set[tuple]:
    """The rows with casts and parentheses left out of each definition: a database loaded from
    ``pg_dump`` spells a CHECK's ``IN (...)`` with its casts in another order than the one
    ``migrate`` made (``ARRAY[('a'::varchar)::text]`` against ``(ARRAY['a'::varchar])::text[]``)."""
    cast = re.compile(r"::[a-z ]+(\[\])?|[()\s]")
    return {tuple(cast.sub("", v) if isinstance(v, str) else v for v in row) for row in rows}


@pytest.fixture
def databases():
    """An old database loaded from the dump and an empty one, both dropped afterwards."""
    if connection.vendor != "postgresql":
        unavailable(f"DATABASE_URL is not PostgreSQL (engine {connection.vendor})")
    tag = secrets.token_hex(4)
    old, fresh = f"dynerr_old_{tag}", f"dynerr_fresh_{tag}"
    for name in (old, fresh):
        _admin(f'CREATE DATABASE "{name}"')
    try:
        script = gzip.decompress(DUMP.read_bytes()).decode()
        with psycopg.connect(_url(old), autocommit=True) as conn:
            conn.execute(script)  # plain SQL of INSERTs: one simple-protocol round trip
        yield old, fresh
    finally:
        for name in (old, fresh):
            _admin(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


def test_an_old_database_migrates_forward_keeping_every_hash(databases, tmp_path):
    old, fresh = databases
    hashes_before = _rows(old, HASH_QUERIES.values())
    schema_before = _rows(old, SCHEMA_QUERIES)
    with psycopg.connect(_url(old)) as conn:
        applied_before = set(conn.execute("SELECT app, name FROM django_migrations").fetchall())
        group_perms_before = conn.execute(
            """SELECT g.name, p.codename, ct.model FROM auth_group_permissions gp
               JOIN auth_group g ON g.id = gp.group_id
               JOIN auth_permission p ON p.id = gp.permission_id
               JOIN django_content_type ct ON ct.id = p.content_type_id"""
        ).fetchall()
    assert {app for app, _ in applied_before} >= set(FORMER_APPS)  # the dump is the old layout
    assert not {app for app, _ in applied_before} & set(CONTEXTS)

    # The contexts' step: each context to its 0002, in one process.
    step = "; ".join(
        f'call_command("migrate", "{c}", "0002_content_types", interactive=False, verbosity=1)'
        for c in CONTEXTS
    )
    done = _manage(
        old,
        "shell",
        "-c",
        f"from django.core.management import call_command; {step}",
        var_dir=tmp_path / "old",
    )
    assert done.returncode == 0, done.stderr
    with psycopg.connect(_url(old)) as conn:
        applied = set(conn.execute("SELECT app, name FROM django_migrations").fetchall())
        labels = dict(
            conn.execute(
                "SELECT model, app_label FROM django_content_type WHERE app_label <> ALL(%s)",
                [["admin", "auth", "authtoken", "contenttypes", "sessions", "core", "rawfiles"]],
            ).fetchall()
        )
        group_perms_after = conn.execute(
            """SELECT g.name, p.codename, ct.model FROM auth_group_permissions gp
               JOIN auth_group g ON g.id = gp.group_id
               JOIN auth_permission p ON p.id = gp.permission_id
               JOIN django_content_type ct ON ct.id = p.content_type_id"""
        ).fetchall()
    # Nothing ran but the renames: each context's 0001 is recorded as applied (Django's
    # check of replacements), never run.
    recorded = {(c, n) for c in CONTEXTS for n in ("0001_initial", "0002_content_types")}
    assert applied - applied_before == recorded
    ran = [line for line in done.stdout.splitlines() if "Applying" in line]
    assert sorted(ran) == sorted(f"  Applying {c}.0002_content_types... OK" for c in CONTEXTS)
    # Every model's content type now carries its context's label; none is left behind.
    assert set(labels.values()) == set(CONTEXTS)
    assert labels["benchrun"] == "testing" and labels["impactreview"] == "certification"
    assert labels["runreference"] == "testing" and labels["referencestandard"] == "lab"
    assert sorted(group_perms_after) == sorted(group_perms_before)

    # The contexts' step changed no table; after the later migrations the schema is the one
    # a new database gets.
    assert _rows(old, SCHEMA_QUERIES) == schema_before
    rest = _manage(old, "migrate", "--noinput", "-v0", var_dir=tmp_path / "old")
    assert rest.returncode == 0, rest.stderr
    made = _manage(fresh, "migrate", "--noinput", "-v0", var_dir=tmp_path / "fresh")
    assert made.returncode == 0, made.stderr
    upgraded = _rows(old, SCHEMA_QUERIES)
    for got, want in zip(upgraded, _rows(fresh, SCHEMA_QUERIES), strict=True):
        got, want = _canonical(got), _canonical(want)
        assert got == want, (sorted(got - want)[:5], sorted(want - got)[:5])

    # Every stored hash is as the old code wrote it, and verifies under today's code.
    assert _rows(old, HASH_QUERIES.values()) == hashes_before
    assert all(hashes_before), "the dump holds audit entries, results, files and certificates"
    chain = _manage(old, "verify_audit_chain", var_dir=tmp_path / "old")
    assert chain.returncode == 0, chain.stdout + chain.stderr
    assert "chain intact" in chain.stdout
    macs = _manage(old, "shell", "-c", MAC_CHECK, var_dir=tmp_path / "old")
    assert macs.returncode == 0, macs.stderr
    checked, bad = map(int, macs.stdout.strip().splitlines()[-1].split())
    assert checked > 50 and bad == 0
