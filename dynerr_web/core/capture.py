"""Database-level capture of every write to an audited table (PostgreSQL).

The audit trail is written by Django signals (:mod:`.audit`), which ``QuerySet.update()``,
``bulk_create()``, a cascade's ``SET NULL`` and raw SQL never send. So, as django-pghistory
does, PostgreSQL row triggers are the capture layer: every INSERT, UPDATE (that changes the
row) and DELETE of an audited table, and of the many-to-many tables of audited models, writes
one row into ``core_auditcapture`` (who — database user and backend — which row, old and new
values, secrets and the result curves reduced to a digest). Each audit entry's INSERT is
captured too.

:func:`reconcile_capture` then ties each captured change to the audit entry the application
wrote for it — the first entry, from the same database session, after the change, about the
same object and action, with no other change of that row in between — and records every
change left without one as an audit entry of its own (``changes["captured"]`` names the
capture row and the database user). Those entries are hash-chained and MAC'd like any other,
so no change of a domain record escapes the trail; ``verify_audit_chain`` fails while any
captured change is still unrecorded. The beat task ``core.reconcile_audit_capture`` runs it
every minute.

Refusal is done by other triggers where a table is append-only (audit entries, raw files,
results, issued certificates). SQLite (development and tests only) has no capture layer:
there, bulk writes of raw files and results are refused by their QuerySet and bulk writes of
other models are not in the trail.
"""

from __future__ import annotations

from dataclasses import dataclass

from django.apps import apps
from django.db import connection, connections, transaction
from django.db.models.signals import post_migrate

from .audit import audit_label
from .models import AuditCapture, AuditEntry

__all__ = [
    "CAPTURE_TABLE",
    "PendingChange",
    "capture_sql",
    "captured_tables",
    "install_capture",
    "reconcile_capture",
    "unreconciled_changes",
]

CAPTURE_TABLE = "core_auditcapture"
AUDIT_TABLE = "core_auditentry"
#: Columns whose change alone the application does not audit (a login is not a change; a
#: worker's ``heartbeat_at`` is written every few seconds while it analyses, see
#: ``benchruns.services.heartbeat``): an UPDATE that changes only these is not captured.
IGNORED_COLUMNS = frozenset({"last_login", "heartbeat_at"})
#: Columns stored as a short digest in the capture (secrets, and the bulky result curves).
DIGEST_COLUMNS = ("password", "key", "secret", "curves")
#: Tables whose primary key is a secret (an API token's key): captured as ``sha256:<16 hex>``,
#: as :func:`.audit._identity` names it.
SECRET_PK_TABLES = frozenset({"authtoken_token"})
_ACTION = {
    "I": AuditEntry.Action.CREATE,
    "U": AuditEntry.Action.UPDATE,
    "D": AuditEntry.Action.DELETE,
}


def captured_tables() -> list[tuple[str, str, str, str, str]]:
    """``(table, model label, owner pk column, action or "", row pk column)`` per captured
    table.

    The audited models' own tables (action by operation) and their many-to-many tables,
    auto-created or an explicit ``through`` (owner = the model declaring the field, action
    ``update``, as the application's ``m2m_changed`` entries record them).
    """
    from .apps import AUDITED_APPS, AUDITED_EXTRA

    models = [m for label in AUDITED_APPS for m in apps.get_app_config(label).get_models()]
    models += [apps.get_model(name) for name in AUDITED_EXTRA]
    # An explicit ``through`` model (a run's raw-file links) is captured as the many-to-many
    # table it is, under its owner (the application's m2m_changed entries name the owner).
    throughs = {f.remote_field.through for m in models for f in m._meta.local_many_to_many}
    out = []
    for model in models:
        meta = model._meta
        if not meta.managed or meta.proxy or model in throughs:
            continue
        label = audit_label(model)
        out.append((meta.db_table, label, meta.pk.column, "", meta.pk.column))
        for f in meta.local_many_to_many:
            through = f.remote_field.through
            if through._meta.auto_created or through._meta.managed:
                owner_col = through._meta.get_field(f.m2m_field_name()).column
                out.append(
                    (
                        through._meta.db_table,
                        label,
                        owner_col,
                        str(AuditEntry.Action.UPDATE),
                        through._meta.pk.column,
                    )
                )
    return sorted(set(out))


