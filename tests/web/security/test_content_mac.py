"""Results and raw files carry an HMAC of their content hash (issue 19 item 2).

The table owner — who can drop the append-only triggers — rewrites a result's σ (its column
and its ``summary``) and recomputes the plain ``content_sha256``, and replaces a raw file's
bytes and recorded ``sha256``/``size``. Without the key the MACs no longer match: the run
page says so, the API answers 409 with the code, the download is refused, certification is
refused, and an ``integrity_failure`` event is in the trail. Runs on SQLite and PostgreSQL
(the triggers are dropped inside the test's transaction on either).

The truth is the key: each MAC is recomputed here with ``hmac`` from ``AUDIT_HMAC_KEY`` as
:mod:`dynerr_web.core.contentmac` documents it, not with the module's function.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import hashlib
import hmac
import io
import json
import os
import secrets

import pytest
from django.conf import settings
from django.core.files.uploadedfile import SimpleUploadedFile
from django.core.management import call_command
from django.db import DatabaseError, connection, transaction
from django.urls import reverse

from dynerr_web.certification import dbguard as cert_dbguard
from dynerr_web.certification import services as cert_services
from dynerr_web.certification.models import REVOKE_COLUMNS, Certificate
from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from dynerr_web.testing.benchruns import dbguard
from dynerr_web.testing.benchruns.integrity import check_result, result_content_sha256
from dynerr_web.testing.benchruns.models import AnalysisResult
from tests.web import factories as F
from tests.web.certification.factories import make_done_run, make_issued, make_key, make_tolerance


def _documented_mac(kind: str, *parts: str) -> str:
    k = hmac.new(settings.AUDIT_HMAC_KEY.encode(), b"dynerr-content-mac-key/1", hashlib.sha256)
    text = "dynerr-content-mac/1:" + ":".join([kind, *parts])
    return hmac.new(k.digest(), text.encode(), hashlib.sha256).hexdigest()


def _sql(sql, params=()):
    with connection.cursor() as cur:
        cur.execute(sql, params)


def _unguard():
    for sql in dbguard.unguard_sql(connection.vendor):
        _sql(sql)


@pytest.fixture
def certifiable(db):
    device, profile = F.make_device(), F.make_profile()
    tolerance = make_tolerance(device_model=device.device_model, profile=profile)
    run = make_done_run(
        device=F.make_device(device_model=tolerance.device_model), profile=tolerance.profile
    )
    return run, tolerance


def _integrity_events(model: str, pk) -> list[AuditEntry]:
    return list(
        AuditEntry.objects.filter(
            model=model, object_pk=str(pk), changes__event="integrity_failure"
        )
    )


def test_stored_rows_carry_the_documented_mac(certifiable):
    run, _tolerance = certifiable
    result = AnalysisResult.objects.get(run=run)
    assert result.content_mac == _documented_mac(
        "benchruns.analysisresult", f"run={run.pk}", result.content_sha256
    )
    raw = run.raw_files.get()
    assert raw.content_mac == _documented_mac("benchruns.rawfile", raw.sha256, f"size={raw.size}")
    assert check_result(result, run=run).ok


def _rewrite_result_with_plain_hash(result: AnalysisResult, sigma: float) -> str:
    summary = dict(result.summary, sigma_deg=sigma)
    forged = AnalysisResult(
        analysis_version=result.analysis_version,
        params=result.params,
        summary=summary,
        curves=result.curves,
        motion_check=result.motion_check,
    )
    digest = result_content_sha256(forged)
    _unguard()
    _sql(
        "UPDATE benchruns_analysisresult SET sigma_deg = %s, summary = %s, content_sha256 = %s "
        "WHERE id = %s",
        [sigma, json.dumps(summary), digest, result.pk],
    )
    _sql("UPDATE benchruns_benchrun SET sigma_deg = %s WHERE id = %s", [sigma, result.run_id])
    return digest


def test_a_result_rewritten_with_a_recomputed_hash_is_shown_refused_and_audited(
    certifiable, client
):
    run, tolerance = certifiable
    result = AnalysisResult.objects.get(run=run)
    digest = _rewrite_result_with_plain_hash(result, 0.05)
    forged = AnalysisResult.objects.get(pk=result.pk)
    # The plain hash and the columns agree: only the key can tell.
    assert forged.sigma_deg == 0.05 and result_content_sha256(forged) == digest
    check = check_result(forged, audit=False)
    assert not check.ok and check.code == "result_mac_mismatch"

    client.force_login(F.make_user(role=roles.QA_LEAD))
    page = client.get(reverse("benchruns:run_detail", args=[run.pk]))
    assert page.status_code == 200
    assert b'data-integrity="result_mac_mismatch"' in page.content
    api = client.get(f"/api/v1/bench-runs/{run.pk}/")
    assert api.status_code == 409 and api.json()["code"] == "result_mac_mismatch"
    with pytest.raises(cert_services.CertificationError) as err:
        cert_services.certificate_prepare(
            run=run, tolerance=tolerance, prepared_by=F.make_user(role=roles.QA_OPERATOR)
        )
    assert [c.code for c in err.value.conditions] == ["integrity"]
    assert not run.certificates.exists()
    events = _integrity_events("benchruns.analysisresult", result.pk)
    assert [e.changes["code"] for e in events] == ["result_mac_mismatch"]


def test_a_raw_file_and_its_hash_rewritten_together_are_refused_on_download(certifiable, client):
    run, tolerance = certifiable
    raw = run.raw_files.get()
    forged = raw.file.open("rb").read().replace(b",", b", ", 1)
    raw.file.close()
    with open(raw.file.path, "wb") as fh:
        fh.write(forged)
    _unguard()
    _sql(
        "UPDATE benchruns_rawfile SET sha256 = %s, size = %s WHERE id = %s",
        [hashlib.sha256(forged).hexdigest(), len(forged), raw.pk],
    )
    client.force_login(F.make_user(role=roles.AUDITOR))
    api = client.get(f"/api/v1/raw-files/{raw.pk}/download/")
    assert api.status_code == 409 and api.json()["code"] == "raw_file_mac_mismatch"
    assert "X-Content-SHA256" not in api
    web = client.get(reverse("benchruns:raw_file_download", args=[raw.pk]))
    assert web.status_code == 409
    assert b'data-integrity="raw_file_mac_mismatch"' in web.content
    client.force_login(F.make_user(role=roles.QA_LEAD))
    page = client.get(reverse("benchruns:run_detail", args=[run.pk]))
    assert b'data-integrity="raw_file_mac_mismatch"' in page.content
    with pytest.raises(cert_services.CertificationError) as err:
        cert_services.certificate_prepare(
            run=run, tolerance=tolerance, prepared_by=F.make_user(role=roles.QA_OPERATOR)
        )
    assert [c.code for c in err.value.conditions] == ["integrity"]
    events = _integrity_events("benchruns.rawfile", raw.pk)
    assert {e.changes["code"] for e in events} == {"raw_file_mac_mismatch"}


# ---- a certificate's standing (issued / revoked, when, by whom, why) under the key ---------
#
# ``content_mac`` covers the number and the hashes, not the standing: the table owner could
# turn a revoked certificate back into "issued" and the public page would say "valid".
# ``state_mac`` = HMAC(K, "dynerr-content-mac/1:certificates.certificate.state:number=…:
# state=…:revoked_at=<UTC ISO 8601>:revoked_by=<user id>:reason=<reason>"), recomputed here
# from the key as documented in ``Certificate.state_mac_parts``.


STATE_CODE = "certificate_state_mac_mismatch"


@pytest.fixture(scope="module")
def _lab_key(tmp_path_factory):
    return make_key(tmp_path_factory.mktemp("signing"))


@pytest.fixture
def signing(settings, _lab_key):
    """The certificate tests sign PDFs: a demo key (as tests/web/certification do)."""
    from django.core.cache import cache

    settings.CERT_SIGNING_P12 = str(_lab_key)
    settings.CERT_SIGNING_P12_PASSWORD = "demo"
    settings.SITE_URL = "https://lab.example"
    cache.clear()  # the verification page's throttle counts per test


def _documented_state_mac(c: Certificate) -> str:
    at = "" if c.revoked_at is None else c.revoked_at.astimezone(dt.UTC).isoformat()
    by = "" if c.revoked_by_id is None else str(c.revoked_by_id)
    return _documented_mac(
        "certificates.certificate.state",
        f"number={c.number}",
        f"state={c.state}",
        f"revoked_at={at}",
        f"revoked_by={by}",
        f"reason={c.revoke_reason}",
    )


@contextlib.contextmanager
def _owner_without_triggers():
    """The table owner's power: the certificate triggers off (PostgreSQL: replica mode for
    this transaction; SQLite: the triggers dropped), put back afterwards."""
    if connection.vendor == "postgresql":
        _sql("SET LOCAL session_replication_role = replica")
        try:
            yield
        finally:
            _sql("SET LOCAL session_replication_role = DEFAULT")
    else:
        for sql in cert_dbguard.unguard_sql(connection.vendor):
            _sql(sql)
        try:
            yield
        finally:
            cert_dbguard.install_guard(
                connection, certificate_model=Certificate, revoke_columns=REVOKE_COLUMNS
            )


def _revoke(cert: Certificate, lead, reason: str = "wrong serial number") -> Certificate:
    revoked, _ = cert_services.certificate_revoke(
        certificate=cert, actor=lead, password=F.PASSWORD, reason=reason
    )
    return Certificate.objects.get(pk=revoked.pk)


UNREVOKE = (
    "UPDATE certificates_certificate SET state = 'issued', revoked_at = NULL, "
    "revoked_by_id = NULL, revoke_reason = '' WHERE id = %s"
)
REWRITE_REASON = "UPDATE certificates_certificate SET revoke_reason = 'routine' WHERE id = %s"
SET_STATE_MAC = "UPDATE certificates_certificate SET state_mac = %s WHERE id = %s"
SET_CONTENT_MAC = "UPDATE certificates_certificate SET content_mac = %s WHERE id = %s"


def _verify_page(client, cert: Certificate) -> str:
    page = client.get(reverse("certificates:verify", args=[cert.number]))
    assert page.status_code == 200
    return page.content.decode()


def test_issue_and_revocation_write_the_documented_state_mac(signing, db, client):
    lead = F.make_user(role=roles.QA_LEAD)
    cert = Certificate.objects.get(pk=make_issued(lead=lead).pk)
    assert cert.state == "issued" and cert.state_mac == _documented_state_mac(cert)
    assert cert_services.certificate_integrity(cert).ok
    revoked = _revoke(cert, lead)
    # The standing changed and its MAC with it; the record's MAC did not.
    assert revoked.state == "revoked" and revoked.revoked_by_id == lead.pk
    assert revoked.state_mac == _documented_state_mac(revoked) != cert.state_mac
    assert revoked.content_mac == cert.content_mac
    assert cert_services.certificate_integrity(revoked).ok
    page = _verify_page(client, revoked)
    assert 'data-verify="revoked"' in page
    assert 'data-verify="tampered"' not in page and 'data-verify="valid"' not in page
    client.force_login(lead)
    detail = client.get(reverse("certificates:certificate_detail", args=[cert.pk]))
    assert b'data-integrity="ok"' in detail.content
    pdf = client.get(reverse("certificates:pdf", args=[cert.pk]))
    assert pdf.status_code == 200 and pdf["X-Certificate-State"] == "revoked"


def test_the_guard_refuses_an_unrevocation_while_the_triggers_are_on(signing, db):
    lead = F.make_user(role=roles.QA_LEAD)
    cert = _revoke(make_issued(lead=lead), lead)
    with pytest.raises(DatabaseError), transaction.atomic():
        _sql(UNREVOKE, [cert.pk])
    with pytest.raises(DatabaseError), transaction.atomic():
        _sql(
            "UPDATE certificates_certificate SET state_mac = %s WHERE id = %s", ["0" * 64, cert.pk]
        )
    assert Certificate.objects.get(pk=cert.pk).state == "revoked"


def test_a_revoked_certificate_turned_back_into_issued_is_never_shown_valid(signing, db, client):
    lead = F.make_user(role=roles.QA_LEAD)
    cert = _revoke(make_issued(lead=lead), lead)
    with _owner_without_triggers():
        _sql(UNREVOKE, [cert.pk])
    forged = Certificate.objects.get(pk=cert.pk)
    assert forged.state == "issued" and forged.revoked_at is None
    # Every plain hash and the record's MAC still hold: only the standing's MAC tells.
    assert forged.content_mac == _documented_mac(
        "certificates.certificate",
        f"number={forged.number}",
        forged.record_sha256,
        forged.pdf_sha256,
        forged.signature_hash,
    )
    assert forged.state_mac != _documented_state_mac(forged)
    integrity = cert_services.certificate_integrity(forged, audit=False)
    assert integrity.pdf_matches and integrity.record_matches and integrity.signature_matches
    assert integrity.mac_matches and not integrity.state_matches and not integrity.ok

    # The public page: never green, a red "do not rely on it" with the code.
    page = _verify_page(client, forged)
    assert 'data-verify="valid"' not in page and 'class="alert ok"' not in page
    assert 'data-verify="tampered"' in page and f'data-integrity-code="{STATE_CODE}"' in page
    assert "DO NOT RELY ON THIS CERTIFICATE" in page
    ru = client.get(
        reverse("certificates:verify", args=[forged.number]), HTTP_ACCEPT_LANGUAGE="ru"
    ).content.decode()
    assert "НЕ ПОЛАГАЙТЕСЬ НА ЭТОТ СЕРТИФИКАТ" in ru and "недостоверен" in ru
    # The genuine PDF uploaded there is not called genuine either.
    with forged.pdf.open("rb") as fh:
        data = fh.read()
    check = client.post(
        reverse("certificates:verify", args=[forged.number]),
        {"pdf": SimpleUploadedFile("c.pdf", data, content_type="application/pdf")},
    ).content.decode()
    assert 'data-check="tampered"' in check and 'data-check="genuine"' not in check

    client.force_login(F.make_user(role=roles.QA_LEAD))
    detail = client.get(reverse("certificates:certificate_detail", args=[cert.pk]))
    assert b'data-integrity="bad"' in detail.content
    assert f'data-integrity-code="{STATE_CODE}"'.encode() in detail.content
    web = client.get(reverse("certificates:pdf", args=[cert.pk]))
    assert web.status_code == 409 and f'data-integrity="{STATE_CODE}"'.encode() in web.content
    assert b"its standing (issued or revoked, when, by whom and why)" in web.content
    api = client.get(f"/api/v1/certificates/{cert.number}/pdf/")
    assert api.status_code == 409 and api.json()["code"] == STATE_CODE
    assert "X-Content-SHA256" not in api
    # The API's record of it is refused too (409, the stored record under "record"), and the
    # list marks the row: a client never reads the forged "issued" as genuine.
    one = client.get(f"/api/v1/certificates/{cert.number}/")
    body = one.json()
    assert one.status_code == 409 and body["code"] == STATE_CODE
    assert body["record"]["state"] == "issued" and body["record"]["integrity"]["ok"] is False
    assert cert.number in body["detail"] and f"record {cert.pk}" not in body["detail"]
    rows = {r["number"]: r for r in client.get("/api/v1/certificates/").json()["results"]}
    assert rows[cert.number]["integrity"] == {
        "ok": False,
        "code": STATE_CODE,
        "detail": body["detail"],
    }
    other = make_issued(lead=lead)
    assert client.get(f"/api/v1/certificates/{other.number}/").status_code == 200
    assert rows.get(other.number) is None or rows[other.number]["integrity"]["ok"]
    events = _integrity_events("certificates.certificate", cert.pk)
    assert {e.changes["code"] for e in events} == {STATE_CODE}
    assert not AuditEntry.objects.filter(
        model="certificates.certificate", object_pk=str(cert.pk), changes__event="download"
    ).exists()


@pytest.mark.parametrize(
    ("what", "sql"),
    [
        ("reason", REWRITE_REASON),
        (
            "revoked_by",
            "UPDATE certificates_certificate SET revoked_by_id = prepared_by_id WHERE id = %s",
        ),
        (
            "revoked_at",
            "UPDATE certificates_certificate SET revoked_at = signed_at WHERE id = %s",
        ),
    ],
)
def test_a_rewritten_revocation_is_detected(signing, db, client, what, sql):
    lead = F.make_user(role=roles.QA_LEAD)
    cert = _revoke(make_issued(lead=lead), lead)
    with _owner_without_triggers():
        _sql(sql, [cert.pk])
    forged = Certificate.objects.get(pk=cert.pk)
    assert forged.state == "revoked"
    assert forged.state_mac != _documented_state_mac(forged), what
    assert not cert_services.certificate_integrity(forged).state_matches
    page = _verify_page(client, forged)
    assert 'data-verify="tampered"' in page and 'data-verify="revoked"' not in page
    assert [e.changes["code"] for e in _integrity_events("certificates.certificate", cert.pk)] == [
        STATE_CODE
    ]


def test_a_revocation_written_without_the_key_is_flagged_too(signing, db, client):
    """The owner "revokes" by SQL: the certificate is not valid any more, but the page must not
    present a revocation that the lab never signed as one either."""
    cert = make_issued()
    with _owner_without_triggers():
        _sql(
            "UPDATE certificates_certificate SET state = 'revoked', revoked_at = signed_at, "
            "revoke_reason = 'x' WHERE id = %s",
            [cert.pk],
        )
    page = _verify_page(client, Certificate.objects.get(pk=cert.pk))
    assert 'data-verify="tampered"' in page and 'data-verify="valid"' not in page


# ---- PostgreSQL: the runtime role ----------------------------------------------------------


@pytest.fixture
def runtime_role(db):
    if connection.vendor != "postgresql":
        msg = f"DATABASE_URL is not PostgreSQL (engine {connection.vendor})"
        if os.environ.get("DYNERR_REQUIRE_SERVICES") == "1":
            pytest.fail(f"DYNERR_REQUIRE_SERVICES=1 but {msg}")
        pytest.skip(msg)
    name = f"dynerr_rt_{secrets.token_hex(4)}"
    call_command("db_runtime_role", "--role", name, stdout=io.StringIO())
    return name


@contextlib.contextmanager
def _as_role(role: str):
    with transaction.atomic(), connection.cursor() as cur:
        cur.execute(f'SET ROLE "{role}"')
        yield cur
        cur.execute("RESET ROLE")


def test_the_runtime_role_cannot_change_a_standing_but_can_revoke(signing, runtime_role, client):
    lead = F.make_user(role=roles.QA_LEAD)
    revoked = _revoke(make_issued(lead=lead), lead)
    issued = make_issued(lead=lead)
    attempts = [
        (UNREVOKE, [revoked.pk]),
        (
            "UPDATE certificates_certificate SET revoke_reason = 'routine' WHERE id = %s",
            [revoked.pk],
        ),
        ("UPDATE certificates_certificate SET state_mac = %s WHERE id = %s", ["0" * 64, issued.pk]),
        ("SET LOCAL session_replication_role = replica", []),
        ("ALTER TABLE certificates_certificate DISABLE TRIGGER ALL", []),
    ]
    for sql, params in attempts:
        with pytest.raises(DatabaseError), _as_role(runtime_role) as cur:
            cur.execute(sql, params)
    assert Certificate.objects.get(pk=revoked.pk).state == "revoked"
    assert Certificate.objects.get(pk=revoked.pk).state_mac == _documented_state_mac(revoked)
    # The legitimate revocation, as production runs it (the runtime role), is let through.
    with _as_role(runtime_role) as cur:
        cur.execute("SELECT current_user")
        assert cur.fetchone()[0] == runtime_role
        now_revoked = _revoke(issued, lead, reason="superseded")
    assert now_revoked.state_mac == _documented_state_mac(now_revoked)
    assert 'data-verify="revoked"' in _verify_page(client, now_revoked)
