"""Issue 22, remaining gaps of item 2: a calibrations API.

Read-only endpoints of reference standards and their calibration certificates (everyone
reads, as the pages), each calibration naming its file's SHA-256 (truth: hashlib on the
uploaded bytes), the file served byte for byte or refused when its bytes changed, and the
DCC import by multipart POST (QA leads and admins, as the form) with the form's refusals and
nothing recorded when refused.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
from django.core.files.storage import default_storage
from rest_framework.test import APIClient

from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from dynerr_web.lab.standards import services
from dynerr_web.lab.standards.models import StandardCalibration
from tests.web import factories as F

from .test_dcc_import import GOOD, VARIANTS

pytestmark = pytest.mark.django_db

MULTI = (
    Path(__file__).resolve().parents[3] / "fixtures" / "dcc" / "inclinometer_multipoint.xml"
).read_bytes()
READERS = (roles.QA_OPERATOR, roles.QA_LEAD, roles.MANAGER, roles.AUDITOR, roles.ADMIN)


def _client(role: str) -> APIClient:
    c = APIClient()
    c.force_authenticate(F.make_user(role=role))
    return c


@pytest.fixture
def standard(lead):
    return services.standard_create(
        code="inc-api", name="reference inclinometer", serial="SN-7781", user=lead
    )


@pytest.fixture
def imported(standard, lead):
    return services.standard_calibration_import_dcc(
        standard=standard, file=F.uploaded("CAL-2026-0415.xml", GOOD), user=lead
    )


def _post(client, standard_pk, data: bytes, name="d.xml", **extra):
    return client.post(
        f"/api/v1/standards/{standard_pk}/import-dcc/",
        {"file": F.uploaded(name, data), **extra},
        format="multipart",
    )


@pytest.mark.parametrize("role", READERS)
def test_every_role_reads_the_standards_and_calibrations_with_the_files_hash(
    standard, imported, role
):
    c = _client(role)
    sha = hashlib.sha256(GOOD).hexdigest()
    listed = c.get("/api/v1/standards/")
    assert listed.status_code == 200
    rows = listed.json()["results"] if "results" in listed.json() else listed.json()
    row = next(r for r in rows if r["code"] == "inc-api")
    assert row["current_calibration"]["file_sha256"] == sha
    detail = c.get(f"/api/v1/standards/{standard.pk}/").json()
    assert [cal["file_sha256"] for cal in detail["calibrations"]] == [sha]
    cal = c.get(f"/api/v1/calibrations/{imported.pk}/").json()
    assert (cal["certificate_number"], cal["value_deg"], cal["uncertainty_deg"]) == (
        "CAL-2026-0415",
        10.0021,
        0.0035,
    )
    assert cal["file_size"] == len(GOOD) and cal["standard_code"] == "inc-api"
    assert c.get(f"/api/v1/standards/{standard.pk}/calibrations/").json()[0]["id"] == imported.pk
    filtered = c.get(f"/api/v1/calibrations/?standard={standard.pk}").json()
    filtered = filtered["results"] if isinstance(filtered, dict) else filtered
    assert [f["id"] for f in filtered] == [imported.pk]
    got = c.get(cal["file_url"])
    assert got.status_code == 200 and got.content == GOOD and got["X-Content-SHA256"] == sha


def test_a_file_whose_bytes_changed_is_refused_not_served(imported):
    with default_storage.open(imported.file.name, "wb") as fh:
        fh.write(GOOD.replace(b"10.0021", b"10.0022"))
    got = _client(roles.AUDITOR).get(f"/api/v1/calibrations/{imported.pk}/file/")
    assert got.status_code == 409 and b"calibration_file_hash_mismatch" in got.content


def test_a_lead_imports_a_dcc_by_multipart_post(standard):
    c = _client(roles.QA_LEAD)
    resp = _post(c, standard.pk, GOOD, name="CAL-2026-0415.xml")
    assert resp.status_code == 201, resp.content
    body = resp.json()
    assert body["file_sha256"] == hashlib.sha256(GOOD).hexdigest()
    assert (body["due_on"], body["uncertainty_k"]) == ("2027-03-12", 2.0)
    cal = StandardCalibration.objects.get()
    with cal.file.open("rb") as fh:
        assert fh.read() == GOOD
    again = _post(c, standard.pk, GOOD, name="renamed.xml")
    assert again.status_code == 400
    assert again.json()["errors"]["non_field_errors"][0]["code"] == "dcc_already_imported"


def test_several_results_are_listed_then_the_chosen_one_is_imported(standard):
    c = _client(roles.ADMIN)
    resp = _post(c, standard.pk, MULTI)
    assert resp.status_code == 400 and StandardCalibration.objects.count() == 0
    body = resp.json()
    assert body["errors"]["result"][0]["code"] == "dcc_ambiguous"
    keys = [r["key"] for r in body["results"]]
    assert keys == ["q2.1", "q2.2", "q2.3", "q2.4", "q2.5", "q3"]
    point = next(r for r in body["results"] if r["key"] == "q2.4")
    assert (point["value"], point["uncertainty"], point["reference"]) == (
        "5.0017",
        "0.0036",
        "5 \\degree",
    )
    resp = _post(c, standard.pk, MULTI, result="q2.4")
    assert resp.status_code == 201, resp.content
    assert (resp.json()["value_deg"], resp.json()["uncertainty_deg"]) == (5.0017, 0.0036)
    wrong = services.ReferenceStandard.objects.create(code="inc-b", name="b", serial="SN-7781")
    refused = _post(c, wrong.pk, MULTI.replace(b"CAL-2026-0522", b"CAL-2026-0523"), result="q7")
    assert refused.json()["errors"]["non_field_errors"][0]["code"] == "dcc_no_such_result"


@pytest.mark.parametrize("code", sorted(set(VARIANTS) - {"dcc_ambiguous"}))
def test_the_api_refuses_what_the_form_refuses_and_records_nothing(standard, code):
    c = _client(roles.QA_LEAD)
    audit = AuditEntry.objects.count()
    resp = _post(c, standard.pk, VARIANTS[code])
    assert resp.status_code == 400
    err = resp.json()["errors"]["non_field_errors"][0]
    assert err["code"] == code and err["message"].startswith(f"{code}:")
    assert StandardCalibration.objects.count() == 0 and AuditEntry.objects.count() == audit


def test_the_ambiguous_variant_is_refused_with_its_choices(standard):
    resp = _post(_client(roles.QA_LEAD), standard.pk, VARIANTS["dcc_ambiguous"])
    assert resp.status_code == 400 and len(resp.json()["results"]) == 2


def test_the_schema_message_comes_in_russian_too(standard):
    c = _client(roles.QA_LEAD)
    resp = c.post(
        f"/api/v1/standards/{standard.pk}/import-dcc/",
        {"file": F.uploaded("x.xml", VARIANTS["dcc_invalid"])},
        format="multipart",
        HTTP_ACCEPT_LANGUAGE="ru",
    )
    message = resp.json()["errors"]["non_field_errors"][0]["message"]
    assert "Файл не проходит проверку по схеме DCC" in message and "'moon'" in message


@pytest.mark.parametrize("role", [roles.QA_OPERATOR, roles.MANAGER, roles.AUDITOR])
def test_readers_cannot_import_and_are_refused_before_the_lookup(standard, role):
    c = _client(role)
    assert _post(c, standard.pk, GOOD).status_code == 403
    assert _post(c, 999999, GOOD).status_code == 403
    assert StandardCalibration.objects.count() == 0


def test_anonymous_reads_nothing():
    assert APIClient().get("/api/v1/calibrations/").status_code in (401, 403)
