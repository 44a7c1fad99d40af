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

import json
import re
from dataclasses import dataclass
from typing import cast

from django.apps import apps
from django.db import connection, connections, transaction
from django.db.models import ForeignKey, Model
from django.db.models.signals import post_migrate

from .audit import audit_label
from .models import AuditCapture, AuditEntry

__all__ = [
    "CAPTURE_TABLE",
    "PendingChange",
    "capture_sql",
    "captured_tables",
    "install_capture",
    "link_problems",
    "reconcile_capture",
    "unreconciled_changes",
]

CAPTURE_TABLE = "core_auditcapture"
AUDIT_TABLE = "core_auditentry"
#: ``dynerr_capture_reconcile(capture id, entry seq)``: marks a capture recorded (SECURITY
#: DEFINER; the runtime role may EXECUTE it, see ``db_runtime_role``).
RECONCILE_FUNCTION = "dynerr_capture_reconcile"
#: The role that made a change: the one SET ROLE chose, else the login role (inside a
#: SECURITY DEFINER function ``current_user`` is the function's owner).
_DB_USER = "COALESCE(NULLIF(current_setting('role'), 'none'), session_user)"
_RECONCILE_LOCK = 727002  # pg_advisory_xact_lock key (the chain's is 727001)
_SQL_NAME = re.compile(r"^[a-z_][a-z0-9_]{0,62}$")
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
    out: list[tuple[str, str, str, str, str]] = []
    for model in models:
        meta = model._meta
        if not meta.managed or meta.proxy or model in throughs:
            continue
        label = audit_label(model)
        pk_col = meta.pk.column
        assert pk_col is not None  # a primary key is a concrete field: it has a column
        out.append((meta.db_table, label, pk_col, "", pk_col))
        for f in meta.local_many_to_many:
            # set (auto-created or given) on every many-to-many field once the apps are loaded
            through = cast(type[Model], f.remote_field.through)
            if through._meta.auto_created or through._meta.managed:
                owner = cast(ForeignKey, through._meta.get_field(f.m2m_field_name()))
                owner_col = owner.column
                row_col = through._meta.pk.column
                assert owner_col is not None and row_col is not None  # concrete fields: columns
                out.append(
                    (
                        through._meta.db_table,
                        label,
                        owner_col,
                        str(AuditEntry.Action.UPDATE),
                        row_col,
                    )
                )
    return sorted(set(out))


def capture_sql(tables=None, *, schema: str = "public") -> list[str]:
    """PostgreSQL statements (idempotent) creating the capture functions and triggers.

    The functions writing ``core_auditcapture`` are ``SECURITY DEFINER`` (they run as their
    owner, the role that migrates), so the runtime role needs, and gets, no INSERT, UPDATE
    or DELETE on it (``db_runtime_role``): it can neither forge a capture row nor mark one
    recorded except through :data:`RECONCILE_FUNCTION`, whose link the guard checks.
    """
    tables = captured_tables() if tables is None else tables
    if not _SQL_NAME.match(schema):
        raise ValueError(f"schema {schema!r} is not a plain SQL name")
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
LANGUAGE plpgsql SECURITY DEFINER SET search_path = {schema}, pg_temp AS $$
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
          o, n, pg_backend_pid(), txid_current(), {_DB_USER}, false);
  RETURN NULL;
END $$""",  # noqa: S608
        f"""CREATE OR REPLACE FUNCTION dynerr_capture_audit() RETURNS trigger
LANGUAGE plpgsql SECURITY DEFINER SET search_path = {schema}, pg_temp AS $$
BEGIN
  INSERT INTO {CAPTURE_TABLE} (at, table_name, op, row_pk, model, object_pk, action,
                               old_row, new_row, backend_pid, txid, db_user, from_capture,
                               entry_seq)
  VALUES (clock_timestamp(), TG_TABLE_NAME, 'I', NEW.seq::text, NEW.model, NEW.object_pk,
          NEW.action, NULL, NULL, pg_backend_pid(), txid_current(), {_DB_USER},
          NEW.changes ? 'captured', NEW.seq);
  RETURN NULL;
END $$""",  # noqa: S608
        # Whether audit entry ``s`` records captured change ``c`` (0: ``c`` changed nothing
        # the trail records). The guard below lets ``entry_seq`` be set only to such an entry,
        # whoever sets it; verify_audit_chain checks the same again (capture.link_problems).
        f"""CREATE OR REPLACE FUNCTION dynerr_capture_link_ok(c {CAPTURE_TABLE}, s bigint)
RETURNS boolean LANGUAGE plpgsql STABLE SET search_path = {schema}, pg_temp AS $$
DECLARE
  e record;