def capture_sql(tables=None) -> list[str]:
    """PostgreSQL statements (idempotent) creating the capture functions and triggers."""
    tables = captured_tables() if tables is None else tables
    digest = " ".join(
        f"""IF j ? '{c}' THEN
    j := jsonb_set(j, '{{{c}}}', to_jsonb('sha256:' || left(encode(sha256(convert_to(
           j->>'{c}', 'UTF8')), 'hex'), 16)));
  END IF;"""
        for c in DIGEST_COLUMNS
    )
    secret = ", ".join(f"'{t}'" for t in sorted(SECRET_PK_TABLES))
    ignored = "ARRAY[" + ", ".join(f"'{c}'" for c in sorted(IGNORED_COLUMNS)) + "]"
    sql = [
        f"""CREATE OR REPLACE FUNCTION dynerr_capture_mask(j jsonb) RETURNS jsonb
LANGUAGE plpgsql IMMUTABLE AS $$
BEGIN
  IF j IS NULL THEN RETURN NULL; END IF;
  {digest}
  RETURN j;
END $$""",
        # Identifiers in these statements are this module's constants, never input.
        f"""CREATE OR REPLACE FUNCTION dynerr_capture() RETURNS trigger
LANGUAGE plpgsql AS $$
DECLARE
  o jsonb;
  n jsonb;
  pk text;
  owner text;
BEGIN
  IF TG_OP <> 'INSERT' THEN o := to_jsonb(OLD); END IF;
  IF TG_OP <> 'DELETE' THEN n := to_jsonb(NEW); END IF;
  pk := COALESCE(n, o) ->> TG_ARGV[3];
  owner := COALESCE(n, o) ->> TG_ARGV[1];
  IF TG_TABLE_NAME IN ({secret}) THEN
    pk := 'sha256:' || left(encode(sha256(convert_to(pk, 'UTF8')), 'hex'), 16);
    owner := pk;
  END IF;
  o := dynerr_capture_mask(o);
  n := dynerr_capture_mask(n);
  IF TG_OP = 'UPDATE' AND (o - {ignored}) = (n - {ignored}) THEN
    RETURN NULL;
  END IF;
  INSERT INTO {CAPTURE_TABLE} (at, table_name, op, row_pk, model, object_pk, action,
                               old_row, new_row, backend_pid, txid, db_user, from_capture)
  VALUES (clock_timestamp(), TG_TABLE_NAME, left(TG_OP, 1), pk, TG_ARGV[0], owner,
          COALESCE(NULLIF(TG_ARGV[2], ''),
                   CASE TG_OP WHEN 'INSERT' THEN 'create' WHEN 'UPDATE' THEN 'update'
                   ELSE 'delete' END),
          o, n, pg_backend_pid(), txid_current(), current_user, false);
  RETURN NULL;
END $$""",  # noqa: S608
        f"""CREATE OR REPLACE FUNCTION dynerr_capture_audit() RETURNS trigger
LANGUAGE plpgsql AS $$
BEGIN
  INSERT INTO {CAPTURE_TABLE} (at, table_name, op, row_pk, model, object_pk, action,
                               old_row, new_row, backend_pid, txid, db_user, from_capture,
                               entry_seq)
  VALUES (clock_timestamp(), TG_TABLE_NAME, 'I', NEW.seq::text, NEW.model, NEW.object_pk,
          NEW.action, NULL, NULL, pg_backend_pid(), txid_current(), current_user,
          NEW.changes ? 'captured', NEW.seq);
  RETURN NULL;
END $$""",  # noqa: S608
        f"""CREATE OR REPLACE FUNCTION {CAPTURE_TABLE}_guard() RETURNS trigger
LANGUAGE plpgsql AS $$
BEGIN
  IF TG_OP = 'UPDATE' AND OLD.entry_seq IS NULL
     AND (to_jsonb(NEW) - 'entry_seq') = (to_jsonb(OLD) - 'entry_seq') THEN
    RETURN NEW;
  END IF;
  RAISE EXCEPTION USING ERRCODE = 'restrict_violation',
    MESSAGE = 'captured changes are append-only: ' || TG_OP || ' of capture ' || OLD.id
              || ' refused';
END $$""",
        f"DROP TRIGGER IF EXISTS {CAPTURE_TABLE}_guard ON {CAPTURE_TABLE}",
        f"""CREATE TRIGGER {CAPTURE_TABLE}_guard BEFORE UPDATE OR DELETE ON {CAPTURE_TABLE}
FOR EACH ROW EXECUTE FUNCTION {CAPTURE_TABLE}_guard()""",
        f"DROP TRIGGER IF EXISTS dynerr_capture ON {AUDIT_TABLE}",
        f"""CREATE TRIGGER dynerr_capture AFTER INSERT ON {AUDIT_TABLE}
FOR EACH ROW EXECUTE FUNCTION dynerr_capture_audit()""",
    ]
    for table, label, owner_col, action, pk_col in tables:
        sql += [
            f'DROP TRIGGER IF EXISTS dynerr_capture ON "{table}"',
            f"""CREATE TRIGGER dynerr_capture AFTER INSERT OR UPDATE OR DELETE ON "{table}"
FOR EACH ROW EXECUTE FUNCTION dynerr_capture('{label}', '{owner_col}', '{action}', '{pk_col}')""",
        ]
    return sql


