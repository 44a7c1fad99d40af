"""The audit trail: append-only in the database, hash-chained, verifiable from the command line
and from an export; a tampered row is found.

To tamper, the test first removes the protection the way an attacker with DDL rights would —
PostgreSQL: ``ALTER TABLE core_auditentry DISABLE TRIGGER …``; SQLite: ``DROP TRIGGER …`` —
and then edits a row with raw SQL. The test transaction rolls both back.
"""

import csv
import io
import json

import pytest
from django.core.management import call_command
from django.core.management.base import CommandError
from django.db import IntegrityError, connection, transaction
from django.urls import reverse

from dynerr_web.core.audit import audit_context, export_json, verify_chain_report, verify_export
from dynerr_web.core.models import AuditEntry
from dynerr_web.registry.models import DeviceType
from tests.web import factories as F

from .factories import make_issued

pytestmark = pytest.mark.django_db


def _sql(sql, params=()):
    with connection.cursor() as cur:
        cur.execute(sql, params)


def _unprotect():
    if connection.vendor == "postgresql":
        _sql("ALTER TABLE core_auditentry DISABLE TRIGGER core_auditentry_append_only")
    else:
        _sql("DROP TRIGGER core_auditentry_no_update")
        _sql("DROP TRIGGER core_auditentry_no_delete")


def test_a_certificate_flow_leaves_a_chain_that_verifies(client):
    cert = make_issued()
    client.force_login(F.make_user(role="auditor"))
    client.get(reverse("certificates:pdf", args=[cert.pk]))
    events = set(
        AuditEntry.objects.filter(
            model="certificates.certificate", object_pk=str(cert.pk)
        ).values_list("changes__event", flat=True)
    )
    assert {"signed", "download"} <= events
    report = verify_chain_report()
    assert report.ok and report.checked == AuditEntry.objects.count()
    out = io.StringIO()
    call_command("verify_audit_chain", stdout=out)
    assert "chain intact" in out.getvalue()


def test_the_database_refuses_to_update_or_delete_an_entry():
    make_issued()
    seq = AuditEntry.objects.order_by("seq").values_list("seq", flat=True).first()
    for sql in (
        "UPDATE core_auditentry SET reason = 'rewritten' WHERE seq = %s",
        "DELETE FROM core_auditentry WHERE seq = %s",
    ):
        with pytest.raises(IntegrityError), transaction.atomic():
            _sql(sql, [seq])
    assert AuditEntry.objects.filter(seq=seq, reason="rewritten").count() == 0


def test_a_tampered_row_is_detected_and_the_command_exits_non_zero():
    make_issued()
    victim = AuditEntry.objects.filter(model="certificates.certificate").order_by("seq").first()
    _unprotect()
    _sql("UPDATE core_auditentry SET reason = %s WHERE seq = %s", ["nothing to see", victim.seq])
    report = verify_chain_report()
    assert not report.ok
    assert report.problems[0].startswith(f"entry #{victim.seq}: content does not match")
    with pytest.raises(CommandError, match="audit chain broken"):
        call_command("verify_audit_chain", stdout=io.StringIO(), stderr=io.StringIO())
    # From the shell: manage.py verify_audit_chain → exit status 1.
    from dynerr_web.certification.management.commands.verify_audit_chain import Command

    cmd = Command(stdout=io.StringIO(), stderr=io.StringIO())
    with pytest.raises(SystemExit) as exit_:
        cmd.run_from_argv(["manage.py", "verify_audit_chain"])
    assert exit_.value.code == 1


def test_a_deleted_row_breaks_the_link_and_a_deleted_tail_needs_the_head_anchor():
    make_issued()
    seqs = list(AuditEntry.objects.order_by("seq").values_list("seq", flat=True))
    head = verify_chain_report().head_hash
    _unprotect()
    _sql("DELETE FROM core_auditentry WHERE seq = %s", [seqs[1]])
    report = verify_chain_report()
    assert not report.ok and f"entry #{seqs[2]}: prev_hash" in report.problems[0]
    _sql("DELETE FROM core_auditentry WHERE seq >= %s", [seqs[1]])  # now only the tail is gone
    assert verify_chain_report(published=False).ok  # a shorter chain is still a chain …
    anchored = verify_chain_report(expect_head=head, published=False)
    assert not anchored.ok and "expected head" in anchored.problems[0]  # … unless anchored
    # … and the head printed on the certificate anchors it without --head.
    published = verify_chain_report()
    assert not published.ok and "truncated" in published.problems[-1]


