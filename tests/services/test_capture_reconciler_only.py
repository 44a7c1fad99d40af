"""Only the reconciler marks a captured change as recorded (issue 19 item 1), on PostgreSQL.

The attack of the issue, replayed: in one transaction the database role changes a
tolerance's σ limit ×10 and puts the operator into ``qa_lead``, then marks the capture rows
of both changes ``entry_seq = 0`` ("nothing the trail records") so that no audit entry is
ever written. As the restricted runtime role (the one ``db_runtime_role`` makes, entered
with SET ROLE) every way of doing so is refused and the changes land in the chain; as the
table owner (who can disable the guard) it is done, and ``verify_audit_chain`` exits
non-zero naming the rows.

Runs when ``DATABASE_URL`` is PostgreSQL; with ``DYNERR_REQUIRE_SERVICES=1`` (CI) anything
else is a failure, not a skip. The truth is what the SQL wrote: the σ limit before and
after, the group row inserted.
"""

from __future__ import annotations

import contextlib
import io
import os
import secrets

import pytest
from django.contrib.auth.models import Group
from django.core.management import call_command
from django.core.management.base import CommandError
from django.db import DatabaseError, connection, transaction

from dynerr_web.core import roles
from dynerr_web.core.capture import link_problems, reconcile_capture
from dynerr_web.core.models import AuditCapture, AuditEntry
from tests.web import factories as F
from tests.web.certification.factories import make_tolerance

pytestmark = pytest.mark.services

REQUIRED = os.environ.get("DYNERR_REQUIRE_SERVICES") == "1"


@pytest.fixture
def pg(db):
    if connection.vendor != "postgresql":
        msg = f"DATABASE_URL is not PostgreSQL (engine {connection.vendor})"
        if REQUIRED:
            pytest.fail(f"DYNERR_REQUIRE_SERVICES=1 but {msg}")
        pytest.skip(msg)
    return connection


@pytest.fixture
def runtime_role(pg):
    """The restricted role, made by the command production runs (inside the test's
    transaction, so it is rolled back with it)."""
    name = f"dynerr_rt_{secrets.token_hex(4)}"
    out = io.StringIO()
    call_command("db_runtime_role", "--role", name, stdout=out)
    assert "core_auditcapture read-only" in out.getvalue()
    return name


@contextlib.contextmanager
def as_role(role: str):
    """Statements inside run as ``role`` (SET ROLE; a savepoint, so a refusal rolls back
    only the attempt; rolling it back also ends the SET ROLE)."""
    with transaction.atomic(), connection.cursor() as cur:
        cur.execute(f'SET ROLE "{role}"')
        yield cur
        cur.execute("RESET ROLE")


@pytest.fixture
def scene(pg):
    """A tolerance and an operator, every change so far reconciled."""
    tolerance = make_tolerance(device_model=F.make_device().device_model, profile=F.make_profile())
    operator = F.make_user(role=roles.QA_OPERATOR)
    lead_group = Group.objects.get_or_create(name=roles.QA_LEAD)[0]
    reconcile_capture()
    assert not AuditCapture.objects.filter(entry_seq__isnull=True).exists()
    return tolerance, operator, lead_group


def _attack_changes(cur, tolerance, operator, lead_group) -> list[int]:
    """σ limit ×10 and the operator into qa_lead; the ids of the two capture rows."""
    last = AuditCapture.objects.order_by("-id").values_list("id", flat=True).first()
    cur.execute(
        "UPDATE certificates_tolerance SET sigma_limit_deg = sigma_limit_deg * 10 WHERE id = %s",
        [tolerance.pk],
    )
    cur.execute(
        "INSERT INTO auth_user_groups (user_id, group_id) VALUES (%s, %s)",
        [operator.pk, lead_group.pk],
    )
    return list(
        AuditCapture.objects.filter(id__gt=last, entry_seq__isnull=True)
        .order_by("id")
        .values_list("id", flat=True)
    )


def _verify() -> tuple[bool, str]:
    out, err = io.StringIO(), io.StringIO()
    try:
        call_command("verify_audit_chain", "--no-published", stdout=out, stderr=err)
    except CommandError as exc:
        return False, err.getvalue() + str(exc)
    return True, out.getvalue()


