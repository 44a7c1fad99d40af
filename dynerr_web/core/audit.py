"""Recording changes into the audit trail.

Every save and delete of an audited model goes through Django signals (see ``apps.py``), so
nothing escapes: services, the admin, the shell and workers all leave entries. Who acted and
why comes from :func:`audit_context`, which views (through ``AuditActorMiddleware``),
services, tasks and commands set.
"""

from __future__ import annotations

import contextlib
import contextvars
import csv
import datetime as dt
import decimal
import hashlib
import hmac
import io
import json
import re
import threading
import uuid
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, cast

from django.conf import settings
from django.db import connection, models, transaction
from django.db.backends.signals import connection_created
from django.db.models.signals import post_migrate
from django.utils import timezone

from .canonical import canonical_json
from .exports import spreadsheet_safe
from .models import AuditEntry

if TYPE_CHECKING:
    from rest_framework.authtoken.models import Token

GENESIS = "0" * 64


@dataclass(frozen=True)
class _Ctx:
    actor: object | None
    reason: str


_ctx: contextvars.ContextVar[_Ctx | None] = contextvars.ContextVar("dynerr_audit", default=None)


@contextlib.contextmanager
def audit_context(*, actor=None, reason: str = ""):
    """Attribute the changes made inside the block to ``actor``, with ``reason``."""
    outer = _ctx.get()
    if actor is None and outer is not None:
        actor = outer.actor
    token = _ctx.set(_Ctx(actor=actor, reason=reason or (outer.reason if outer else "")))
    try:
        yield
    finally:
        _ctx.reset(token)


def current_actor():
    c = _ctx.get()
    return c.actor if c else None


def _jsonable(value):
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, (dt.datetime, dt.date, dt.time)):
        return value.isoformat()
    if isinstance(value, (decimal.Decimal, uuid.UUID)):
        return str(value)
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (bytes, memoryview)):
        return f"<{len(value)} bytes>"
    if hasattr(value, "name") and hasattr(value, "storage"):  # FieldFile
        return value.name or ""
    return str(value)


def snapshot(instance: models.Model) -> dict:
    """Concrete field values of ``instance`` (foreign keys by id), JSON-safe.

    Large JSON payloads (analysis curves) are summarised so the trail stays readable; the
    result's own content hash, stored on the record, is what proves it unchanged.
    """
    out = {}
    for f in instance._meta.concrete_fields:
        v = getattr(instance, f.attname)
        if isinstance(f, models.JSONField):
            s = _jsonable(v)
            text = repr(s)
            out[f.attname] = s if len(text) <= 2000 else f"<json {len(text)} chars>"
        else:
            out[f.attname] = _jsonable(v)
    return out


def _lock_chain() -> None:
    # Serialise appends so prev_hash is always the true predecessor.
    if connection.vendor == "postgresql":
        with connection.cursor() as cur:
            cur.execute("SELECT pg_advisory_xact_lock(727001)")


def audit_record(
    *,
    action: str,
    model: str,
    object_pk,
    object_repr: str = "",
    changes: dict | None = None,
    reason: str = "",
    actor=None,
) -> AuditEntry:
    """Append one entry to the chain (inside the caller's transaction)."""
    ctx = _ctx.get()
    if actor is None and ctx is not None:
        actor = ctx.actor
    if not reason and ctx is not None:
        reason = ctx.reason
    with transaction.atomic():
        _lock_chain()
        last = AuditEntry.objects.order_by("-seq").values_list("hash", flat=True).first()
        entry = AuditEntry(
            at=timezone.now(),
            actor=actor if getattr(actor, "pk", None) else None,
            actor_username=getattr(actor, "username", "")
            or ("system" if actor is None else str(actor)),
            action=action,
            model=model,
            object_pk=str(object_pk),
            object_repr=str(object_repr)[:300],
            changes=_jsonable(changes or {}),
            reason=reason,
            prev_hash=last or GENESIS,
        )
        entry.hash = entry.compute_hash()
        entry.mac = entry.compute_mac()
        entry.save()
    return entry


