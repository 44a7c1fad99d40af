"""Issue 22 item 1: every issued certificate has a Digital Calibration Certificate (PTB DCC
3.3.0) built from its frozen record, valid against the vendored official schemas, embedded in
the signed PDF, served with the PDF's role rules, and read back bit for bit."""

from __future__ import annotations

import hashlib
import io
import struct
from pathlib import Path

import pytest
from django.core.exceptions import ValidationError
from django.test import Client
from django.urls import reverse
from pypdf import PdfReader

from analysis.uncertainty import ReferenceData
from dynerr_web.certification import dcc, services, signing
from dynerr_web.certification.models import Certificate, CertificateCounter, DecisionRule
from dynerr_web.core.dcc import schema as dcc_schema_mod
from dynerr_web.core.models import AuditEntry
from dynerr_web.core.roles import ALL_ROLES
from tests.web import factories as F

from .factories import make_done_run, make_draft, make_issued, make_tolerance
from .test_budget import _budget, _certificate
from .test_customer import _customer_run

pytestmark = pytest.mark.django_db


def _bits(x: float) -> bytes:
    return struct.pack("<d", x)


def _embedded(cert: Certificate) -> bytes:
    with cert.pdf.open("rb") as fh:
        pdf = fh.read()
    return signing.attachments_of(pdf)[services.dcc_filename(cert.number)]


def _stated(cert: Certificate) -> dict:
    """σ, U, k, the interval, the band σ and the verdict as the certificate stores them."""
    f = cert.figures
    unc = f.get("uncertainty") or {}
    if unc.get("basis") == "budget":
        b = unc["budget"]
        u, k, interval = b["U_deg"], b["k"], tuple(b["interval_deg"])
    else:
        u, k, interval = unc["U_deg"], None, tuple(f["result"]["sigma_ci95_deg"])
    band = f["result"].get("band")
    return {
        "sigma": f["result"]["sigma_deg"],
        "U": u,
        "k": k,
        "interval": interval,
        "band_sigma": band["sigma_deg"] if band else None,
        "verdict": cert.verdict,
        "criteria": {c["name"]: c["verdict"] for c in cert.decision["criteria"]},
    }


def _assert_round_trip(cert: Certificate, data: bytes) -> None:
    got = dcc.read_dcc(data)
    want = _stated(cert)
    assert got.number == cert.number
    for name, value in (("sigma", got.sigma_deg), ("U", got.U_deg)):
        assert _bits(value) == _bits(want[name]), name
    if want["k"] is None:
        assert got.k is None
    else:
        assert got.k is not None and _bits(got.k) == _bits(want["k"])
    assert [_bits(x) for x in got.interval_deg] == [_bits(x) for x in want["interval"]]
    if want["band_sigma"] is None:
        assert got.band_sigma_deg is None
    else:
        assert got.band_sigma_deg is not None
        assert _bits(got.band_sigma_deg) == _bits(want["band_sigma"])
    assert got.verdict == want["verdict"]
    assert got.criteria_verdicts == want["criteria"]


def test_an_issued_certificate_embeds_a_valid_dcc_that_reads_back_bit_for_bit():
    cert = make_issued(sigma_limit_deg=1.0, decision_rule=DecisionRule.GUARDED)
    data = _embedded(cert)
    assert dcc.schema_errors(data) == []
    # built from the frozen record alone: the same bytes again, long after signing
    assert dcc.dcc_xml(Certificate.objects.get(pk=cert.pk)) == data
    assert cert.figures["uncertainty"]["basis"] == "chi-square"
    _assert_round_trip(cert, data)
    text = data.decode()
    assert 'schemaVersion="3.3.0"' in text
    assert f"<dcc:uniqueIdentifier>{cert.number}</dcc:uniqueIdentifier>" in text
    assert "<dcc:norm>ILAC-G8:09/2019</dcc:norm>" in text
    assert '<dcc:content lang="ru">' in text and '<dcc:content lang="en">' in text
    # the chi-square interval has no coverage factor: D-SI's NaN, read back as None
    assert "<si:coverageFactor>NaN</si:coverageFactor>" in text
    assert text.count('refId="decisionRule"') >= 2  # the σ result and the overall verdict


def test_a_budget_certificate_states_u_k_and_its_coverage_interval():
    ref = ReferenceData(ref_uncertainty_deg=0.01, ref_k=2, scale_error=0.002, timing_s=0.005)
    _a, summary, _b = _budget(ref)
    cert = _certificate(summary, limit=1.0, rule=DecisionRule.NON_BINARY)
    assert cert.figures["uncertainty"]["basis"] == "budget"
    data = _embedded(cert)
    assert dcc.schema_errors(data) == []
    _assert_round_trip(cert, data)
    got = dcc.read_dcc(data)
    assert got.coverage_probability == cert.figures["uncertainty"]["budget"]["coverage"]


