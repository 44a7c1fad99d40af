"""Keyed MACs of stored content hashes (results, raw files, certificates).

A content hash (``AnalysisResult.content_sha256``, ``RawFile.sha256``, a certificate's
``record_sha256``) proves a row unchanged only against whoever cannot recompute it — and
anyone who can write the table can. So beside each hash the row carries
``content_mac = HMAC-SHA256(K, "dynerr-content-mac/1:<kind>:<part>:…")``, where ``K`` is
derived from ``settings.AUDIT_HMAC_KEY`` (the audit chain's key, which the database never
holds): ``K = HMAC-SHA256(AUDIT_HMAC_KEY, "dynerr-content-mac-key/1")``. Whoever rewrites
a row and recomputes its plain hash without the key leaves a MAC that does not match; the
integrity checks (``rawfiles.integrity``, ``benchruns.integrity``, the certificate
verification) refuse it.

The parts bind the MAC to its row's identity where it is known before the row is written
(a result's run, a raw file's size, a certificate's number), so a MAC cannot be copied from
one row to another with other content.
"""

from __future__ import annotations

import contextlib
import hashlib
import hmac
from collections.abc import Callable, Iterable, Iterator, Mapping

from django.conf import settings

__all__ = ["content_mac", "content_mac_ok", "guard_lifted", "lift_guard_on_sqlite", "write_macs"]

_PREFIX = "dynerr-content-mac/1:"


def _key(key: str | bytes | None) -> bytes:
    base = settings.AUDIT_HMAC_KEY if key is None else key
    if isinstance(base, str):
        base = base.encode()
    return hmac.new(base, b"dynerr-content-mac-key/1", hashlib.sha256).digest()


def content_mac(kind: str, *parts: object, key: str | bytes | None = None) -> str:
    """``HMAC-SHA256(K, "dynerr-content-mac/1:" + kind + ":" + ":".join(parts))``, hex.

    Parameters
    ----------
    kind : str
        What is MAC'd (``benchruns.analysisresult``, ``benchruns.rawfile``,
        ``certificates.certificate``).
    *parts : object
        The hash and the row's identity, each written with ``str()``.
    key : str or bytes, optional
        The base key (default ``settings.AUDIT_HMAC_KEY``).
    """
    text = _PREFIX + ":".join([kind, *(str(p) for p in parts)])
    return hmac.new(_key(key), text.encode(), hashlib.sha256).hexdigest()


def content_mac_ok(mac: str, kind: str, *parts: object, key: str | bytes | None = None) -> bool:
    """Whether ``mac`` is the MAC of ``parts`` (an empty MAC never is)."""
    return bool(mac) and hmac.compare_digest(content_mac(kind, *parts, key=key), mac)


# ---- the migrations that give the rows stored before a MAC column existed their MACs ------


@contextlib.contextmanager
def guard_lifted(conn, lift: Iterable[str], put_back: Callable[[], None]) -> Iterator[None]:
    """The table's guard triggers dropped (`lift`: its ``unguard_sql``) for the body, then put
    back (`put_back`: its ``install_guard`` for the historical models). Not on an error: the
    migration fails and its transaction restores the triggers with everything else (a
    reinstall inside an aborted PostgreSQL transaction would only hide the error)."""
    with conn.cursor() as cur:
        for sql in lift:
            cur.execute(sql)
    yield
    put_back()


def write_macs(conn, model, column: str, macs: Mapping[object, str]) -> None:
    """``UPDATE <model's table> SET <column> = mac WHERE id = pk`` for each ``pk: mac``: by
    SQL, since the live models' querysets refuse ``update()``."""
    table = conn.ops.quote_name(model._meta.db_table)
    col = conn.ops.quote_name(column)
    with conn.cursor() as cur:
        for pk, mac in macs.items():
            cur.execute(f"UPDATE {table} SET {col} = %s WHERE id = %s", [mac, pk])  # noqa: S608


def lift_guard_on_sqlite(schema_editor, unguard_sql: Callable[[str], Iterable[str]]) -> None:
    """A MAC migration going back: on SQLite, drop the guard triggers before the column goes
    (SQLite checks every trigger of a table when one of its columns is dropped, and the
    guard's name the MAC column; the app's post-migrate hook puts them back for the columns
    left). PostgreSQL's guard compares rows as jsonb and names no column: it stays."""
    conn = schema_editor.connection
    if conn.vendor != "sqlite":
        return
    with conn.cursor() as cur:
        for sql in unguard_sql(conn.vendor):
            cur.execute(sql)