def audit_label(model) -> str:
    """The name audit entries give ``model`` (a class or an instance): ``app.modelname``, or
    the ``audit_label`` the model declares to keep the name it had before it moved to another
    app (``rawfiles.RawFile`` is still ``benchruns.rawfile``: its history stays one)."""
    return getattr(model, "audit_label", None) or model._meta.label_lower


def model_of_audit_label(label: str):
    """The model audit entries name ``label`` (:func:`audit_label`); LookupError if none."""
    from django.apps import apps

    for model in apps.get_models():
        if audit_label(model) == label:
            return model
    raise LookupError(label)


def audit_event(instance: models.Model, event: str, *, reason: str = "", actor=None, **data):
    """A domain event that is not a field change (a download, a signature, a verification)."""
    pk, rep = _identity(instance)
    return audit_record(
        action=AuditEntry.Action.EVENT,
        model=audit_label(instance),
        object_pk=pk,
        object_repr=rep,
        changes={"event": event, **data},
        reason=reason,
        actor=actor,
    )


def verify_chain() -> tuple[bool, int, str]:
    """Recompute every hash in order. Returns (ok, entries checked, message)."""
    prev = GENESIS
    n = 0
    for e in AuditEntry.objects.order_by("seq").iterator(chunk_size=2000):
        n += 1
        if e.prev_hash != prev:
            return False, n, f"entry #{e.seq}: prev_hash does not match entry before it"
        if e.compute_hash() != e.hash:
            return False, n, f"entry #{e.seq}: content does not match its hash (tampered)"
        prev = e.hash
    return True, n, f"{n} entries, chain intact"


# ---- verification report and export --------------------------------------------------------

EXPORT_FORMAT = "dynerr-audit/1"
EXPORT_COLUMNS = (
    "seq",
    "at",
    "actor",
    "action",
    "model",
    "object_pk",
    "object_repr",
    "changes",
    "reason",
    "prev_hash",
    "hash",
    "mac",
)
#: What an export must carry to be checked (``mac`` is absent from exports made before it).
_REQUIRED_COLUMNS = EXPORT_COLUMNS[:-1]


@dataclass
class ChainReport:
    """Outcome of checking a sequence of audit entries.

    Attributes
    ----------
    ok : bool
        No problem found.
    checked : int
        Entries whose hash was recomputed.
    linked : int
        Entries whose ``prev_hash`` was compared with the entry before them.
    head_seq, head_hash : int or None, str
        The last entry checked: an anchor to keep outside the database (a later check with
        ``expect_head`` then also detects deleted or rewritten trailing entries).
    problems : list of str
        One sentence per problem (at most ``limit``), each naming the entry.
    """

    ok: bool = True
    checked: int = 0
    linked: int = 0
    head_seq: int | None = None
    head_hash: str = GENESIS
    problems: list[str] = field(default_factory=list)
    truncated: bool = False
    keyed: int = 0
    anchors: int = 0

    def add(self, message: str, limit: int) -> None:
        self.ok = False
        if len(self.problems) < limit:
            self.problems.append(message)
        else:
            self.truncated = True

    def summary(self) -> str:
        if self.ok:
            return (
                f"{self.checked} entries, chain intact ({self.keyed} with a valid MAC, "
                f"{self.anchors} published head(s) found); head #{self.head_seq} "
                f"{self.head_hash}"
            )
        more = " (more not listed)" if self.truncated else ""
        return f"{len(self.problems)} problem(s) in {self.checked} entries{more}"


