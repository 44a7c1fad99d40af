"""Issue 22 item 3: ``manage.py validate_software`` runs the reference cases and the
installation checks and keeps a signed report; administrators see the reports and are warned
when the software changed since the last pass; every certificate names the report in force.

Truths: the report's hashes recomputed from the stored bytes, the lab key's signature check
(pyHanko), the JSON embedded in the signed PDF compared byte for byte, and a deliberately
broken case (a wrong expected σ) that must fail.
"""

from __future__ import annotations

import hashlib
import io
import json
import shutil

import pytest
from django.core.exceptions import ValidationError
from django.core.management import CommandError, call_command
from django.db import DatabaseError, connection, transaction
from django.test import Client
from django.urls import reverse
from pypdf import PdfReader

from analysis.validation import CASES_DIR
from dynerr_web.certification import dcc, signing
from dynerr_web.certification import figures as fig
from dynerr_web.certification.models import ValidationReport
from dynerr_web.certification.validation import selectors
from dynerr_web.certification.validation.services import (
    validation_report_json_name,
    validation_run,
)
from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from tests.web import factories as F

from .factories import make_issued

pytestmark = pytest.mark.django_db

#: Two fast analytic cases: enough to make a passing report in well under a second.
FAST = ("S1-sines-blackman-tukey.json", "D1-deterministic-table.json")


def _cases(tmp_path, names=FAST, *, break_sigma=False):
    folder = tmp_path / "cases"
    folder.mkdir()
    for name in names:
        shutil.copy(CASES_DIR / name, folder / name)
    if break_sigma:
        path = folder / "S1-sines-blackman-tukey.json"
        data = json.loads(path.read_text(encoding="utf-8"))
        data["checks"][0]["value"] *= 1.01
        path.write_text(json.dumps(data), encoding="utf-8")
    return folder


def _pdf_text(data: bytes) -> str:
    return " ".join(p.extract_text() for p in PdfReader(io.BytesIO(data)).pages)


def test_the_command_runs_the_whole_pack_and_keeps_a_signed_report(real_data, capsys):
    admin = F.make_user(role=roles.ADMIN, username="val-admin")
    call_command("validate_software", "--quick", "--user", admin.username)
    report = ValidationReport.objects.get()
    assert report.status == "pass" and report.variant == "quick" and report.ran_by == admin
    assert report.number.startswith("VAL-") and report.mac_ok()
    body = report.report_json.encode()
    assert hashlib.sha256(body).hexdigest() == report.json_sha256
    with report.pdf.open("rb") as fh:
        pdf = fh.read()
    assert hashlib.sha256(pdf).hexdigest() == report.pdf_sha256
    check = signing.verify_pdf(pdf)
    assert check.ok, check.message
    assert signing.attachments_of(pdf)[validation_report_json_name(report.number)] == body
    data = json.loads(body)
    assert data["software_sha256"] == report.software_sha256
    assert {c["name"] for c in data["installation_checks"]} == {
        "migrations",
        "database",
        "storage",
        "fonts",
        "signing key",
    }
    assert all(c["pass"] for c in data["installation_checks"])
    ids = {c["id"] for c in data["pack"]["cases"]}
    assert {"R1-nbp1406-gyro-s330", "U1-budget-monte-carlo", "C1-coverage-ar1"} <= ids
    r1 = next(c for c in data["pack"]["cases"] if c["id"] == "R1-nbp1406-gyro-s330")
    sigma = next(c for c in r1["checks"] if c["quantity"] == "sigma_deg")
    assert sigma["obtained"] == pytest.approx(0.3043269, abs=1e-6) and sigma["pass"]
    text = _pdf_text(pdf)
    assert report.number in text and "R1-nbp1406-gyro-s330" in text
    assert report.number in capsys.readouterr().out
    assert AuditEntry.objects.filter(object_repr__contains=report.number).exists()


def test_a_failing_case_fails_the_command_and_the_failure_is_kept(tmp_path):
    with pytest.raises(CommandError, match="did not pass"):
        call_command("validate_software", "--cases", str(_cases(tmp_path, break_sigma=True)))
    report = ValidationReport.objects.get()
    assert report.status == "fail"
    case = json.loads(report.report_json)["pack"]["cases"][1]
    assert case["id"] == "S1-sines-blackman-tukey" and case["status"] == "fail"
    assert selectors.report_in_force() is None


