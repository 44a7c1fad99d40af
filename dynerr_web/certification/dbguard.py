"""Database triggers that keep issued certificates unchanged and the numbering monotonic.

The model (``Certificate.save``) and the services already refuse; these triggers make the
database refuse too, so raw SQL, ``QuerySet.update()`` and other clients cannot edit an
issued certificate either (ISO/IEC 17025 §7.8.8: a correction is a new certificate).

* An issued or revoked row may be updated only by the revoke transition (``issued`` →
  ``revoked``, changing nothing but :data:`~.models.REVOKE_COLUMNS`: the standing and its
  ``state_mac``), or by a no-op update. So the runtime role can never turn a revoked
  certificate back into ``issued`` or rewrite a revocation; the table owner, who can lift
  the triggers, can, but without the key the ``state_mac`` no longer matches.
* An issued or revoked row cannot be deleted.
* A year's counter only moves up by one.
* A software validation report (``ValidationReport``) and a type-test report
  (``TypeTestReport``) are never updated or deleted (:func:`append_only_sql`).

PostgreSQL compares whole rows as ``jsonb`` (so a column added later is covered without
changing the trigger); SQLite lists the columns, and the triggers are re-created after every
``migrate`` with the current columns (``apps.py``).
"""

from __future__ import annotations

from collections.abc import Iterable

from dynerr_web.core.audit import GUARD_FUNCTION

__all__ = [
    "CERT_TABLE",
    "COUNTER_TABLE",
    "TYPETEST_REPORT_TABLE",
    "VALIDATION_TABLE",
    "append_only_sql",
    "append_only_unsql",
    "guard_sql",
    "install_guard",
    "install_typetest_report_guard",
    "install_validation_guard",
    "typetest_report_unguard_sql",
    "unguard_sql",
    "validation_guard_sql",
    "validation_unguard_sql",
]

CERT_TABLE = "certificates_certificate"
COUNTER_TABLE = "certificates_certificatecounter"
_FINAL = "('issued', 'revoked')"