def _check_entries(
    rows: Iterable[dict],
    *,
    contiguous: bool,
    expect_head: str | None,
    limit: int,
    key: str | bytes | None = None,
    anchors: Iterable[HeadAnchor] = (),
) -> ChainReport:
    """Check exported-shape rows (see :func:`export_row`) in ``seq`` order.

    Besides every hash and link: each entry's MAC with ``key`` (default
    ``settings.AUDIT_HMAC_KEY``) where the rows carry one, and the published ``anchors``
    (:func:`published_heads`): the entry of each must exist with the published hash.
    """
    rep = ChainReport()
    prev_hash = GENESIS
    prev_seq = None
    keyed_seq = None
    mac_from = settings.AUDIT_MAC_REQUIRED_FROM
    want: dict[int, list[HeadAnchor]] = {}
    for a in anchors:
        want.setdefault(a.seq, []).append(a)
    rep.anchors = sum(len(v) for v in want.values())
    for row in rows:
        rep.checked += 1
        seq = row["seq"]
        body = {
            k: row[k]
            for k in (
                "at",
                "actor",
                "action",
                "model",
                "object_pk",
                "object_repr",
                "changes",
                "reason",
            )
        }
        if AuditEntry.hash_of(row["prev_hash"], body) != row["hash"]:
            rep.add(f"entry #{seq}: content does not match its hash (tampered)", limit)
        if "mac" in row:
            keyed_seq = _check_mac(
                rep, row, key=key, keyed_seq=keyed_seq, mac_from=mac_from, limit=limit
            )
        for a in want.pop(seq, ()):
            if a.hash != row["hash"]:
                rep.add(
                    f"entry #{seq}: its hash is not the {a.hash} published in {a.source} "
                    "(the chain was rewritten after it was published)",
                    limit,
                )
        if contiguous or (prev_seq is not None and row["prev_hash"] == prev_hash):
            rep.linked += 1
            if row["prev_hash"] != prev_hash:
                what = "the genesis value" if prev_seq is None else f"the hash of entry #{prev_seq}"
                rep.add(
                    f"entry #{seq}: prev_hash is not {what} (an entry before it was "
                    "deleted, inserted or rewritten)",
                    limit,
                )
        prev_hash, prev_seq = row["hash"], seq
        rep.head_seq, rep.head_hash = seq, row["hash"]
    if expect_head and rep.head_hash != expect_head:
        rep.add(
            f"the last entry's hash {rep.head_hash} is not the expected head {expect_head} "
            "(entries at the end were deleted or rewritten)",
            limit,
        )
    if contiguous:
        _check_unseen_anchors(rep, want, limit=limit)
    return rep


def _check_mac(
    rep: ChainReport,
    row: dict,
    *,
    key: str | bytes | None,
    keyed_seq: int | None,
    mac_from: int,
    limit: int,
) -> int | None:
    """Check the MAC of a row that has the column; return the new last keyed ``seq``."""
    seq = row["seq"]
    if row["mac"]:
        if not hmac.compare_digest(AuditEntry.mac_of(row["hash"], key), row["mac"]):
            rep.add(
                f"entry #{seq}: its MAC does not match (the entry was written or "
                "re-hashed without the audit key)",
                limit,
            )
        else:
            rep.keyed += 1
        return seq
    if keyed_seq is not None or seq >= mac_from:
        rep.add(
            f"entry #{seq}: it has no MAC (written or re-written without the "
            "audit key; only entries before AUDIT_MAC_REQUIRED_FROM = "
            f"#{mac_from} may lack one)",
            limit,
        )
    return keyed_seq


def _check_unseen_anchors(
    rep: ChainReport, want: dict[int, list[HeadAnchor]], *, limit: int
) -> None:
    """Published heads of a whole chain that no entry matched: deleted or truncated."""
    last = rep.head_seq or 0
    for seq in sorted(want):
        for a in want[seq]:
            if seq > last:
                rep.add(
                    f"the head #{seq} published in {a.source} is beyond the last entry "
                    f"#{rep.head_seq} (entries at the end were deleted: the chain was "
                    "truncated)",
                    limit,
                )
            else:
                rep.add(
                    f"entry #{seq}, whose hash was published in {a.source}, is missing (deleted)",
                    limit,
                )