def test_validation_reports_are_append_only(tmp_path):
    report = validation_run(cases_dir=_cases(tmp_path))
    report.status = "fail"
    with pytest.raises(ValidationError):
        report.save()
    with pytest.raises(ValidationError):
        report.delete()
    with pytest.raises(ValidationError):
        ValidationReport.objects.filter(pk=report.pk).update(status="fail")
    # the database refuses too (certification.dbguard), whatever client writes
    table = ValidationReport._meta.db_table
    for sql in (
        f"UPDATE {table} SET status = 'fail' WHERE id = %s",
        f"DELETE FROM {table} WHERE id = %s",
    ):
        with pytest.raises(DatabaseError), transaction.atomic(), connection.cursor() as cur:
            cur.execute(sql, [report.pk])
    assert ValidationReport.objects.get(pk=report.pk).status == "pass"


def test_only_the_audit_readers_open_the_page_and_the_downloads(tmp_path):
    report = validation_run(cases_dir=_cases(tmp_path))
    pages = [
        reverse("certificates:validation_list"),
        reverse("certificates:validation_json", args=[report.pk]),
        reverse("certificates:validation_pdf", args=[report.pk]),
    ]
    # the audit readers read it (issue 22: an auditor, read-only); operators and managers not
    for role in (roles.QA_OPERATOR, roles.MANAGER):
        c = Client()
        c.force_login(F.make_user(role=role))
        assert [c.get(u).status_code for u in pages] == [403, 403, 403], role
    for role in (roles.QA_LEAD, roles.AUDITOR):
        c = Client()
        c.force_login(F.make_user(role=role))
        assert [c.get(u).status_code for u in pages] == [200, 200, 200], role
    c = Client()
    c.force_login(F.make_user(role=roles.ADMIN))
    page = c.get(pages[0])
    assert page.status_code == 200
    html = page.content.decode()
    assert report.number in html and "data-validation-warning" not in html
    got = c.get(pages[1])
    assert got.content == report.report_json.encode()
    pdf = b"".join(c.get(pages[2]).streaming_content)
    assert hashlib.sha256(pdf).hexdigest() == report.pdf_sha256


def test_administrators_are_warned_when_the_software_changed_since_the_last_pass(
    tmp_path, monkeypatch
):
    report = validation_run(cases_dir=_cases(tmp_path))
    admin = Client()
    admin.force_login(F.make_user(role=roles.ADMIN))
    assert "data-validation-warning" not in admin.get(reverse("home")).content.decode()
    # Another software identity is running now (a changed source file, a library upgrade).
    monkeypatch.setattr(selectors, "software_sha256", lambda identity=None: "f" * 64)
    page = admin.get(reverse("certificates:validation_list")).content.decode()
    assert "data-validation-warning" in page and report.number in page
    assert "data-validation-warning" in admin.get(reverse("home")).content.decode()
    lead = Client()
    lead.force_login(F.make_user(role=roles.QA_LEAD))
    assert "data-validation-warning" not in lead.get(reverse("home")).content.decode()


def test_a_certificate_names_the_report_in_force_in_its_record_pdf_and_dcc(tmp_path):
    report = validation_run(cases_dir=_cases(tmp_path))
    cert = make_issued()
    v = cert.figures["validation"]
    assert v["number"] == report.number and v["sha256"] == report.json_sha256
    with cert.pdf.open("rb") as fh:
        text = _pdf_text(fh.read())
    assert report.number in text and report.json_sha256[:20] in text.replace("\n", "")
    xml = dcc.dcc_xml(cert).decode()
    assert 'id="softwareValidation"' in xml and report.json_sha256 in xml
    dcc.validate_dcc(dcc.dcc_xml(cert), number=cert.number)  # still valid against the XSD


def test_without_a_passing_report_the_certificate_says_none_is_in_force(tmp_path):
    validation_run(cases_dir=_cases(tmp_path, break_sigma=True))  # a failed run is no pass
    cert = make_issued()
    assert cert.figures["validation"]["number"] == ""
    with cert.pdf.open("rb") as fh:
        assert "no validation report in force" in _pdf_text(fh.read()).replace("\n", " ")
    assert "No software validation report in force" in dcc.dcc_xml(cert).decode()


def test_a_certificate_signed_before_validation_existed_keeps_its_stored_figures():
    cert = make_issued()
    stored = dict(cert.figures)
    stored.pop("validation")  # as a certificate signed before issue 22 item 3 stored it
    again = fig.CertificateFigures.from_dict(stored)
    assert again.validation is None and again.to_dict() == stored
