"""The audit chain is anchored outside the database: a MAC with a key the database does not
hold, and heads published in certificates and in signed head files. An attacker with DDL and
the application's own hash function (but not the key) who rewrites an entry and re-hashes the
chain, or who deletes the tail, is found by ``verify_audit_chain``.

Works on SQLite and on PostgreSQL (the triggers are removed the way an attacker with DDL
rights would; the test transaction rolls that back)."""

from __future__ import annotations

import io
import json

import pytest
from django.core.management import call_command
from django.core.management.base import CommandError
from django.db import connection

from dynerr_web.core import audit
from dynerr_web.core.audit import AuditEntry, audit_context, publish_head, verify_chain_report
from dynerr_web.core.tasks import publish_audit_head
from dynerr_web.registry.models import DeviceType

pytestmark = pytest.mark.django_db


def _sql(sql, params=()):
    with connection.cursor() as cur:
        cur.execute(sql, params)


def unprotect():
    if connection.vendor == "postgresql":
        _sql("ALTER TABLE core_auditentry DISABLE TRIGGER core_auditentry_append_only")
    else:
        _sql("DROP TRIGGER core_auditentry_no_update")
        _sql("DROP TRIGGER core_auditentry_no_delete")


def make_entries(n: int = 6) -> list[AuditEntry]:
    with audit_context(reason="test types"):
        for i in range(n):
            DeviceType.objects.create(code=f"t{i}", name=f"T{i}", kind="other", quantity="roll")
    return list(AuditEntry.objects.order_by("seq"))


def rechain(from_seq: int, *, reason: str, clear_macs: bool = False) -> None:
    """Rewrite entry ``from_seq`` and re-hash it and every later entry with the app's own
    hash function, as an attacker without the key would."""
    unprotect()
    prev = None
    for e in AuditEntry.objects.order_by("seq"):
        if e.seq < from_seq:
            prev = e.hash
            continue
        if e.seq == from_seq:
            e.reason = reason
        e.prev_hash = prev or audit.GENESIS
        e.hash = e.compute_hash()
        mac = "" if clear_macs else e.mac
        _sql(
            "UPDATE core_auditentry SET reason = %s, prev_hash = %s, hash = %s, mac = %s "
            "WHERE seq = %s",
            [e.reason, e.prev_hash, e.hash, mac, e.seq],
        )
        prev = e.hash


@pytest.fixture(autouse=True)
def _heads(settings, tmp_path):
    settings.AUDIT_HEAD_DIR = tmp_path / "heads"
    return settings.AUDIT_HEAD_DIR


def test_every_entry_carries_a_mac_of_its_hash_with_the_configured_key(settings):
    entries = make_entries(3)
    import hashlib
    import hmac

    for e in entries:
        # Truth: HMAC-SHA256 computed here from the documented message.
        want = hmac.new(
            settings.AUDIT_HMAC_KEY.encode(),
            b"dynerr-audit-mac/1:" + e.hash.encode(),
            hashlib.sha256,
        ).hexdigest()
        assert e.mac == want
    rep = verify_chain_report()
    assert rep.ok and rep.keyed == len(entries)


def test_a_rewritten_and_rehashed_chain_passes_the_hashes_but_fails_the_macs():
    entries = make_entries()
    victim = entries[2]
    rechain(victim.seq, reason="nothing happened")
    rep = verify_chain_report(published=False)
    assert not rep.ok
    # Every hash and link is consistent again: only the MACs give it away.
    assert all("MAC" in p for p in rep.problems)
    assert rep.problems[0].startswith(f"entry #{victim.seq}: its MAC does not match")
    with pytest.raises(CommandError, match="audit chain broken"):
        call_command("verify_audit_chain", stdout=io.StringIO(), stderr=io.StringIO())


def test_a_rehashed_chain_with_its_macs_removed_is_found_too():
    entries = make_entries()
    rechain(entries[3].seq, reason="nothing happened", clear_macs=True)
    rep = verify_chain_report(published=False)
    assert not rep.ok and f"entry #{entries[3].seq}: it has no MAC" in rep.problems[0]


def test_a_chain_checked_with_another_key_fails():
    make_entries(2)
    assert not verify_chain_report(key="not-the-key-" * 4, published=False).ok


def test_a_truncated_chain_is_found_from_the_last_published_head_file(_heads):
    make_entries(4)
    path = publish_head()
    doc = json.loads(path.read_text())
    assert doc["seq"] == AuditEntry.objects.order_by("-seq").first().seq - 1  # before its event
    assert verify_chain_report().ok
    unprotect()
    _sql("DELETE FROM core_auditentry WHERE seq >= %s", [doc["seq"] - 1])
    assert verify_chain_report(published=False).ok  # on its own, a shorter chain is a chain
    rep = verify_chain_report()
    assert not rep.ok
    assert "truncated" in rep.problems[-1] and path.name in rep.problems[-1]
    err = io.StringIO()
    with pytest.raises(CommandError):
        call_command("verify_audit_chain", stdout=io.StringIO(), stderr=err)
    assert "truncated" in err.getvalue()


def test_a_rewrite_before_a_published_head_is_found_even_with_the_macs_forged(_heads, monkeypatch):
    entries = make_entries(4)
    publish_head()
    # Suppose the attacker had the key too: hashes and MACs recomputed, the head file still
    # holds the old hash.
    rechain(entries[1].seq, reason="rewritten")
    for e in AuditEntry.objects.order_by("seq"):
        _sql("UPDATE core_auditentry SET mac = %s WHERE seq = %s", [e.compute_mac(), e.seq])
    rep = verify_chain_report()
    assert not rep.ok and any("published in head file" in p for p in rep.problems)


def test_a_forged_head_file_is_reported(_heads):
    make_entries(2)
    path = publish_head()
    doc = json.loads(path.read_text())
    doc["seq"] += 100
    path.write_text(json.dumps(doc))
    rep = verify_chain_report()
    assert not rep.ok and "signature does not match" in rep.problems[-1]


def test_the_daily_task_and_the_command_write_signed_heads(_heads):
    make_entries(2)
    first = publish_audit_head()
    out = io.StringIO()
    call_command("publish_audit_head", stdout=out)
    files = sorted(_heads.glob("audit-head-*.json"))
    assert len(files) == 2 and first in {str(f) for f in files}
    for f in files:
        anchor = audit.read_head_document(json.loads(f.read_text()), source=f.name)
        assert AuditEntry.objects.get(seq=anchor.seq).hash == anchor.hash
    assert AuditEntry.objects.filter(changes__event="head_published").count() == 2
    rep = verify_chain_report()
    assert rep.ok and rep.anchors == 2