def verify_chain_report(
    *,
    expect_head: str | None = None,
    limit: int = 50,
    key: str | bytes | None = None,
    published: bool = True,
    head_dir=None,
) -> ChainReport:
    """Check the whole trail in the database: every hash, link and MAC, from genesis.

    Parameters
    ----------
    expect_head : str, optional
        A head hash recorded earlier (:attr:`ChainReport.head_hash`): the last entry must
        carry it.
    limit : int
        Problems listed at most (all are counted in ``ok``).
    key : str or bytes, optional
        The HMAC key (default ``settings.AUDIT_HMAC_KEY``).
    published : bool
        Also compare with every head published outside the trail (:func:`published_heads`:
        signed head files, certificates): a deleted tail leaves a valid shorter chain, but
        not one that reaches the last published head.
    head_dir : path, optional
        Folder of the signed head files (default ``settings.AUDIT_HEAD_DIR``).
    """
    anchors: list[HeadAnchor] = []
    bad_files: list[str] = []
    if published:
        anchors, bad_files = published_heads(head_dir=head_dir, key=key)
    rows = (export_row(e) for e in AuditEntry.objects.order_by("seq").iterator(chunk_size=2000))
    rep = _check_entries(
        rows, contiguous=True, expect_head=expect_head, limit=limit, key=key, anchors=anchors
    )
    for problem in bad_files:
        rep.add(problem, limit)
    return rep


def verify_export(
    data: dict, *, expect_head: str | None = None, limit: int = 50, key: str | bytes | None = None
) -> ChainReport:
    """Check a JSON export (:func:`export_json`) without the database.

    A complete export (no filters) is checked as a chain from genesis; a filtered one has each
    entry's hash recomputed and the links checked where consecutive entries are adjacent.
    """
    if data.get("format") != EXPORT_FORMAT or not isinstance(data.get("entries"), list):
        raise ValueError(
            f"not a dynerr audit export (expected format {EXPORT_FORMAT!r} with an 'entries' list)"
        )
    for i, row in enumerate(data["entries"]):
        missing = [c for c in _REQUIRED_COLUMNS if c not in row]
        if missing:
            raise ValueError(f"entry {i} of the export lacks {', '.join(missing)}")
    return _check_entries(
        data["entries"],
        contiguous=not data.get("filters"),
        expect_head=expect_head,
        limit=limit,
        key=key,
    )


def export_row(e: AuditEntry) -> dict:
    """One entry as exported: the hashed fields exactly as hashed, plus seq and both hashes."""
    p = e.payload()
    return {
        "seq": e.seq,
        "at": p["at"],
        "actor": p["actor"],
        "action": p["action"],
        "model": p["model"],
        "object_pk": p["object_pk"],
        "object_repr": p["object_repr"],
        "changes": p["changes"],
        "reason": p["reason"],
        "prev_hash": e.prev_hash,
        "hash": e.hash,
        "mac": e.mac,
    }


def export_json(entries: Iterable[AuditEntry], *, filters: dict | None = None) -> Iterator[str]:
    """Stream a JSON export: ``{"format", "exported_at", "filters", "entries": [...], "head"}``.

    ``changes`` is kept as JSON and ``at`` as the ISO string that was hashed, so
    :func:`verify_export` (or any SHA-256 tool, see ``docs``) can recompute every hash.
    """
    head = {
        "format": EXPORT_FORMAT,
        "exported_at": timezone.now().isoformat(),
        "filters": filters or {},
    }
    yield json.dumps(head, ensure_ascii=False)[:-1] + ', "entries": [\n'
    last = None
    for i, e in enumerate(entries):
        last = e
        yield ("" if i == 0 else ",\n") + json.dumps(export_row(e), ensure_ascii=False)
    tail = {"seq": last.seq, "hash": last.hash} if last is not None else None
    yield '\n], "head": ' + json.dumps(tail) + "}\n"


