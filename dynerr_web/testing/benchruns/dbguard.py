"""Database triggers that make raw-file and analysis-result rows append-only.

``RawFile`` and ``AnalysisResult`` refuse changes in ``save()``/``delete()`` and in their
QuerySet; these triggers make the database refuse too, so raw SQL and other clients cannot
change what certificates rest on (the pattern of ``certificates/dbguard.py``):

* UPDATE is refused unless it changes nothing;
* DELETE is refused.

PostgreSQL compares whole rows as ``jsonb``; SQLite lists the columns, and its triggers are
re-created after every ``migrate`` with the current columns (``apps.py``). SQLite's DELETE
trigger calls ``dynerr_guard_on()`` so the test flush may empty the tables
(:data:`dynerr_web.core.audit.GUARDED_TABLES`). Whoever can drop a trigger can still change
a row: that is what the hash checks of :mod:`.integrity` detect.
"""

from __future__ import annotations

from collections.abc import Iterable

from dynerr_web.core.audit import GUARD_FUNCTION

__all__ = ["RAW_TABLE", "RESULT_TABLE", "TABLES", "guard_sql", "install_guard", "unguard_sql"]

RAW_TABLE = "benchruns_rawfile"
RESULT_TABLE = "benchruns_analysisresult"
TABLES = (RAW_TABLE, RESULT_TABLE)
_WHAT = {RAW_TABLE: "raw file", RESULT_TABLE: "analysis result"}


def guard_sql(vendor: str, columns: dict[str, Iterable[str]]) -> list[str]:
    """SQL creating the triggers for ``vendor``; ``columns`` maps each table to its columns."""
    out: list[str] = []
    if vendor == "postgresql":
        for table in TABLES:
            what = _WHAT[table]
            out += [
                f"""CREATE OR REPLACE FUNCTION {table}_append_only() RETURNS trigger
LANGUAGE plpgsql AS $$
BEGIN
  IF TG_OP = 'UPDATE' AND to_jsonb(NEW) = to_jsonb(OLD) THEN
    RETURN NEW;
  END IF;
  RAISE EXCEPTION USING ERRCODE = 'restrict_violation',
    MESSAGE = '{what} rows are append-only: ' || TG_OP || ' of row ' || OLD.id || ' refused';
END $$""",
                f"DROP TRIGGER IF EXISTS {table}_append_only ON {table}",
                f"""CREATE TRIGGER {table}_append_only BEFORE UPDATE OR DELETE ON {table}
FOR EACH ROW EXECUTE FUNCTION {table}_append_only()""",
            ]
        return out
    if vendor == "sqlite":
        for table in TABLES:
            what = _WHAT[table]
            same = " AND ".join(f'NEW."{c}" IS OLD."{c}"' for c in columns[table])
            out += [
                f"DROP TRIGGER IF EXISTS {table}_no_update",
                f"DROP TRIGGER IF EXISTS {table}_no_delete",
                f"""CREATE TRIGGER {table}_no_update BEFORE UPDATE ON {table}
FOR EACH ROW WHEN NOT ({same})
BEGIN SELECT RAISE(ABORT, '{what} rows are append-only: UPDATE refused'); END""",
                f"""CREATE TRIGGER {table}_no_delete BEFORE DELETE ON {table}
FOR EACH ROW WHEN {GUARD_FUNCTION}()
BEGIN SELECT RAISE(ABORT, '{what} rows are append-only: DELETE refused'); END""",
            ]
        return out
    return out


def unguard_sql(vendor: str) -> list[str]:
    out: list[str] = []
    for table in TABLES:
        if vendor == "postgresql":
            out += [
                f"DROP TRIGGER IF EXISTS {table}_append_only ON {table}",
                f"DROP FUNCTION IF EXISTS {table}_append_only()",
            ]
        elif vendor == "sqlite":
            out += [
                f"DROP TRIGGER IF EXISTS {table}_no_update",
                f"DROP TRIGGER IF EXISTS {table}_no_delete",
            ]
    return out


def install_guard(conn, *, raw_model, result_model) -> None:
    """(Re-)create the triggers on ``conn`` for the given (live or historical) models."""
    columns: dict[str, Iterable[str]] = {
        RAW_TABLE: [f.column for f in raw_model._meta.concrete_fields],
        RESULT_TABLE: [f.column for f in result_model._meta.concrete_fields],
    }
    with conn.cursor() as cur:
        for sql in guard_sql(conn.vendor, columns):
            cur.execute(sql)
