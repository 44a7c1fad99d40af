"""The signed type-test report: every planned test with its clause, result, U and verdict,
signed with the laboratory's key, issued once by a QA lead and kept (append-only, database
triggers), served as the stored bytes to the certificate readers; a re-issue after a new
result is a new report naming the one it supersedes; issues and downloads are audited."""

from __future__ import annotations

import hashlib
import io
from pathlib import Path

import pytest
from django.core.exceptions import PermissionDenied, ValidationError
from django.db import DatabaseError, connection, transaction
from django.urls import reverse
from pypdf import PdfReader

from dynerr_web.certification import signing
from dynerr_web.certification.models import TypeTestReport
from dynerr_web.certification.pages import typetest_report_context
from dynerr_web.certification.typetest_report import typetest_report_current, typetest_report_issue
from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from dynerr_web.testing.typetests import services
from tests.web import factories as F
from tests.web.testing.typetests.helpers import planned_device, record_files, uploads

pytestmark = pytest.mark.django_db


@pytest.fixture
def record(tmp_path):
    lead = F.make_user(role=roles.QA_LEAD)
    _device, plan, record = planned_device("compass", lead)
    files = record_files("compass", tmp_path / "c")
    for test in ("follow_up", "static", "swirl"):  # card settling left out: "not made"
        services.type_test_result_upload(
            record=record, item=plan.items.get(test=test), files=uploads(files[test]), user=lead
        )
    return record


def _text(data: bytes) -> str:
    return " ".join(" ".join(p.extract_text() for p in PdfReader(io.BytesIO(data)).pages).split())


@pytest.fixture
def issued(record):
    lead = F.make_user(role=roles.QA_LEAD)
    return typetest_report_issue(record=record, user=lead), lead


def test_the_report_prints_every_test_and_is_signed_by_the_lab(client, record, issued):
    report, lead = issued
    auditor = F.make_user(role=roles.AUDITOR)
    client.force_login(auditor)
    r = client.get(reverse("certificates:typetest_report", args=[record.pk]))
    assert r.status_code == 200 and r["Content-Type"] == "application/pdf"
    data = r.content
    # the stored bytes: their SHA-256 is the one recorded at issue
    assert hashlib.sha256(data).hexdigest() == r["X-Content-SHA256"] == report.pdf_sha256
    with report.pdf.open("rb") as fh:
        assert fh.read() == data
    check = signing.verify_pdf(data)
    assert check.present and check.intact and check.valid and check.trusted
    text = _text(data)
    assert f"TT-{record.pk:06d}-1" in text and record.device.serial in text
    # every planned test, with its clause; the swirl limit 108/H at H = 18 µT is 6°
    for row in ("погрешность слежения", "swirl error", "card settling", "не проведено"):
        assert row in text, row
    assert "ISO 22090-2 (2014)" in text and "ISO/DIS 25862" in text
    assert "≤ 6.000" in text
    # the follow-up at 20°/s names its rate band
    assert "10–20°/s" in text
    assert "Испытания не завершены" in text
    events = AuditEntry.objects.filter(
        model="testing.typetestrecord", object_pk=str(record.pk), action="event"
    )
    issue = next(e for e in events if e.changes.get("event") == "typetest_report")
    down = next(e for e in events if e.changes.get("event") == "typetest_report_download")
    assert issue.actor_id == lead.pk and issue.changes["sha256"] == report.pdf_sha256
    assert down.actor_id == auditor.pk and down.changes["sha256"] == report.pdf_sha256
    # a second download serves the same bytes and issues nothing
    again = client.get(reverse("certificates:typetest_report", args=[record.pk])).content
    assert again == data and TypeTestReport.objects.count() == 1


