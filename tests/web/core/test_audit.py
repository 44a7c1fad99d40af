"""The audit trail records every change of a domain record, with who and why, in a chain."""

import itertools

import pytest
from django.contrib.auth.models import Group, User

from dynerr_web.core.audit import audit_context, verify_chain
from dynerr_web.core.models import AuditEntry
from dynerr_web.registry.models import DeviceType

pytestmark = pytest.mark.django_db


def _entries(model):
    return list(AuditEntry.objects.filter(model=model).order_by("seq"))


def test_it_records_create_update_and_delete_with_old_and_new_values():
    actor = User.objects.create_user("lead", password="x")
    with audit_context(actor=actor, reason="new product line"):
        t = DeviceType.objects.create(
            code="inc", name="Inclinometer", kind="inclinometer", quantity="roll"
        )
        t.name = "Electronic inclinometer"
        t.save()
        t.delete()
    create, update, delete = _entries("devices.devicetype")
    assert create.action == "create" and create.changes["name"] == [None, "Inclinometer"]
    assert update.action == "update"
    assert update.changes == {"name": ["Inclinometer", "Electronic inclinometer"]}
    assert delete.action == "delete" and delete.changes["code"] == ["inc", None]
    assert {e.actor_username for e in (create, update, delete)} == {"lead"}
    assert update.reason == "new product line"


def test_a_save_that_changes_nothing_leaves_no_entry():
    t = DeviceType.objects.create(
        code="c", name="Compass", kind="magnetic_compass", quantity="heading"
    )
    t.save()
    assert len(_entries("devices.devicetype")) == 1


def test_role_changes_of_users_are_recorded():
    u = User.objects.create_user("op", password="x")
    u.groups.add(Group.objects.get_or_create(name="qa_operator")[0])
    entry = _entries("auth.user")[-1]
    assert entry.changes == {"groups": {"add": ["qa_operator"]}}


def test_passwords_never_reach_the_trail():
    User.objects.create_user("op", password="s3cret-Passw0rd")
    for e in AuditEntry.objects.all():
        assert "s3cret" not in str(e.changes)
        assert "pbkdf2" not in str(e.changes) and "md5$" not in str(e.changes)


def test_a_login_is_not_a_change_of_the_user_record(client):
    User.objects.create_user("op", password="pw-123456")
    n = AuditEntry.objects.count()
    assert client.login(username="op", password="pw-123456")
    assert AuditEntry.objects.count() == n


def test_entries_refuse_to_change_or_go_away():
    DeviceType.objects.create(code="g", name="Gyro", kind="gyrocompass", quantity="heading")
    e = AuditEntry.objects.first()
    e.reason = "rewritten"
    with pytest.raises(PermissionError):
        e.save()
    with pytest.raises(PermissionError):
        e.delete()
    with pytest.raises(PermissionError):
        AuditEntry.objects.all().update(reason="x")
    with pytest.raises(PermissionError):
        AuditEntry.objects.all().delete()


def test_the_chain_links_each_entry_to_the_one_before():
    for i in range(3):
        DeviceType.objects.create(code=f"t{i}", name=f"T{i}", kind="other", quantity="roll")
    entries = list(AuditEntry.objects.order_by("seq"))
    assert entries[0].prev_hash == "0" * 64
    for before, after in itertools.pairwise(entries):
        assert after.prev_hash == before.hash
        assert after.hash == after.compute_hash()
    ok, n, _ = verify_chain()
    assert ok and n == len(entries)