def export_csv(entries: Iterable[AuditEntry]) -> Iterator[str]:
    """Stream a CSV export, one row per entry; ``changes`` is compact JSON."""
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(EXPORT_COLUMNS)
    yield buf.getvalue()
    for e in entries:
        buf.seek(0)
        buf.truncate()
        row = export_row(e)
        row["changes"] = canonical_json(row["changes"], ensure_ascii=False).decode()
        # Names, reasons and object texts are typed by users: never a live formula.
        w.writerow(
            [
                spreadsheet_safe(v) if isinstance(v, str) else v
                for v in (row[c] for c in EXPORT_COLUMNS)
            ]
        )
        yield buf.getvalue()


# ---- the chain anchored outside the database ----------------------------------------------
#
# Each entry carries an HMAC of its hash with settings.AUDIT_HMAC_KEY, which the database role
# cannot read: whoever rewrites an entry and re-hashes the chain with AuditEntry.hash_of but
# without the key leaves MACs that do not match. A deleted tail leaves a valid shorter chain,
# so the head is also published where the database cannot reach it: printed (and signed) in
# every certificate, and in a signed head file written daily (beat task core.publish_audit_head,
# manage.py publish_audit_head) into settings.AUDIT_HEAD_DIR. verify_chain_report() compares
# the trail with every published head.

HEAD_FORMAT = "dynerr-audit-head/1"


@dataclass(frozen=True)
class HeadAnchor:
    """A head of the chain published outside the trail: the entry ``seq`` had ``hash``."""

    seq: int
    hash: str
    source: str


#: Callables returning iterables of :class:`HeadAnchor` (certification adds the heads
#: printed on certificates).
HEAD_SOURCES: list = []


def chain_head() -> dict | None:
    """The last entry as ``{"seq", "hash", "mac", "at"}`` (None when the trail is empty)."""
    e = AuditEntry.objects.order_by("-seq").only("seq", "hash", "mac", "at").first()
    if e is None:
        return None
    return {"seq": e.seq, "hash": e.hash, "mac": e.mac, "at": e.at.isoformat()}


def _head_signature(body: dict, key: str | bytes | None) -> str:
    key = settings.AUDIT_HMAC_KEY if key is None else key
    if isinstance(key, str):
        key = key.encode()
    text = canonical_json(body)
    return hmac.new(key, (HEAD_FORMAT + ":").encode() + text, hashlib.sha256).hexdigest()


def head_document(*, key: str | bytes | None = None) -> dict:
    """The current head, signed: ``{format, lab, published_at, seq, hash, mac, at,
    signature}`` where ``signature = HMAC-SHA256(key, "dynerr-audit-head/1:" + canonical JSON
    of the other fields)``."""
    head = chain_head() or {"seq": 0, "hash": GENESIS, "mac": "", "at": None}
    body = {
        "format": HEAD_FORMAT,
        "lab": settings.LAB_NAME,
        "published_at": timezone.now().isoformat(),
        **head,
    }
    return {**body, "signature": _head_signature(body, key)}


def read_head_document(data: dict, *, source: str, key: str | bytes | None = None) -> HeadAnchor:
    """Check a head document's signature; raises ``ValueError`` naming ``source``."""
    if not isinstance(data, dict) or data.get("format") != HEAD_FORMAT:
        raise ValueError(f"{source}: not a dynerr audit head (expected format {HEAD_FORMAT!r})")
    body = {k: v for k, v in data.items() if k != "signature"}
    if not hmac.compare_digest(_head_signature(body, key), str(data.get("signature", ""))):
        raise ValueError(
            f"{source}: its signature does not match (the head file was forged "
            "or damaged, or signed with another key)"
        )
    return HeadAnchor(seq=int(data["seq"]), hash=str(data["hash"]), source=source)