def test_nothing_to_reissue_until_a_result_changes_then_a_new_report_supersedes(
    tmp_path, record, issued
):
    report, lead = issued
    with pytest.raises(ValidationError) as exc:
        typetest_report_issue(record=record, user=lead)
    assert exc.value.code == "report_current"
    assert TypeTestReport.objects.count() == 1
    files = record_files("compass", tmp_path / "again")
    services.type_test_result_upload(
        record=record,
        item=record.plan.items.get(test="card_settling"),
        files=uploads(files["card_settling"]),
        user=lead,
    )
    # the record page says the latest report no longer states the record
    assert typetest_report_context(record=record, user=lead)["typetest_report_stale"] is True
    second = typetest_report_issue(record=record, user=lead)
    assert typetest_report_context(record=record, user=lead)["typetest_report_stale"] is False
    assert second.number == f"TT-{record.pk:06d}-2" and second.supersedes_id == report.pk
    assert second.content_sha256 != report.content_sha256
    with second.pdf.open("rb") as fh:
        text = _text(fh.read())
    assert f"TT-{record.pk:06d}-1" in text  # names the one it supersedes
    assert typetest_report_current(record) == second


def test_only_a_qa_lead_issues(record):
    for role in set(roles.ALL_ROLES) - {roles.QA_LEAD}:
        with pytest.raises(PermissionDenied):
            typetest_report_issue(record=record, user=F.make_user(role=role))
    assert TypeTestReport.objects.count() == 0


def test_an_issued_report_is_kept_unchanged_by_the_database(record, issued):
    report, _lead = issued
    with pytest.raises(ValidationError):
        report.save()
    with pytest.raises(ValidationError):
        report.delete()
    with pytest.raises(ValidationError):
        TypeTestReport.objects.filter(pk=report.pk).update(verdict="pass")
    # the database refuses too (certification.dbguard), whatever client writes
    for sql in (
        "UPDATE certification_typetestreport SET verdict = 'pass' WHERE id = %s",
        "DELETE FROM certification_typetestreport WHERE id = %s",
    ):
        with pytest.raises(DatabaseError), transaction.atomic(), connection.cursor() as cur:
            cur.execute(sql, [report.pk])
    report.refresh_from_db()
    assert report.verdict == "incomplete" and report.mac_ok()


def test_a_changed_stored_file_is_not_served(client, record, issued, settings):
    report, _lead = issued
    path = Path(settings.MEDIA_ROOT) / report.pdf.name
    path.write_bytes(path.read_bytes() + b"%tampered")
    client.force_login(F.make_user(role=roles.MANAGER))
    r = client.get(reverse("certificates:typetest_report", args=[record.pk]))
    assert r.status_code == 409 and b"cannot be trusted" in r.content


def test_the_report_is_for_the_certificate_readers_only(client, record, issued):
    url = reverse("certificates:typetest_report", args=[record.pk])
    assert client.get(url).status_code == 302
    for role in roles.ALL_ROLES:
        client.force_login(F.make_user(role=role))
        assert client.get(url).status_code == 200, role
        client.logout()
    client.force_login(F.make_user(role=None))
    assert client.get(url).status_code == 403
    issue = reverse("certificates:typetest_report_issue", args=[record.pk])
    for role in set(roles.ALL_ROLES) - {roles.QA_LEAD}:
        client.force_login(F.make_user(role=role))
        assert client.post(issue).status_code == 403, role
    assert TypeTestReport.objects.count() == 1


def test_a_record_without_a_report_has_none_to_download(client, record):
    client.force_login(F.make_user(role=roles.MANAGER))
    assert client.get(reverse("certificates:typetest_report", args=[record.pk])).status_code == 404


def test_the_record_page_links_the_report_and_a_lead_issues_it(client, record):
    client.force_login(F.make_user(role=roles.QA_LEAD))
    page = reverse("typetests:record", args=[record.device_id])
    html = client.get(page).content.decode()
    assert 'data-action="issue-report"' in html
    r = client.post(reverse("certificates:typetest_report_issue", args=[record.pk]))
    assert r.status_code == 302
    html = client.get(page).content.decode()
    assert reverse("certificates:typetest_report", args=[record.pk]) in html
    assert f"TT-{record.pk:06d}-1" in html and 'data-action="issue-report"' not in html