def test_deleting_a_user_keeps_their_entries_and_the_chain():
    user = F.make_user(role="qa_lead")
    with audit_context(actor=user, reason="new sensor type"):
        DeviceType.objects.create(code="x", name="X", kind="other", quantity="roll")
    make_issued()
    n = AuditEntry.objects.filter(actor_username=user.username).count()
    assert n > 0
    user.delete()  # SET NULL of actor_id: the one UPDATE the trigger allows
    assert AuditEntry.objects.filter(actor_username=user.username, actor=None).count() == n
    assert verify_chain_report().ok


def test_a_json_export_verifies_offline_and_a_changed_value_in_it_is_found(tmp_path):
    make_issued()
    path = tmp_path / "trail.json"
    call_command("export_audit", "--format", "json", "--output", str(path))
    data = json.loads(path.read_text())
    assert data["format"] == "dynerr-audit/1"
    # The export command itself is recorded after the export was written.
    assert len(data["entries"]) == AuditEntry.objects.count() - 1
    assert verify_export(data).ok
    call_command("verify_audit_chain", "--file", str(path), stdout=io.StringIO())
    data["entries"][3]["reason"] = "edited in the file"
    bad = verify_export(data)
    assert not bad.ok and f"entry #{data['entries'][3]['seq']}" in bad.problems[0]
    path.write_text(json.dumps(data))
    with pytest.raises(CommandError):
        call_command(
            "verify_audit_chain", "--file", str(path), stdout=io.StringIO(), stderr=io.StringIO()
        )


def test_a_csv_export_carries_what_each_hash_covers():
    make_issued()
    out = io.StringIO()
    call_command(
        "export_audit", "--format", "csv", "--model", "certificates.certificate", stdout=out
    )
    rows = list(csv.DictReader(io.StringIO(out.getvalue())))
    assert rows and {r["model"] for r in rows} == {"certificates.certificate"}
    for r in rows:
        body = {
            k: r[k]
            for k in ("at", "actor", "action", "model", "object_pk", "object_repr", "reason")
        }
        body["changes"] = json.loads(r["changes"])
        assert AuditEntry.hash_of(r["prev_hash"], body) == r["hash"]


def test_auditors_read_filter_and_export_the_trail_and_operators_may_not(client):
    cert = make_issued()
    client.force_login(F.make_user(role="auditor"))
    page = client.get(
        reverse("certificates:audit"), {"model": "certificates.certificate", "verify": "1"}
    ).content.decode()
    assert 'data-chain="intact"' in page and cert.number in page
    resp = client.get(
        reverse("certificates:audit_export", args=["json"]), {"model": "certificates.certificate"}
    )
    data = json.loads(b"".join(resp.streaming_content))
    assert resp.status_code == 200 and data["filters"] == {"model": "certificates.certificate"}
    assert verify_export(data).ok
    assert AuditEntry.objects.filter(changes__event="export").exists()
    client.force_login(F.make_user(role="qa_operator"))
    assert client.get(reverse("certificates:audit")).status_code == 403
    assert client.get(reverse("certificates:audit_export", args=["csv"])).status_code == 403


def test_export_json_streams_a_document_that_parses():
    make_issued()
    text = "".join(export_json(AuditEntry.objects.order_by("seq")))
    data = json.loads(text)
    assert data["head"]["hash"] == AuditEntry.objects.order_by("-seq").first().hash


def test_the_signed_certificate_prints_the_audit_head_it_was_signed_on():
    cert = make_issued()
    head = cert.figures["audit_head"]
    # Truth: the entry of that seq in the trail, and the PDF's own text.
    assert AuditEntry.objects.get(seq=head["seq"]).hash == head["hash"]
    report = verify_chain_report()
    assert report.ok and report.anchors >= 1
    from pypdf import PdfReader

    with cert.pdf.open("rb") as fh:
        text = "".join(page.extract_text() for page in PdfReader(fh).pages)
    assert head["hash"][:32] in text.replace("\n", "")