def publish_head(*, directory=None, key: str | bytes | None = None):
    """Write the signed head into ``directory`` (default ``settings.AUDIT_HEAD_DIR``).

    The file ``audit-head-<seq>-<UTC time>.json`` is written to a temporary name and renamed,
    so a reader never sees half of it; the publication is then recorded in the trail.
    Returns the path.
    """
    import os
    from pathlib import Path

    folder = Path(directory or settings.AUDIT_HEAD_DIR)
    folder.mkdir(parents=True, exist_ok=True)
    doc = head_document(key=key)
    stamp = timezone.now().strftime("%Y%m%dT%H%M%S%fZ")
    path = folder / f"audit-head-{doc['seq']:012d}-{stamp}.json"
    tmp = path.with_suffix(".json.tmp")
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(doc, fh, indent=1, sort_keys=True)
        fh.write("\n")
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    audit_record(
        action=AuditEntry.Action.EVENT,
        model="core.auditentry",
        object_pk="*",
        object_repr="audit chain head published",
        changes={
            "event": "head_published",
            "seq": doc["seq"],
            "hash": doc["hash"],
            "file": path.name,
        },
    )
    return path


def published_heads(
    *, head_dir=None, key: str | bytes | None = None
) -> tuple[list[HeadAnchor], list[str]]:
    """Every head published outside the trail, and one problem per unreadable head file.

    Head files of ``head_dir`` (default ``settings.AUDIT_HEAD_DIR``; their signatures are
    checked) and the sources of :data:`HEAD_SOURCES` (certificates).
    """
    from pathlib import Path

    anchors: list[HeadAnchor] = []
    problems: list[str] = []
    folder = Path(head_dir or settings.AUDIT_HEAD_DIR)
    if folder.is_dir():
        for path in sorted(folder.glob("audit-head-*.json")):
            source = f"head file {path.name}"
            try:
                data = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                problems.append(f"{source}: cannot be read as JSON ({exc})")
                continue
            try:
                anchors.append(read_head_document(data, source=source, key=key))
            except ValueError as exc:
                problems.append(str(exc))
            except (KeyError, TypeError) as exc:
                problems.append(f"{source}: lacks {exc}")
    for source in HEAD_SOURCES:
        anchors.extend(source())
    return [a for a in anchors if a.seq > 0], problems


# ---- database-level append-only protection -------------------------------------------------
#
# PostgreSQL: a row trigger refuses UPDATE and DELETE (migration core 0003). SQLite: triggers
# refuse them too; they are re-created after every migrate, because SQLite's schema editor
# rebuilds a table (dropping its triggers) for many field changes. The DELETE triggers call
# dynerr_guard_on(), a function every Django connection registers: another client (sqlite3
# CLI) lacks it and its DELETE fails as well. Under DYNERR_ENV=test the statement Django's
# test flush issues ("DELETE FROM <table>") is let through, so transactional tests can reset
# the database; in dev and prod `manage.py flush` is refused.
#
# TRUNCATE does not fire row triggers; in production the application's database role must
# not own the tables nor hold the TRUNCATE privilege (docs/ARCHITECTURE.md).

GUARD_FUNCTION = "dynerr_guard_on"
AUDIT_TABLE = "core_auditentry"
#: Tables whose whole-table DELETE the test flush may issue (certificates adds its own).
GUARDED_TABLES: set[str] = {AUDIT_TABLE}
_FLUSH_RE = re.compile(r'^\s*DELETE\s+FROM\s+"(?P<table>\w+)"\s*;?\s*$', re.IGNORECASE)
_flush = threading.local()


def _sqlite_guard_on() -> int:
    return 0 if getattr(_flush, "active", False) else 1


def _allow_test_flush(execute, sql, params, many, context):
    m = _FLUSH_RE.match(sql) if isinstance(sql, str) else None
    if m is None or m["table"] not in GUARDED_TABLES:
        return execute(sql, params, many, context)
    _flush.active = True
    try:
        return execute(sql, params, many, context)
    finally:
        _flush.active = False