def test_a_band_limit_gives_a_band_result_with_its_own_conformity():
    device, profile = F.make_device(), F.make_profile()
    tol = make_tolerance(
        device_model=device.device_model,
        profile=profile,
        band_lo_hz=0.033,
        band_hi_hz=5.0,
        band_sigma_limit_deg=5.0,
        sigma_limit_deg=5.0,
    )
    run = make_done_run(device=device, profile=profile, band=(0.033, 5.0))
    cert = make_issued(run=run, tolerance=tol)
    assert cert.figures["result"]["band"] is not None
    assert "band_sigma" in {c["name"] for c in cert.decision["criteria"]}
    data = _embedded(cert)
    assert dcc.schema_errors(data) == []
    _assert_round_trip(cert, data)
    assert dcc.read_dcc(data).criteria_verdicts["band_sigma"] == "pass"


def test_the_customer_and_the_order_reference_are_named(lead):
    _c, run, tol = _customer_run(lead)
    cert = make_issued(draft=make_draft(run=run, tolerance=tol))
    data = _embedded(cert)
    assert dcc.schema_errors(data) == []
    text = data.decode()
    customer = text[text.index("<dcc:customer>") : text.index("</dcc:customer>")]
    assert "Nordic Navigation AS" in customer and "Strandveien 1, 0150 Oslo" in customer
    assert "<dcc:eMail>kari@nordic.example</dcc:eMail>" in customer
    assert "<dcc:value>PO-2026-4711</dcc:value>" in text
    # without a customer, the laboratory itself is named (the schema requires a customer)
    lab = _embedded(make_issued())
    assert b"<dcc:customer>" in lab and cert.figures["lab"]["name"].encode() in lab


def test_a_dcc_the_schema_refuses_stops_the_issue_with_the_schemas_message(monkeypatch):
    draft = make_draft()
    lead = F.make_user(role="qa_lead")
    real = dcc.dcc_xml
    counters = list(CertificateCounter.objects.values_list("year", "last"))

    def broken(cert):
        return real(cert).replace(
            b"<dcc:performanceLocation>laboratory<", b"<dcc:performanceLocation>moon<"
        )

    monkeypatch.setattr(dcc, "dcc_xml", broken)
    with pytest.raises(ValidationError) as err:
        services.certificate_sign(certificate=draft, signer=lead, password=F.PASSWORD)
    assert err.value.code == dcc.DCC_INVALID
    message = err.value.messages[0]
    assert "does not validate against the DCC schema" in message
    assert "moon" in message and "dcc:performanceLocation" in message
    draft.refresh_from_db()
    assert draft.state == Certificate.State.DRAFT and draft.number is None and not draft.pdf
    # nothing consumed: the number is not used up
    assert list(CertificateCounter.objects.values_list("year", "last")) == counters
    refusal = AuditEntry.objects.filter(
        object_pk=str(draft.pk), changes__event="signature refused"
    ).get()
    assert "does not validate" in refusal.reason


def test_schema_errors_name_the_element_and_a_document_that_is_not_xml():
    cert = make_issued()
    good = _embedded(cert)
    bad = good.replace(b"<dcc:conformity>pass<", b"<dcc:conformity>maybe<", 1)
    assert bad != good
    errors = dcc.schema_errors(bad)
    assert errors and "maybe" in errors[0] and "dcc:conformity" in errors[0]
    assert dcc.schema_errors(b"<dcc:digitalCalibrationCertificate")[0].startswith("invalid XML")
    with pytest.raises(ValidationError) as err:
        dcc.validate_dcc(bad, number=cert.number)
    assert err.value.code == dcc.DCC_INVALID and cert.number in err.value.messages[0]
    with pytest.raises(ValidationError) as err:
        dcc.read_dcc(b"<not-a-dcc/>")
    assert err.value.code == dcc.DCC_UNREADABLE


def test_the_schema_is_read_from_the_vendored_files_only():
    schema = dcc.dcc_schema()
    assert schema.version == "3.3.0"
    base = Path(dcc_schema_mod.SCHEMA_DIR)
    ours = ("https://ptb.de/dcc", "https://ptb.de/si", "http://qudt.org/vocab/")
    urls = {
        ns: [s.url for s in schema.maps.namespaces[ns]]
        for ns in (*ours, "http://www.w3.org/2000/09/xmldsig#")
    }
    local = {
        ns: [Path(u.removeprefix("file://").removeprefix("file:")).relative_to(base).as_posix()
             for u in found]
        for ns, found in urls.items()
    }  # fmt: skip
    assert local == {
        "https://ptb.de/dcc": ["dcc.xsd"],
        "https://ptb.de/si": ["si/SI_Format.xsd"],
        "http://qudt.org/vocab/": ["si/qudt/quantitykind.xsd"],
        "http://www.w3.org/2000/09/xmldsig#": ["d-sig/xmldsig-core-schema.xsd"],
    }
    # the official files, byte for byte (the SHA-256 PTB's releases have)
    assert hashlib.sha256((base / "dcc.xsd").read_bytes()).hexdigest() == (
        "b8872150500d2d8bdd66817d27e7ee16b4df7037e803cf316483b98174a7f73f"
    )
    assert hashlib.sha256((base / "si" / "SI_Format.xsd").read_bytes()).hexdigest() == (
        "a6483bc3f22b7a5193912d4699ec2462de4ca3f069762300e4f749e54653a2e8"
    )


