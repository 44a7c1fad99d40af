"""Issue 22 item 3, remaining gaps: the validation report's PDF is a pure function of its stored
JSON, so an assessor rebuilds it and compares; the page shows each case (expected, obtained,
tolerance, pass) and the audit readers (not only administrators) read and download the
report; only administrators run it (on the server).

Truths: the numbers of the stored JSON looked for in the PDF's own text (pypdf), a copy of
the JSON with one case altered (the rebuilt PDF must differ where it was altered and nowhere
else), the signed file's bytes.
"""

from __future__ import annotations

import json
import shutil

import pytest
from django.core.management import CommandError, call_command
from django.test import Client
from django.urls import reverse

from analysis.validation import CASES_DIR
from dynerr_web.certification.validation.rebuild import (
    check_rebuild,
    pdf_text_lines,
    rebuild_pdf,
)
from dynerr_web.certification.validation.services import validation_run
from dynerr_web.core import roles
from tests.web import factories as F

pytestmark = pytest.mark.django_db

FAST = ("S1-sines-blackman-tukey.json", "D1-deterministic-table.json")


@pytest.fixture
def report(tmp_path):
    folder = tmp_path / "cases"
    folder.mkdir()
    for name in FAST:
        shutil.copy(CASES_DIR / name, folder / name)
    return validation_run(cases_dir=folder)


def _stored_pdf(report) -> bytes:
    with report.pdf.open("rb") as fh:
        return fh.read()


def _altered(report, new_obtained: float) -> tuple[str, dict]:
    data = json.loads(report.report_json)
    case = data["pack"]["cases"][0]
    case["checks"][0]["obtained"] = new_obtained
    return json.dumps(data, indent=2, ensure_ascii=False), case


def test_the_pdf_states_every_number_of_the_json(report):
    text = " ".join(pdf_text_lines(_stored_pdf(report)))
    data = json.loads(report.report_json)
    assert data["number"] in text and data["software_sha256"][:40] in text.replace(" ", "")
    n = 0
    for case in data["pack"]["cases"]:
        for c in case["checks"]:
            assert f"{c['obtained']:.10g}" in text, (case["id"], c["quantity"])
            assert c["expected"].split(" ±")[0] in text
            n += 1
    assert n >= 2


def test_the_stored_report_rebuilds_to_the_same_text_and_bytes(report):
    check = check_rebuild(report)
    assert check.ok and check.same_text and check.same_bytes, check
    assert check.json_sha256_ok and check.embedded_json_ok and check.differences == ()
    # a pure function: twice the same JSON, twice the same bytes
    assert rebuild_pdf(report.report_json) == rebuild_pdf(report.report_json)
    assert _stored_pdf(report).startswith(rebuild_pdf(report.report_json))


def test_a_copy_of_the_json_with_one_case_altered_rebuilds_to_a_different_pdf(report):
    data = json.loads(report.report_json)
    old = data["pack"]["cases"][0]["checks"][0]["obtained"]
    new = old * 1.5 + 0.123
    text, _case = _altered(report, new)
    check = check_rebuild(report, json_text=text)
    assert not check.ok and not check.same_text and not check.same_bytes
    assert not check.json_sha256_ok and not check.embedded_json_ok
    removed = [d for d in check.differences if d.startswith("-")]
    added = [d for d in check.differences if d.startswith("+")]
    assert any(f"{old:.10g}" in d for d in removed), check.differences
    assert any(f"{new:.10g}" in d for d in added), check.differences
    # only the altered line differs
    assert len(removed) == len(added) == 1


def test_the_command_rebuilds_a_report_and_fails_on_an_altered_copy(report, tmp_path, capsys):
    call_command("validate_software", "--rebuild", report.number, "--out", str(tmp_path / "r.pdf"))
    out = capsys.readouterr().out
    assert f"{report.number}: text same" in out and "bytes same" in out
    assert _stored_pdf(report).startswith((tmp_path / "r.pdf").read_bytes())
    text, _case = _altered(report, 42.4242)
    copy = tmp_path / "copy.json"
    copy.write_text(text, encoding="utf-8")
    with pytest.raises(CommandError, match="does not say what the JSON says"):
        call_command("validate_software", "--rebuild", report.number, "--from-json", str(copy))
    out = capsys.readouterr().out
    assert "text DIFFERENT" in out and "+" in out and "42.4242" in out
    with pytest.raises(CommandError, match="no validation report"):
        call_command("validate_software", "--rebuild", "VAL-1999-0001")


@pytest.mark.parametrize("role", [roles.AUDITOR, roles.QA_LEAD, roles.ADMIN])
def test_audit_readers_see_each_case_and_download_the_report(report, role):
    c = Client()
    c.force_login(F.make_user(role=role))
    data = json.loads(report.report_json)
    for url in (
        reverse("certificates:validation_list"),
        reverse("certificates:validation_detail", args=[report.pk]),
    ):
        page = c.get(url)
        assert page.status_code == 200, url
        html = page.content.decode()
        for case in data["pack"]["cases"]:
            for ch in case["checks"]:
                assert f'data-case="{case["id"]}" data-quantity="{ch["quantity"]}"' in html
                assert f"{ch['obtained']:.10g}" in html and f"{ch['value']:.10g}" in html
        assert "data-pass" in html and "data-tolerance" in html
    assert c.get(reverse("certificates:validation_json", args=[report.pk])).content == (
        report.report_json.encode()
    )
    pdf = b"".join(
        c.get(reverse("certificates:validation_pdf", args=[report.pk])).streaming_content
    )
    assert pdf == _stored_pdf(report)
    page = c.get(reverse("certificates:validation_detail", args=[report.pk]) + "?check=1")
    assert 'data-rebuild="same"' in page.content.decode()


@pytest.mark.parametrize("role", [roles.QA_OPERATOR, roles.MANAGER])
def test_others_are_refused_before_the_report_is_looked_up(report, role):
    c = Client()
    c.force_login(F.make_user(role=role))
    for name in ("validation_detail", "validation_json", "validation_pdf"):
        assert c.get(reverse(f"certificates:{name}", args=[report.pk])).status_code == 403
        assert c.get(reverse(f"certificates:{name}", args=[999999])).status_code == 403
    assert c.get(reverse("certificates:validation_list")).status_code == 403