BEGIN
  IF s IS NULL OR c.table_name = '{AUDIT_TABLE}' THEN RETURN false; END IF;
  IF s = 0 THEN
    RETURN c.op = 'U' AND (c.old_row - {ignored}) = (c.new_row - {ignored});
  END IF;
  SELECT a.model, a.object_pk, a.action, a.changes INTO e FROM {AUDIT_TABLE} a WHERE a.seq = s;
  IF NOT FOUND OR e.model <> c.model OR e.object_pk <> c.object_pk
     OR e.action <> c.action THEN
    RETURN false;
  END IF;
  IF e.changes ? 'captured' THEN
    RETURN e.changes -> 'captured' ->> 'id' = c.id::text
       AND e.changes -> 'captured' ->> 'table' = c.table_name;
  END IF;
  RETURN EXISTS (SELECT 1 FROM {CAPTURE_TABLE} a
                 WHERE a.table_name = '{AUDIT_TABLE}' AND a.row_pk = s::text
                   AND NOT a.from_capture AND a.backend_pid = c.backend_pid AND a.id > c.id);
END $$""",  # noqa: S608
        f"""CREATE OR REPLACE FUNCTION {CAPTURE_TABLE}_guard() RETURNS trigger
LANGUAGE plpgsql SET search_path = {schema}, pg_temp AS $$
BEGIN
  IF TG_OP = 'UPDATE' AND OLD.entry_seq IS NULL
     AND (to_jsonb(NEW) - 'entry_seq') = (to_jsonb(OLD) - 'entry_seq') THEN
    IF dynerr_capture_link_ok(OLD, NEW.entry_seq) THEN
      RETURN NEW;
    END IF;
    RAISE EXCEPTION USING ERRCODE = 'restrict_violation',
      MESSAGE = 'capture ' || OLD.id || ' cannot be marked as recorded by entry #'
                || COALESCE(NEW.entry_seq::text, 'NULL')
                || ': that entry does not record this change';
  END IF;
  RAISE EXCEPTION USING ERRCODE = 'restrict_violation',
    MESSAGE = 'captured changes are append-only: ' || TG_OP || ' of capture ' || OLD.id
              || ' refused';
END $$""",
        # The one way the runtime role (which may not UPDATE the capture table) marks a
        # change as recorded: run as the function's owner, checked by the guard.
        f"""CREATE OR REPLACE FUNCTION {RECONCILE_FUNCTION}(cid bigint, s bigint)
RETURNS void LANGUAGE sql SECURITY DEFINER SET search_path = {schema}, pg_temp AS $$
  UPDATE {CAPTURE_TABLE} SET entry_seq = s WHERE id = cid AND entry_seq IS NULL