def _on_connection_created(sender, connection, **kwargs):
    if connection.vendor != "sqlite":
        return
    connection.connection.create_function(GUARD_FUNCTION, 0, _sqlite_guard_on)
    if settings.DYNERR_ENV == "test" and _allow_test_flush not in connection.execute_wrappers:
        # First, so that a caller's execute_wrapper() context popping its own stays correct.
        connection.execute_wrappers.insert(0, _allow_test_flush)


connection_created.connect(_on_connection_created, dispatch_uid="dynerr-sqlite-guard")


def _sqlite_same(columns: Iterable[str]) -> str:
    return " AND ".join(f'NEW."{c}" IS OLD."{c}"' for c in columns)


def audit_guard_sql(vendor: str, columns: Iterable[str]) -> list[str]:
    """SQL creating the append-only triggers of the audit table for ``vendor``.

    The one UPDATE allowed is Django's ``SET NULL`` of ``actor_id`` when a user is deleted:
    the hash covers ``actor_username``, not ``actor_id``, so the chain is unaffected.
    """
    if vendor == "postgresql":
        return [
            f"""CREATE OR REPLACE FUNCTION {AUDIT_TABLE}_append_only() RETURNS trigger
LANGUAGE plpgsql AS $$
BEGIN
  IF TG_OP = 'UPDATE' AND NEW.actor_id IS NULL
     AND (to_jsonb(NEW) - 'actor_id') = (to_jsonb(OLD) - 'actor_id') THEN
    RETURN NEW;
  END IF;
  RAISE EXCEPTION USING ERRCODE = 'restrict_violation',
    MESSAGE = 'audit entries are append-only: ' || TG_OP || ' of entry #' || OLD.seq
              || ' refused';
END $$""",
            f"DROP TRIGGER IF EXISTS {AUDIT_TABLE}_append_only ON {AUDIT_TABLE}",
            f"""CREATE TRIGGER {AUDIT_TABLE}_append_only BEFORE UPDATE OR DELETE ON {AUDIT_TABLE}
FOR EACH ROW EXECUTE FUNCTION {AUDIT_TABLE}_append_only()""",
        ]
    if vendor == "sqlite":
        others = [c for c in columns if c != "actor_id"]
        return [
            f"DROP TRIGGER IF EXISTS {AUDIT_TABLE}_no_update",
            f"DROP TRIGGER IF EXISTS {AUDIT_TABLE}_no_delete",
            f"""CREATE TRIGGER {AUDIT_TABLE}_no_update BEFORE UPDATE ON {AUDIT_TABLE}
FOR EACH ROW WHEN NOT (NEW.actor_id IS NULL AND {_sqlite_same(others)})
BEGIN SELECT RAISE(ABORT, 'audit entries are append-only: UPDATE refused'); END""",
            f"""CREATE TRIGGER {AUDIT_TABLE}_no_delete BEFORE DELETE ON {AUDIT_TABLE}
FOR EACH ROW WHEN {GUARD_FUNCTION}()
BEGIN SELECT RAISE(ABORT, 'audit entries are append-only: DELETE refused'); END""",
        ]
    return []


def audit_unguard_sql(vendor: str) -> list[str]:
    if vendor == "postgresql":
        return [
            f"DROP TRIGGER IF EXISTS {AUDIT_TABLE}_append_only ON {AUDIT_TABLE}",
            f"DROP FUNCTION IF EXISTS {AUDIT_TABLE}_append_only()",
        ]
    if vendor == "sqlite":
        return [
            f"DROP TRIGGER IF EXISTS {AUDIT_TABLE}_no_update",
            f"DROP TRIGGER IF EXISTS {AUDIT_TABLE}_no_delete",
        ]
    return []