def test_the_signature_covers_the_embedded_dcc_and_the_pdf_text_is_unchanged():
    cert = make_issued()
    with cert.pdf.open("rb") as fh:
        pdf = fh.read()
    check = signing.verify_pdf(pdf)
    assert check.ok, check
    reader = PdfReader(io.BytesIO(pdf))
    assert list(reader.attachments) == [services.dcc_filename(cert.number)]
    # the embedded file is an associated file of the document (PDF/A-3 style)
    af = reader.trailer["/Root"]["/AF"]
    assert af[0].get_object()["/AFRelationship"] == "/Alternative"
    text = "\n".join(p.extract_text() for p in reader.pages)
    assert "DCC" not in text and cert.number in text


def _get(user, url):
    client = Client()
    if user is not None:
        client.force_login(user)
    return client.get(url)


def test_the_download_has_the_pdfs_role_rules_type_and_name():
    cert = make_issued()
    url = reverse("certificates:dcc", args=[cert.pk])
    for role in ALL_ROLES:
        resp = _get(F.make_user(role=role), url)
        assert resp.status_code == 200, role
        assert resp["Content-Type"] == "application/xml"
        assert resp["Content-Disposition"] == f'attachment; filename="{cert.number}.dcc.xml"'
        assert resp.content == _embedded(cert)
        assert resp["X-Content-SHA256"] == hashlib.sha256(resp.content).hexdigest()
    assert _get(F.make_user(role=None), url).status_code == 403
    anon = _get(None, url)
    assert anon.status_code == 302 and reverse("login") in anon["Location"]
    downloads = AuditEntry.objects.filter(object_pk=str(cert.pk), changes__event="download")
    assert downloads.filter(changes__what="dcc", changes__embedded=True).count() == len(ALL_ROLES)
    # a draft has none; the detail page links it next to the PDF
    draft = make_draft()
    lead = F.make_user(role="qa_lead")
    assert _get(lead, reverse("certificates:dcc", args=[draft.pk])).status_code == 404
    page = _get(lead, reverse("certificates:certificate_detail", args=[cert.pk])).content.decode()
    assert f'href="{url}" data-action="download-dcc"' in page
    page = _get(lead, reverse("certificates:certificate_detail", args=[draft.pk])).content.decode()
    assert 'data-action="download-dcc"' not in page


def test_a_revoked_certificates_dcc_is_named_so(lead):
    cert = make_issued()
    services.certificate_revoke(
        certificate=cert, actor=lead, password=F.PASSWORD, reason="typo in the serial"
    )
    resp = _get(lead, reverse("certificates:dcc", args=[cert.pk]))
    assert resp.status_code == 200
    assert resp["Content-Disposition"] == f'attachment; filename="{cert.number}-REVOKED.dcc.xml"'
    assert resp["X-Certificate-State"] == "revoked"


def test_a_certificate_without_an_embedded_dcc_gets_one_built_from_its_record(monkeypatch):
    cert = make_issued()
    monkeypatch.setattr(signing, "attachments_of", lambda data: {})
    data = services.certificate_dcc(certificate=cert, user=F.make_user(role="auditor"))
    assert data == dcc.dcc_xml(cert) and dcc.schema_errors(data) == []


def test_a_changed_stored_pdf_serves_no_dcc():
    cert = make_issued()
    with cert.pdf.open("rb") as fh:
        pdf = fh.read()
    Path(cert.pdf.path).write_bytes(pdf + b"%")
    resp = _get(F.make_user(role="qa_lead"), reverse("certificates:dcc", args=[cert.pk]))
    assert resp.status_code != 200
    assert b"<dcc:digitalCalibrationCertificate" not in resp.content


def test_the_verification_page_links_the_dcc_for_a_reader_and_explains_it_to_a_visitor():
    cert = make_issued()
    page = reverse("certificates:verify", args=[cert.number])
    url = reverse("certificates:dcc", args=[cert.pk])
    html = _get(F.make_user(role="manager"), page).content.decode()
    assert f'href="{url}" data-action="download-dcc"' in html
    public = _get(None, page)
    assert public.status_code == 200
    html = public.content.decode()
    assert 'data-action="download-dcc"' not in html
    assert "embedded file, covered by its signature" in html
