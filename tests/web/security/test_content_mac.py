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

import hashlib
import hmac
import importlib
import json

import pytest
from django.apps import apps as live_apps
from django.conf import settings
from django.db import DatabaseError, connection, transaction
from django.urls import reverse

from dynerr_web.benchruns import dbguard
from dynerr_web.benchruns.integrity import check_result, result_content_sha256
from dynerr_web.benchruns.models import AnalysisResult
from dynerr_web.certificates import services as cert_services
from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from dynerr_web.rawfiles.models import RawFile
from tests.web import factories as F
from tests.web.certificates.factories import make_done_run, make_tolerance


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


def test_the_migration_fills_the_macs_of_stored_rows_and_says_so(db):
    good, bad = make_done_run(), make_done_run()
    _unguard()
    _sql("UPDATE benchruns_analysisresult SET content_mac = ''")
    _sql("UPDATE benchruns_rawfile SET content_mac = ''")
    # One result whose content no longer matches its hash: it must not get a MAC.
    _sql("UPDATE benchruns_analysisresult SET params = '{}' WHERE run_id = %s", [bad.pk])
    before = AuditEntry.objects.count()
    migration = importlib.import_module("dynerr_web.benchruns.migrations.0008_content_macs")

    class _Editor:
        pass

    editor = _Editor()
    editor.connection = connection
    migration.fill(live_apps, editor)

    r = AnalysisResult.objects.get(run=good)
    assert r.content_mac == _documented_mac(
        "benchruns.analysisresult", f"run={good.pk}", r.content_sha256
    )
    assert check_result(r, run=good).ok
    assert AnalysisResult.objects.get(run=bad).content_mac == ""
    for raw in RawFile.objects.all():
        assert raw.content_mac == _documented_mac(
            "benchruns.rawfile", raw.sha256, f"size={raw.size}"
        )
    new = list(AuditEntry.objects.filter(seq__gt=0).order_by("seq"))[before:]
    filled = [e for e in new if e.changes.get("event") == "content_mac_filled"]
    assert len(filled) == 1
    c = filled[0].changes
    assert c["results_filled"] == AnalysisResult.objects.count() - 1
    assert c["results_left_without_mac"] == [AnalysisResult.objects.get(run=bad).pk]
    assert c["raw_files_filled"] == RawFile.objects.count()
    # The append-only triggers are back.
    with pytest.raises(DatabaseError, match="append-only"), transaction.atomic():
        _sql("UPDATE benchruns_analysisresult SET sigma_deg = 1 WHERE run_id = %s", [good.pk])