def guard_sql(vendor: str, columns: Iterable[str], revoke_columns: Iterable[str]) -> list[str]:
    """SQL creating the triggers for ``vendor`` (``postgresql`` or ``sqlite``)."""
    columns = list(columns)
    revoke_columns = list(revoke_columns)
    if vendor == "postgresql":
        rc = ", ".join(f"'{c}'" for c in revoke_columns)
        return [
            f"""CREATE OR REPLACE FUNCTION {CERT_TABLE}_immutable() RETURNS trigger
LANGUAGE plpgsql AS $$
DECLARE
  rc text[] := ARRAY[{rc}];
BEGIN
  IF TG_OP = 'DELETE' THEN
    IF OLD.state IN {_FINAL} THEN
      RAISE EXCEPTION USING ERRCODE = 'restrict_violation',
        MESSAGE = 'certificate ' || OLD.number || ' is ' || OLD.state
                  || ' and cannot be deleted';
    END IF;
    RETURN OLD;
  END IF;
  IF OLD.state NOT IN {_FINAL} OR to_jsonb(NEW) = to_jsonb(OLD) THEN
    RETURN NEW;
  END IF;
  IF OLD.state = 'issued' AND NEW.state = 'revoked'
     AND (to_jsonb(NEW) - rc) = (to_jsonb(OLD) - rc) THEN
    RETURN NEW;
  END IF;
  RAISE EXCEPTION USING ERRCODE = 'restrict_violation',
    MESSAGE = 'certificate ' || OLD.number || ' is ' || OLD.state
              || ': it cannot be changed, only revoked';
END $$""",
            f"DROP TRIGGER IF EXISTS {CERT_TABLE}_immutable ON {CERT_TABLE}",
            f"""CREATE TRIGGER {CERT_TABLE}_immutable BEFORE UPDATE OR DELETE ON {CERT_TABLE}
FOR EACH ROW EXECUTE FUNCTION {CERT_TABLE}_immutable()""",
            f"""CREATE OR REPLACE FUNCTION {COUNTER_TABLE}_monotonic() RETURNS trigger
LANGUAGE plpgsql AS $$
BEGIN
  IF NEW.year = OLD.year AND NEW.last = OLD.last + 1 THEN
    RETURN NEW;
  END IF;
  RAISE EXCEPTION USING ERRCODE = 'restrict_violation',
    MESSAGE = 'certificate numbers only move up by one';
END $$""",
            f"DROP TRIGGER IF EXISTS {COUNTER_TABLE}_monotonic ON {COUNTER_TABLE}",
            f"""CREATE TRIGGER {COUNTER_TABLE}_monotonic BEFORE UPDATE ON {COUNTER_TABLE}
FOR EACH ROW EXECUTE FUNCTION {COUNTER_TABLE}_monotonic()""",
        ]
    if vendor == "sqlite":
        others = [c for c in columns if c not in revoke_columns]
        same_others = " AND ".join(f'NEW."{c}" IS OLD."{c}"' for c in others)
        same_revoke = " AND ".join(f'NEW."{c}" IS OLD."{c}"' for c in revoke_columns)
        return [
            f"DROP TRIGGER IF EXISTS {CERT_TABLE}_no_update",
            f"DROP TRIGGER IF EXISTS {CERT_TABLE}_no_delete",
            f"DROP TRIGGER IF EXISTS {COUNTER_TABLE}_monotonic",
            f"""CREATE TRIGGER {CERT_TABLE}_no_update BEFORE UPDATE ON {CERT_TABLE}
FOR EACH ROW WHEN OLD.state IN {_FINAL} AND NOT (
  ({same_others} AND {same_revoke})
  OR (OLD.state = 'issued' AND NEW.state = 'revoked' AND {same_others}))
BEGIN SELECT RAISE(ABORT, 'an issued certificate cannot be changed, only revoked'); END""",
            f"""CREATE TRIGGER {CERT_TABLE}_no_delete BEFORE DELETE ON {CERT_TABLE}
FOR EACH ROW WHEN OLD.state IN {_FINAL} AND {GUARD_FUNCTION}()
BEGIN SELECT RAISE(ABORT, 'an issued certificate cannot be deleted'); END""",
            f"""CREATE TRIGGER {COUNTER_TABLE}_monotonic BEFORE UPDATE ON {COUNTER_TABLE}
FOR EACH ROW WHEN NOT (NEW.year IS OLD.year AND NEW.last = OLD.last + 1)
BEGIN SELECT RAISE(ABORT, 'certificate numbers only move up by one'); END""",
        ]
    return []


def unguard_sql(vendor: str) -> list[str]:
    if vendor == "postgresql":
        return [
            f"DROP TRIGGER IF EXISTS {CERT_TABLE}_immutable ON {CERT_TABLE}",
            f"DROP FUNCTION IF EXISTS {CERT_TABLE}_immutable()",
            f"DROP TRIGGER IF EXISTS {COUNTER_TABLE}_monotonic ON {COUNTER_TABLE}",
            f"DROP FUNCTION IF EXISTS {COUNTER_TABLE}_monotonic()",
        ]
    if vendor == "sqlite":
        return [
            f"DROP TRIGGER IF EXISTS {CERT_TABLE}_no_update",
            f"DROP TRIGGER IF EXISTS {CERT_TABLE}_no_delete",
            f"DROP TRIGGER IF EXISTS {COUNTER_TABLE}_monotonic",
        ]
    return []


def install_guard(conn, *, certificate_model, revoke_columns) -> None:
    """(Re-)create the triggers on ``conn`` for the given (live or historical) model."""
    columns = [f.column for f in certificate_model._meta.concrete_fields]
    with conn.cursor() as cur:
        if conn.vendor == "sqlite":
            # SQLite's triggers name columns: only those the table has now (a migration
            # run backwards may have dropped one the models still have, e.g. state_mac).
            present = {c.name for c in conn.introspection.get_table_description(cur, CERT_TABLE)}
            columns = [c for c in columns if c in present]
        # An earlier migration's model lacks the revoke columns added later (state_mac, 0006).
        revoke_columns = [c for c in revoke_columns if c in columns]
        for sql in guard_sql(conn.vendor, columns, revoke_columns):
            cur.execute(sql)


