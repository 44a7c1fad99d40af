"""Issue 23 item 3: the dynamic-error certificate gains a section per type test of the same
device — clause, edition, result, U, verdict, date and the result's identity (id, SHA-256 of
its raw files) — frozen into its record (an optional key: older certificates keep their
hashes), printed in the PDF, shown on the certificate page and on /verify/, and stated in the
DCC as results with their conformity. Truths: the uploaded files' bytes hashed here with
hashlib; the rate band and limit of the follow-up at 20°/s as ISO 22090-1:2002 5.3.4 states
them (1.5° for 10–20°/s); the stored checks of the result rows."""

from __future__ import annotations

import hashlib
import io
import struct

import pytest
from django.test import Client
from django.urls import reverse
from pypdf import PdfReader

from dynerr_web.certification import dcc, services
from dynerr_web.certification.figures import CertificateFigures
from dynerr_web.core import roles
from dynerr_web.testing.typetests import services as tt_services
from tests.web import factories as F
from tests.web.testing.typetests.helpers import planned_device, record_files, uploads

from .factories import make_done_run, make_draft, make_issued, make_tolerance

pytestmark = pytest.mark.django_db


def _bits(x: float) -> bytes:
    return struct.pack("<d", x)


@pytest.fixture
def typed(tmp_path):
    """A magnetic compass with follow-up and static results, and a done run of it."""
    lead = F.make_user(role=roles.QA_LEAD)
    device, plan, record = planned_device("compass", lead)
    files = record_files("compass", tmp_path / "c")
    results = {}
    for test in ("follow_up", "static"):
        results[test] = tt_services.type_test_result_upload(
            record=record, item=plan.items.get(test=test), files=uploads(files[test]), user=lead
        )
    profile = F.make_profile(axis="yaw")
    tol = make_tolerance(device_model=device.device_model, profile=profile, sigma_limit_deg=5.0)
    run = make_done_run(device=device, profile=profile, kind="compass")
    return {"record": record, "results": results, "files": files, "run": run, "tol": tol}


def _text(data: bytes) -> str:
    return " ".join(" ".join(p.extract_text() for p in PdfReader(io.BytesIO(data)).pages).split())


def test_the_draft_freezes_each_type_test_with_its_identity(typed):
    draft = make_draft(run=typed["run"], tolerance=typed["tol"])
    tt = draft.figures["type_tests"]
    assert tt["record_id"] == typed["record"].pk
    by_test = {t["test"]: t for t in tt["tests"]}
    assert set(by_test) == {"follow_up", "static", "swirl", "card_settling", "friction"}
    assert by_test["swirl"]["status"] == "missing" and by_test["swirl"]["result_id"] is None
    fu = by_test["follow_up"]
    res = typed["results"]["follow_up"]
    assert fu["result_id"] == res.pk and fu["verdict"] == res.verdict
    [path] = typed["files"]["follow_up"]
    assert [r["sha256"] for r in fu["raw_files"]] == [hashlib.sha256(path.read_bytes()).hexdigest()]
    assert fu["standard"] == "ISO 22090-2" and fu["edition"].startswith("2014")
    assert fu["draft"] is False
    # ISO 25862's numbers are read from its draft (ISO/DIS 25862:2006): said so
    assert by_test["static"]["draft"] is True
    [check] = fu["checks"]
    # the 20°/s plateau is judged in the 10–20°/s band against 1.5° (ISO 22090-1 5.3.4)
    assert check["band"] == "10–20°/s" and check["limit"] == pytest.approx(1.5)
    stored = res.result["checks"][0]
    assert _bits(check["value"]) == _bits(stored["value"]) and _bits(check["U"]) == _bits(
        stored["U"]
    )
    assert fu["made_on"] == res.created_at.date().isoformat()
    # the typed shape round-trips key for key
    assert CertificateFigures.from_dict(draft.figures).to_dict() == draft.figures


def test_a_device_without_type_tests_stores_no_key_and_old_records_keep_their_hash():
    cert = make_issued()
    assert "type_tests" not in cert.figures
    f = CertificateFigures.from_dict(cert.figures)
    assert f.type_tests is None and "type_tests" in f.absent
    assert f.to_dict() == cert.figures
    assert services.record_hash(cert) == cert.record_sha256
    assert services.certificate_integrity(cert).ok


def test_the_issued_pdf_page_verify_and_dcc_carry_the_section(typed):
    cert = make_issued(draft=make_draft(run=typed["run"], tolerance=typed["tol"]))
    fu_res = typed["results"]["follow_up"]
    [raw] = fu_res.raw_files.all()
    # a later result does not change what was issued: the section is frozen
    tt_services.type_test_result_upload(
        record=typed["record"],
        item=typed["record"].plan.items.get(test="swirl"),
        files=uploads(typed["files"]["swirl"]),
        user=F.make_user(role=roles.QA_LEAD),
    )
    manager = F.make_user(role=roles.MANAGER)
    c = Client()
    c.force_login(manager)
    r = c.get(reverse("certificates:pdf", args=[cert.pk]))
    data = b"".join(r.streaming_content)
    assert hashlib.sha256(data).hexdigest() == cert.pdf_sha256
    text = _text(data)
    assert "Типовые испытания / Type tests" in text
    assert "ISO 22090-2 (2014" in text and "10–20°/s" in text
    assert f"№ {fu_res.pk}" in text and raw.sha256 in text.replace(" ", "")
    page = c.get(reverse("certificates:certificate_detail", args=[cert.pk])).content.decode()
    assert 'data-section="type-tests"' in page and f'data-result-id="{fu_res.pk}"' in page
    assert raw.sha256 in page and "10–20°/s" in page
    assert (
        '<tr data-type-test="swirl">' in page
        and "№" not in page.split('data-type-test="swirl"')[1].split("</tr>")[0]
    )
    public = Client().get(reverse("certificates:verify", args=[cert.number])).content.decode()
    assert 'data-section="type-tests"' in public and raw.sha256 in public
    # the DCC validates (certificate_sign refuses one that does not) and states each check
    xml = services.certificate_dcc(certificate=cert, user=manager)
    dcc.validate_dcc(xml, number=cert.number)
    got = dcc.read_dcc(xml).type_test_checks
    want = {}
    for t in cert.figures["type_tests"]["tests"]:
        for n, ch in enumerate(t["checks"], start=1):
            want[f"typeTest{t['position']}_{n}"] = (ch["value"], ch["U"], ch["verdict"])
    assert set(got) == set(want) and want
    for key, (value, u, verdict) in want.items():
        assert _bits(got[key][0]) == _bits(value)
        assert (got[key][1] is None) == (u is None)
        if u is not None:
            assert _bits(got[key][1]) == _bits(u)
        assert got[key][2] == verdict