def uncapture_sql(tables=None) -> list[str]:
    tables = captured_tables() if tables is None else tables
    sql = [f'DROP TRIGGER IF EXISTS dynerr_capture ON "{t[0]}"' for t in tables]
    return [
        *sql,
        f"DROP TRIGGER IF EXISTS dynerr_capture ON {AUDIT_TABLE}",
        f"DROP TRIGGER IF EXISTS {CAPTURE_TABLE}_guard ON {CAPTURE_TABLE}",
        f"DROP FUNCTION IF EXISTS {CAPTURE_TABLE}_guard()",
        "DROP FUNCTION IF EXISTS dynerr_capture()",
        "DROP FUNCTION IF EXISTS dynerr_capture_audit()",
        "DROP FUNCTION IF EXISTS dynerr_capture_mask(jsonb)",
    ]


def install_capture(conn=None) -> None:
    """(Re-)create the capture triggers on every present captured table (PostgreSQL only)."""
    conn = conn or connection
    if conn.vendor != "postgresql":
        return
    present = set(conn.introspection.table_names())
    if CAPTURE_TABLE not in present or AUDIT_TABLE not in present:
        return
    tables = [t for t in captured_tables() if t[0] in present]
    with conn.cursor() as cur:
        for sql in capture_sql(tables):
            cur.execute(sql)


def _reinstall_after_migrate(sender, using="default", **kwargs):
    # A model or many-to-many table added by a later migration gets its trigger too.
    if getattr(sender, "label", None) != "core":
        return
    install_capture(connections[using])


post_migrate.connect(_reinstall_after_migrate, dispatch_uid="dynerr-audit-capture-post-migrate")


# ---- reconciliation -----------------------------------------------------------------------

_MATCH_SQL = f"""
SELECT c.id, (
  SELECT a.entry_seq FROM {CAPTURE_TABLE} a
  WHERE a.table_name = '{AUDIT_TABLE}' AND NOT a.from_capture
    AND a.backend_pid = c.backend_pid AND a.id > c.id
    AND a.model = c.model AND a.object_pk = c.object_pk AND a.action = c.action
    AND NOT EXISTS (SELECT 1 FROM {CAPTURE_TABLE} d
                    WHERE d.table_name = c.table_name AND d.row_pk = c.row_pk
                      AND d.backend_pid = c.backend_pid AND d.id > c.id AND d.id < a.id)
  ORDER BY a.id LIMIT 1) AS seq
FROM {CAPTURE_TABLE} c
WHERE c.entry_seq IS NULL AND c.table_name <> '{AUDIT_TABLE}'
  AND c.at <= clock_timestamp() - make_interval(secs => %s)
"""  # noqa: S608 (constants, not input)