# ---- validation reports: append-only ---------------------------------------------------------

VALIDATION_TABLE = "certification_validationreport"


def append_only_sql(vendor: str, table: str, columns: Iterable[str], what: str) -> list[str]:
    """SQL making `table` append-only: an UPDATE that changes something and any DELETE are
    refused (SQLite's DELETE trigger lets the test flush through). `what` names a row in the
    refusal ("validation report"); the plural adds an "s"."""
    t = table
    if vendor == "postgresql":
        return [
            f"""CREATE OR REPLACE FUNCTION {t}_append_only() RETURNS trigger
LANGUAGE plpgsql AS $$
BEGIN
  IF TG_OP = 'UPDATE' AND to_jsonb(NEW) = to_jsonb(OLD) THEN
    RETURN NEW;
  END IF;
  RAISE EXCEPTION USING ERRCODE = 'restrict_violation',
    MESSAGE = '{what} ' || OLD.number || ' is kept unchanged: ' || TG_OP || ' refused';
END $$""",
            f"DROP TRIGGER IF EXISTS {t}_append_only ON {t}",
            f"""CREATE TRIGGER {t}_append_only BEFORE UPDATE OR DELETE ON {t}
FOR EACH ROW EXECUTE FUNCTION {t}_append_only()""",
        ]
    if vendor == "sqlite":
        same = " AND ".join(f'NEW."{c}" IS OLD."{c}"' for c in columns)
        return [
            f"DROP TRIGGER IF EXISTS {t}_no_update",
            f"DROP TRIGGER IF EXISTS {t}_no_delete",
            f"""CREATE TRIGGER {t}_no_update BEFORE UPDATE ON {t}
FOR EACH ROW WHEN NOT ({same})
BEGIN SELECT RAISE(ABORT, '{what}s are kept unchanged: UPDATE refused'); END""",
            f"""CREATE TRIGGER {t}_no_delete BEFORE DELETE ON {t}
FOR EACH ROW WHEN {GUARD_FUNCTION}()
BEGIN SELECT RAISE(ABORT, '{what}s are kept unchanged: DELETE refused'); END""",
        ]
    return []


def append_only_unsql(vendor: str, table: str) -> list[str]:
    """SQL removing :func:`append_only_sql`'s triggers from `table`."""
    t = table
    if vendor == "postgresql":
        return [
            f"DROP TRIGGER IF EXISTS {t}_append_only ON {t}",
            f"DROP FUNCTION IF EXISTS {t}_append_only()",
        ]
    if vendor == "sqlite":
        return [f"DROP TRIGGER IF EXISTS {t}_no_update", f"DROP TRIGGER IF EXISTS {t}_no_delete"]
    return []


def validation_guard_sql(vendor: str, columns: Iterable[str]) -> list[str]:
    """SQL making validation reports append-only (:func:`append_only_sql`)."""
    return append_only_sql(vendor, VALIDATION_TABLE, columns, "validation report")


def validation_unguard_sql(vendor: str) -> list[str]:
    return append_only_unsql(vendor, VALIDATION_TABLE)


def install_validation_guard(conn, *, report_model) -> None:
    """(Re-)create the validation reports' triggers on ``conn`` for the (live or historical)
    model."""
    columns = [f.column for f in report_model._meta.concrete_fields]
    with conn.cursor() as cur:
        for sql in validation_guard_sql(conn.vendor, columns):
            cur.execute(sql)


# ---- type-test reports: append-only ----------------------------------------------------------

TYPETEST_REPORT_TABLE = "certification_typetestreport"


def install_typetest_report_guard(conn, *, report_model) -> None:
    """(Re-)create the type-test reports' triggers on ``conn`` (live or historical model)."""
    columns = [f.column for f in report_model._meta.concrete_fields]
    with conn.cursor() as cur:
        for sql in append_only_sql(conn.vendor, TYPETEST_REPORT_TABLE, columns, "type-test report"):
            cur.execute(sql)


def typetest_report_unguard_sql(vendor: str) -> list[str]:
    return append_only_unsql(vendor, TYPETEST_REPORT_TABLE)