def test_the_runtime_role_cannot_mark_its_own_changes_recorded(scene, runtime_role):
    tolerance, operator, lead_group = scene
    old_limit = tolerance.sigma_limit_deg
    before = AuditEntry.objects.count()
    with as_role(runtime_role) as cur:
        ids = _attack_changes(cur, tolerance, operator, lead_group)
    caps = list(AuditCapture.objects.filter(id__in=ids).order_by("id"))
    assert [(c.table_name, c.op) for c in caps] == [
        ("certificates_tolerance", "U"),
        ("auth_user_groups", "I"),
    ]
    # The SECURITY DEFINER capture names the role that made the change, not its owner.
    assert {c.db_user for c in caps} == {runtime_role}

    refusals = {
        "mark as nothing to record": (
            "UPDATE core_auditcapture SET entry_seq = 0 WHERE entry_seq IS NULL",
            [],
        ),
        "rewrite the captured row": (
            "UPDATE core_auditcapture SET old_row = new_row WHERE id = %s",
            [ids[0]],
        ),
        "delete the capture": ("DELETE FROM core_auditcapture WHERE id = ANY(%s)", [ids]),
        "forge the capture of an entry": (
            "INSERT INTO core_auditcapture (at, table_name, op, row_pk, model, object_pk, "
            "action, backend_pid, txid, db_user, from_capture, entry_seq) "
            "SELECT now(), 'core_auditentry', 'I', '1', %s, %s, 'update', "
            "pg_backend_pid(), txid_current(), 'x', false, 1",
            ["certificates.tolerance", str(tolerance.pk)],
        ),
    }
    for what, (sql, params) in refusals.items():
        with (
            pytest.raises(DatabaseError, match="permission denied"),
            as_role(runtime_role) as cur,
        ):
            cur.execute(sql, params)
        assert what
    # Through the reconciler's own function: only a link to an entry that records the
    # change is accepted — not 0, not an unrelated entry, not the tolerance's older update.
    older_update = (
        AuditEntry.objects.filter(model="certificates.tolerance", object_pk=str(tolerance.pk))
        .order_by("-seq")
        .values_list("seq", flat=True)
        .first()
    )
    for cid, seq in ((ids[0], 0), (ids[1], 0), (ids[0], older_update), (ids[1], older_update)):
        with (
            pytest.raises(DatabaseError, match="does not record this change"),
            as_role(runtime_role) as cur,
        ):
            cur.execute("SELECT dynerr_capture_reconcile(%s, %s)", [cid, seq])

    assert AuditCapture.objects.filter(id__in=ids, entry_seq__isnull=True).count() == 2
    ok, text = _verify()
    assert not ok and "have no audit entry" in text
    # The reconciler, run as the runtime role too (the beat task's worker holds it), records
    # both changes in the chain.
    with as_role(runtime_role):
        assert reconcile_capture() == 2
    assert AuditEntry.objects.count() == before + 2
    limit_entry = AuditEntry.objects.filter(
        model="certificates.tolerance", object_pk=str(tolerance.pk), changes__has_key="captured"
    ).get()
    assert limit_entry.changes["sigma_limit_deg"] == [old_limit, old_limit * 10]
    group_entry = AuditEntry.objects.filter(
        model="auth.user", object_pk=str(operator.pk), changes__has_key="captured"
    ).get()
    assert group_entry.changes["group_id"] == [None, lead_group.pk]
    assert link_problems()[1] == []
    ok, text = _verify()
    assert ok, text


def _disable_guard(cur):
    cur.execute("ALTER TABLE core_auditcapture DISABLE TRIGGER core_auditcapture_guard")


def test_the_owner_marking_its_changes_as_nothing_is_caught_by_verify(scene):
    tolerance, operator, lead_group = scene
    assert _verify()[0]
    with connection.cursor() as cur:
        ids = _attack_changes(cur, tolerance, operator, lead_group)
        with (
            pytest.raises(DatabaseError, match="does not record this change"),
            transaction.atomic(),
        ):
            cur.execute("UPDATE core_auditcapture SET entry_seq = 0 WHERE id = ANY(%s)", [ids])
        _disable_guard(cur)
        cur.execute("UPDATE core_auditcapture SET entry_seq = 0 WHERE id = ANY(%s)", [ids])
    ok, text = _verify()
    assert not ok
    for cid in ids:
        assert f"capture #{cid} " in text and "marked as changing nothing" in text
    assert "it changed sigma_limit_deg" in text and "it changed group_id" in text


def test_the_owner_rewriting_the_capture_to_look_unchanged_is_caught(scene):
    tolerance, operator, lead_group = scene
    with connection.cursor() as cur:
        ids = _attack_changes(cur, tolerance, operator, lead_group)
        _disable_guard(cur)
        # The σ change made to look like no change: old row := new row.
        cur.execute(
            "UPDATE core_auditcapture SET old_row = new_row, entry_seq = 0 WHERE id = %s",
            [ids[0]],
        )
        # The group row tied to an entry that is about something else (the tolerance's
        # creation), and then to an entry of the right object written before the change.
        create = AuditEntry.objects.filter(
            model="certificates.tolerance", object_pk=str(tolerance.pk), action="create"
        ).get()
        cur.execute(
            "UPDATE core_auditcapture SET entry_seq = %s WHERE id = %s", [create.seq, ids[1]]
        )
    ok, text = _verify()
    assert not ok
    assert f"capture #{ids[0]} " in text and "rewritten" in text
    assert f"capture #{ids[1]} " in text and f"entry #{create.seq} is a create" in text

    older = (
        AuditEntry.objects.filter(model="auth.user", object_pk=str(operator.pk), action="update")
        .order_by("-seq")
        .first()
    )
    assert older is not None  # the operator's group add through the ORM
    with connection.cursor() as cur:
        cur.execute(
            "UPDATE core_auditcapture SET entry_seq = %s WHERE id = %s", [older.seq, ids[1]]
        )
    problems = link_problems()[1]
    assert any(
        p.startswith(f"capture #{ids[1]} ") and "not written by the database session" in p
        for p in problems
    ), problems