@dataclass(frozen=True)
class PendingChange:
    """A captured change of an audited table that no audit entry records (yet)."""

    capture_id: int
    table: str
    op: str
    model: str
    object_pk: str
    db_user: str
    changes: dict

    def describe(self) -> str:
        cols = ", ".join(sorted(k for k in self.changes)) or "no column"
        verb = {"I": "INSERT into", "U": "UPDATE of", "D": "DELETE from"}[self.op]
        return (
            f"capture #{self.capture_id}: {verb} {self.table} row {self.object_pk} "
            f"({cols}) by database user {self.db_user}"
        )


def _diff(cap: AuditCapture) -> dict:
    old, new = cap.old_row or {}, cap.new_row or {}
    if cap.op == "I":
        return {k: [None, v] for k, v in new.items()}
    if cap.op == "D":
        return {k: [v, None] for k, v in old.items()}
    return {
        k: [old.get(k), new.get(k)]
        for k in sorted(set(old) | set(new))
        if old.get(k) != new.get(k) and k not in IGNORED_COLUMNS
    }


def _match(min_age_s: float, *, write: bool) -> list[int]:
    """Tie captured changes to the application's entries; return the ids left unmatched."""
    with connection.cursor() as cur:
        cur.execute(_MATCH_SQL, [min_age_s])
        rows = cur.fetchall()
        matched = [(seq, cid) for cid, seq in rows if seq is not None]
        if write and matched:
            cur.executemany(
                f"UPDATE {CAPTURE_TABLE} SET entry_seq = %s WHERE id = %s",  # noqa: S608
                matched,
            )
    return sorted(cid for cid, seq in rows if seq is None)


def unreconciled_changes(*, min_age_s: float = 0.0) -> list[PendingChange]:
    """Captured changes with no audit entry (read only; empty on SQLite)."""
    if connection.vendor != "postgresql":
        return []
    ids = _match(min_age_s, write=False)
    out = []
    for cap in AuditCapture.objects.filter(id__in=ids).order_by("id"):
        diff = _diff(cap)
        if diff:
            out.append(
                PendingChange(
                    cap.id, cap.table_name, cap.op, cap.model, cap.object_pk, cap.db_user, diff
                )
            )
    return out


def reconcile_capture(*, min_age_s: float = 0.0) -> int:
    """Record every captured change that has no audit entry; returns how many were recorded.

    Idempotent: a capture row is marked with the entry that covers it (``entry_seq``; 0 when
    it changed nothing the trail records, such as only ``last_login``), so it is looked at
    once. ``min_age_s`` leaves the newest changes alone, whose application entry may still
    be committing.
    """
    if connection.vendor != "postgresql":
        return 0
    from .audit import audit_context, audit_record

    with transaction.atomic():
        ids = _match(min_age_s, write=True)
    n = 0
    for cid in ids:
        with transaction.atomic():
            cap = AuditCapture.objects.select_for_update().get(pk=cid)
            if cap.entry_seq is not None:
                continue
            diff = _diff(cap)
            if not diff:
                cap.entry_seq = 0
                cap.save(update_fields=["entry_seq"])
                continue
            verb = {"I": "INSERT", "U": "UPDATE", "D": "DELETE"}[cap.op]
            captured = {
                "id": cap.id,
                "table": cap.table_name,
                "op": verb,
                "row_pk": cap.row_pk,
                "db_user": cap.db_user,
                "at": cap.at.isoformat(),
            }
            with audit_context(
                reason=f"captured by a database trigger: a {verb} of "
                f"{cap.table_name} made outside the application's audit "
                f"(bulk write or raw SQL) by database user "
                f"{cap.db_user}"
            ):
                entry = audit_record(
                    action=cap.action,
                    model=cap.model,
                    object_pk=cap.object_pk,
                    object_repr=f"{cap.model} {cap.object_pk} ({cap.table_name} row "
                    f"{cap.row_pk}, captured)",
                    changes={**diff, "captured": captured},
                )
            cap.entry_seq = entry.seq
            cap.save(update_fields=["entry_seq"])
            n += 1
    return n