$$""",  # noqa: S608
        f"REVOKE ALL ON FUNCTION {RECONCILE_FUNCTION}(bigint, bigint) FROM PUBLIC",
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
        f"DROP FUNCTION IF EXISTS {RECONCILE_FUNCTION}(bigint, bigint)",
        f"DROP FUNCTION IF EXISTS dynerr_capture_link_ok({CAPTURE_TABLE}, bigint)",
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
        cur.execute("SELECT current_schema()")
        schema = cur.fetchone()[0]
        for sql in capture_sql(tables, schema=schema):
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
                f"SELECT {RECONCILE_FUNCTION}(%s, %s)",
                [(cid, seq) for seq, cid in matched],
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
            # Not SELECT … FOR UPDATE: the runtime role may not UPDATE the capture table.
            # Reconcilers take turns on a lock of their own instead, then re-read the row.
            with connection.cursor() as cur:
                cur.execute("SELECT pg_advisory_xact_lock(%s)", [_RECONCILE_LOCK])
            cap = AuditCapture.objects.get(pk=cid)
            if cap.entry_seq is not None:
                continue
            diff = _diff(cap)
            if not diff:
                _link(cap.id, 0)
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
            _link(cap.id, entry.seq)
            n += 1
    return n


def _link(capture_id: int, seq: int) -> None:
    """Mark a capture as recorded by entry ``seq`` (0: nothing to record), through the
    SECURITY DEFINER function; the guard refuses a link to an entry that does not record it."""
    with connection.cursor() as cur:
        cur.execute(f"SELECT {RECONCILE_FUNCTION}(%s, %s)", [capture_id, seq])


# ---- re-checking what was reconciled -------------------------------------------------------


def _same(a: dict | None, b: dict | None) -> bool:
    """Two captured rows equal on the columns both have, ignoring :data:`IGNORED_COLUMNS`
    (a column added by a later migration is in one only)."""
    a, b = a or {}, b or {}
    keys = (set(a) & set(b)) - IGNORED_COLUMNS
    return all(a[k] == b[k] for k in keys)


def _current_row(table: str, pk_col: str, row_pk: str):
    """The row as the capture trigger would record it now (``False``: not comparable)."""
    if table in SECRET_PK_TABLES:
        return False
    with connection.cursor() as cur:
        cur.execute(
            f'SELECT dynerr_capture_mask(to_jsonb(t)) FROM "{table}" t '  # noqa: S608
            f'WHERE t."{pk_col}"::text = %s',
            [row_pk],
        )
        got = cur.fetchone()
    if got is None:
        return None
    return got[0] if isinstance(got[0], dict) else json.loads(got[0])


def _nothing_changed_problem(cap: AuditCapture, pk_cols: dict[str, str]) -> str:
    """Why capture ``cap``, marked "nothing to record" (``entry_seq = 0``), did change
    something; "" when it really did not."""
    if cap.op != "U" or _diff(cap):
        return "it changed " + (", ".join(sorted(_diff(cap))) or "a row")
    near = AuditCapture.objects.filter(table_name=cap.table_name, row_pk=cap.row_pk)
    before = near.filter(id__lt=cap.id).order_by("-id").first()
    if before is not None and before.new_row is not None and not _same(before.new_row, cap.old_row):
        return (
            f"its old row is not what capture #{before.id} left (the capture was "
            "rewritten to look unchanged)"
        )
    after = near.filter(id__gt=cap.id).order_by("id").first()
    if after is not None:
        if after.old_row is not None and not _same(cap.new_row, after.old_row):
            return f"its new row is not what capture #{after.id} found (the capture was rewritten)"
    elif cap.table_name in pk_cols:
        now = _current_row(cap.table_name, pk_cols[cap.table_name], cap.row_pk)
        if now is not False and now is not None and not _same(cap.new_row, now):
            return "its new row is not the row in the table (the capture was rewritten)"
    return ""


def _entry_problem(cap: AuditCapture, entry: AuditEntry | None, own: AuditCapture | None) -> str:
    """Why ``entry`` (``own``: the capture of its INSERT) does not record capture ``cap``."""
    if entry is None:
        return f"entry #{cap.entry_seq} does not exist"
    if (entry.model, entry.object_pk, entry.action) != (cap.model, cap.object_pk, cap.action):
        return (
            f"entry #{entry.seq} is a {entry.action} of {entry.model} {entry.object_pk}, "
            f"not the {cap.action} of {cap.model} {cap.object_pk} captured"
        )
    changes = entry.changes if isinstance(entry.changes, dict) else {}
    if "captured" in changes:
        info = changes["captured"] if isinstance(changes["captured"], dict) else {}
        if str(info.get("id")) != str(cap.id) or info.get("table") != cap.table_name:
            return f"entry #{entry.seq} records another captured change ({info.get('id')})"
        recorded = {k: v for k, v in changes.items() if k != "captured"}
        if recorded != _diff(cap):
            return f"entry #{entry.seq} does not record the values the capture saw"
        return ""
    if own is None or own.from_capture or own.backend_pid != cap.backend_pid or own.id < cap.id:
        return (
            f"entry #{entry.seq} was not written by the database session that made the "
            "change, after it"
        )
    return ""


def link_problems() -> tuple[int, list[str]]:
    """Re-check every reconciled capture row (PostgreSQL; ``(0, [])`` elsewhere).

    A row marked with an entry must be recorded by it: the entry exists, is about the same
    model, object and action, and is either the reconciliation's entry for this very capture
    (with the values the capture saw) or the application's, written by the same database
    session after the change. A row marked 0 ("nothing the trail records") must have changed
    nothing: its old and new rows equal (but for :data:`IGNORED_COLUMNS`), its old row what
    the capture before it left, its new row what the next one found or the row now in the
    table. Returns ``(rows checked, problems)``, one sentence per problem.
    """
    if connection.vendor != "postgresql":
        return 0, []
    pk_cols = {t[0]: t[4] for t in captured_tables()}
    problems: list[str] = []
    n = 0
    caps = (
        AuditCapture.objects.exclude(table_name=AUDIT_TABLE)
        .exclude(entry_seq__isnull=True)
        .order_by("id")
    )
    chunk: list[AuditCapture] = []

    def check(batch: list[AuditCapture]) -> None:
        seqs = {c.entry_seq for c in batch if c.entry_seq}
        entries = {e.seq: e for e in AuditEntry.objects.filter(seq__in=seqs)}
        own = {
            int(c.row_pk): c
            for c in AuditCapture.objects.filter(
                table_name=AUDIT_TABLE, row_pk__in=[str(s) for s in seqs]
            )
        }
        for cap in batch:
            if cap.entry_seq == 0:
                why = _nothing_changed_problem(cap, pk_cols)
                what = "marked as changing nothing the trail records, but"
            else:
                assert cap.entry_seq is not None  # caps exclude entry_seq__isnull
                why = _entry_problem(cap, entries.get(cap.entry_seq), own.get(cap.entry_seq))
                what = f"marked as recorded by entry #{cap.entry_seq}, but"
            if why:
                problems.append(
                    f"capture #{cap.id} ({cap.op} of {cap.table_name} row {cap.row_pk} by "
                    f"database user {cap.db_user}) is {what} {why}"
                )

    for cap in caps.iterator(chunk_size=2000):
        n += 1
        chunk.append(cap)
        if len(chunk) >= 2000:
            check(chunk)
            chunk = []
    if chunk:
        check(chunk)
    return n, problems
