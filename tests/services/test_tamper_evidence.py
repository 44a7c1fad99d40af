"""Tamper evidence on the real PostgreSQL: bulk and raw-SQL writes of audited tables are
captured by row triggers and land in the hash chain; a result changed by SQL (its trigger
dropped), a raw file changed on disk, a re-chained audit trail and a truncated one are each
detected and shown.

Runs when ``DATABASE_URL`` is PostgreSQL; with ``DYNERR_REQUIRE_SERVICES=1`` (CI) anything
else is a failure, not a skip. The truth each time is what was written before the tampering:
the recorded hashes, the entry count, the values the SQL replaced.
"""

from __future__ import annotations

import io
import json
import os

import pytest
from django.core.management import call_command
from django.core.management.base import CommandError
from django.db import DatabaseError, connection, transaction
from django.urls import reverse

from dynerr_web.certification import services as cert_services
from dynerr_web.core import roles
from dynerr_web.core.audit import (
    AuditEntry,
    audit_context,
    publish_head,
    verify_chain_report,
)
from dynerr_web.core.capture import reconcile_capture, unreconciled_changes
from dynerr_web.core.models import AuditCapture
from dynerr_web.registry.models import Device, DeviceType
from dynerr_web.testing.benchruns import dbguard
from dynerr_web.testing.benchruns.models import AnalysisResult
from tests.web import factories as F
from tests.web.certification.factories import make_done_run, make_tolerance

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


def _sql(sql, params=()):
    with connection.cursor() as cur:
        cur.execute(sql, params)


def _entries(model: str, pk) -> list[AuditEntry]:
    return list(AuditEntry.objects.filter(model=model, object_pk=str(pk)).order_by("seq"))


# ---- capture of bulk and raw-SQL writes ----------------------------------------------------


def test_orm_writes_are_matched_to_their_entries_and_leave_nothing_to_reconcile(pg):
    run = make_done_run()  # creates, m2m adds, updates through services and save()
    with audit_context(reason="renamed"):
        dt = DeviceType.objects.first()
        dt.name = dt.name + " (renamed)"
        dt.save()
    assert AuditCapture.objects.exclude(table_name="core_auditentry").exists()
    assert unreconciled_changes() == []
    n = AuditEntry.objects.count()
    assert reconcile_capture() == 0
    assert AuditEntry.objects.count() == n  # truth: no change lacked its entry
    assert verify_chain_report().ok
    assert run.pk


def test_a_raw_sql_update_is_captured_and_recorded_in_the_chain(pg):
    device = F.make_device()
    old_serial = device.serial
    before = len(_entries("devices.device", device.pk))
    _sql("UPDATE devices_device SET serial = %s WHERE id = %s", ["FORGED-1", device.pk])
    pending = unreconciled_changes()
    assert [(p.table, p.op, p.object_pk) for p in pending] == [
        ("devices_device", "U", str(device.pk))
    ]
    with pytest.raises(CommandError, match="audit chain broken"):
        call_command("verify_audit_chain", stdout=io.StringIO(), stderr=io.StringIO())
    assert reconcile_capture() == 1
    assert reconcile_capture() == 0  # idempotent
    entries = _entries("devices.device", device.pk)
    assert len(entries) == before + 1
    e = entries[-1]
    # Truth: the values the SQL statement replaced.
    assert e.action == "update" and e.changes["serial"] == [old_serial, "FORGED-1"]
    assert e.changes["captured"]["op"] == "UPDATE"
    assert e.changes["captured"]["db_user"]
    assert "captured by a database trigger" in e.reason
    assert e.mac == e.compute_mac()
    call_command("verify_audit_chain", stdout=io.StringIO())


def test_queryset_update_bulk_create_and_queryset_delete_are_captured(pg):
    a, b = F.make_device(), F.make_device()
    Device.objects.filter(pk__in=[a.pk, b.pk]).update(firmware="bulk")  # no signals
    DeviceType.objects.bulk_create(
        [DeviceType(code="bulk-x", name="Bulk", kind="other", quantity="roll")]
    )
    new = DeviceType.objects.get(code="bulk-x")
    _sql("DELETE FROM devices_devicetype WHERE id = %s", [new.pk])
    got = sorted((p.table, p.op, p.object_pk) for p in unreconciled_changes())
    assert got == sorted(
        [
            ("devices_device", "U", str(a.pk)),
            ("devices_device", "U", str(b.pk)),
            ("devices_devicetype", "I", str(new.pk)),
            ("devices_devicetype", "D", str(new.pk)),
        ]
    )
    assert reconcile_capture() == 4
    assert unreconciled_changes() == []
    assert [e.action for e in _entries("devices.devicetype", new.pk)] == ["create", "delete"]
    assert verify_chain_report().ok


def test_a_raw_sql_password_change_is_captured_without_the_hash(pg):
    user = F.make_user(role=roles.QA_LEAD)
    _sql(
        "UPDATE auth_user SET password = 'md5$x$forged', is_superuser = true WHERE id = %s",
        [user.pk],
    )
    assert reconcile_capture() == 1
    e = _entries("auth.user", user.pk)[-1]
    assert e.changes["is_superuser"] == [False, True]
    assert e.changes["password"][1].startswith("sha256:")
    assert "forged" not in json.dumps(e.changes)