def install_audit_guard(conn=None, columns: Iterable[str] | None = None) -> None:
    """Create (or re-create) the append-only triggers on ``conn`` (default connection)."""
    conn = conn or connection
    if columns is None:
        # a concrete field is one with a column (Field.concrete is ``column is not None``)
        columns = [f.column for f in AuditEntry._meta.concrete_fields if f.column is not None]
    with conn.cursor() as cur:
        for sql in audit_guard_sql(conn.vendor, list(columns)):
            cur.execute(sql)


def _reinstall_after_migrate(sender, using="default", **kwargs):
    from django.db import connections

    if getattr(sender, "label", None) != "core":
        return
    conn = connections[using]
    if conn.vendor == "sqlite" and AUDIT_TABLE in conn.introspection.table_names():
        install_audit_guard(conn)


post_migrate.connect(_reinstall_after_migrate, dispatch_uid="dynerr-audit-guard-post-migrate")


# ---- signal handlers (connected in apps.py) -------------------------------------------------


def _pre_save(sender, instance, raw=False, **kwargs):
    if raw:
        return
    if instance.pk is not None and not instance._state.adding:
        try:
            old = sender._default_manager.get(pk=instance.pk)
        except sender.DoesNotExist:
            instance._audit_old = None
        else:
            instance._audit_old = snapshot(old)
    else:
        instance._audit_old = None


def _post_save(sender, instance, created, raw=False, **kwargs):
    if raw:
        return
    new = snapshot(instance)
    old = getattr(instance, "_audit_old", None)
    if created or old is None:
        changes = {k: [None, v] for k, v in new.items()}
        action = AuditEntry.Action.CREATE
    else:
        changes = {k: [old.get(k), v] for k, v in new.items() if old.get(k) != v}
        changes.pop("last_login", None)  # a login is not a change of the user record
        if not changes:
            return
        action = AuditEntry.Action.UPDATE
    _hide_secrets(changes)
    pk, rep = _identity(instance)
    audit_record(
        action=action,
        model=audit_label(sender),
        object_pk=pk,
        object_repr=rep,
        changes=changes,
    )


def _post_delete(sender, instance, **kwargs):
    old = snapshot(instance)
    changes = {k: [v, None] for k, v in old.items()}
    _hide_secrets(changes)
    pk, rep = _identity(instance)
    audit_record(
        action=AuditEntry.Action.DELETE,
        model=audit_label(sender),
        object_pk=pk,
        object_repr=rep,
        changes=changes,
    )


def _m2m_changed(sender, instance, action, model, pk_set, **kwargs):
    if action not in {"post_add", "post_remove", "post_clear"}:
        return
    names = []
    if pk_set:
        names = sorted(str(o) for o in model._default_manager.filter(pk__in=pk_set))
    field = next(
        (f.name for f in instance._meta.many_to_many if f.remote_field.through is sender),
        sender._meta.model_name,
    )
    pk, rep = _identity(instance)
    audit_record(
        action=AuditEntry.Action.UPDATE,
        model=audit_label(instance),
        object_pk=pk,
        object_repr=rep,
        changes={field: {action.removeprefix("post_"): names}},
    )


# Models whose primary key is a secret: an API token's key is its pk and its str().
_SECRET_PK_MODELS = frozenset({"authtoken.token", "authtoken.tokenproxy"})


def _identity(instance: models.Model) -> tuple[str, str]:
    """``(object_pk, object_repr)`` of an entry about ``instance``.

    The trail is append-only and auditors read it, so a secret written there could never be
    taken back: an API token is named by the SHA-256 of its key and by its user instead.
    """
    if instance._meta.label_lower in _SECRET_PK_MODELS:
        digest = hashlib.sha256(str(instance.pk).encode()).hexdigest()[:16]
        token = cast("Token", instance)
        return f"sha256:{digest}", f"API token of user {token.user_id}"
    return str(instance.pk), str(instance)


def _hide_secrets(changes: dict) -> None:
    for key in ("password", "key", "secret"):
        if key in changes:
            changes[key] = ["<hidden>", "<changed>"]