def test_captured_changes_cannot_be_edited_or_deleted(pg):
    F.make_device()
    cid = AuditCapture.objects.order_by("id").values_list("id", flat=True).first()
    for sql in (
        "UPDATE core_auditcapture SET db_user = 'nobody' WHERE id = %s",
        "DELETE FROM core_auditcapture WHERE id = %s",
    ):
        with pytest.raises(DatabaseError, match="append-only"), transaction.atomic():
            _sql(sql, [cid])


# ---- tampered result, raw file, re-chained and truncated trail -----------------------------


@pytest.fixture
def certifiable(pg):
    device, profile = F.make_device(), F.make_profile()
    tolerance = make_tolerance(device_model=device.device_model, profile=profile)
    run = make_done_run(
        device=F.make_device(device_model=tolerance.device_model), profile=tolerance.profile
    )
    return run, tolerance


def test_a_result_changed_by_sql_with_its_trigger_dropped_is_shown_refused_and_audited(
    certifiable, client
):
    run, tolerance = certifiable
    with pytest.raises(DatabaseError, match="append-only"), transaction.atomic():
        _sql("UPDATE benchruns_analysisresult SET sigma_deg = 0.01 WHERE id = %s", [run.result.pk])
    for sql in dbguard.unguard_sql("postgresql"):
        _sql(sql)
    _sql("UPDATE benchruns_analysisresult SET sigma_deg = 0.01 WHERE id = %s", [run.result.pk])
    client.force_login(F.make_user(role=roles.QA_LEAD))
    page = client.get(reverse("benchruns:run_detail", args=[run.pk]))
    assert b'data-integrity="result_values_mismatch"' in page.content
    api = client.get(f"/api/v1/bench-runs/{run.pk}/")
    assert api.status_code == 409 and api.json()["code"] == "result_values_mismatch"
    with pytest.raises(cert_services.CertificationError) as err:
        cert_services.certificate_prepare(
            run=run, tolerance=tolerance, prepared_by=F.make_user(role=roles.QA_OPERATOR)
        )
    assert [c.code for c in err.value.conditions] == ["integrity"]
    assert AuditEntry.objects.filter(
        model="benchruns.analysisresult",
        object_pk=str(run.result.pk),
        changes__event="integrity_failure",
    ).exists()
    # The SQL change itself is captured and lands in the chain too.
    assert reconcile_capture() >= 1
    captured = AuditEntry.objects.filter(
        model="benchruns.analysisresult", object_pk=str(run.result.pk), changes__has_key="captured"
    ).get()
    assert captured.changes["sigma_deg"][1] == 0.01
    assert AnalysisResult.objects.get(pk=run.result.pk).sigma_deg == 0.01


def test_a_raw_file_changed_on_disk_is_refused_by_the_api(certifiable, client):
    run, _tolerance = certifiable
    raw = run.raw_files.get()
    with open(raw.file.path, "ab") as fh:
        fh.write(b"0,0,0\n")
    client.force_login(F.make_user(role=roles.AUDITOR))
    resp = client.get(f"/api/v1/raw-files/{raw.pk}/download/")
    assert resp.status_code == 409 and resp.json()["code"] == "raw_file_hash_mismatch"
    assert "X-Content-SHA256" not in resp


def test_a_rechained_trail_and_a_truncated_one_are_detected(pg, settings, tmp_path):
    from tests.web.core.test_audit_anchor import make_entries, rechain, unprotect

    settings.AUDIT_HEAD_DIR = tmp_path / "heads"
    entries = make_entries(5)
    rechain(entries[1].seq, reason="rewritten without the key")
    rep = verify_chain_report(published=False)
    assert not rep.ok and rep.problems[0].startswith(f"entry #{entries[1].seq}: its MAC")
    _sql("ALTER TABLE core_auditentry ENABLE TRIGGER core_auditentry_append_only")

    head = publish_head()
    seq = json.loads(head.read_text())["seq"]
    unprotect()
    _sql("DELETE FROM core_auditentry WHERE seq >= %s", [seq])
    rep = verify_chain_report()
    assert not rep.ok and "truncated" in rep.problems[-1]


def test_the_reconcile_command_lists_then_records_a_raw_sql_change(pg):
    device = F.make_device()
    _sql("UPDATE devices_device SET firmware = 'patched' WHERE id = %s", [device.pk])
    out = io.StringIO()
    call_command("reconcile_audit_capture", "--dry-run", stdout=out)
    assert "UPDATE of devices_device row" in out.getvalue() and "1 change(s)" in out.getvalue()
    out = io.StringIO()
    call_command("reconcile_audit_capture", stdout=out)
    assert out.getvalue().startswith("1 captured change(s) recorded")
    call_command("verify_audit_chain", stdout=io.StringIO())
