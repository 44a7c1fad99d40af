"""What certificates rest on cannot change unseen: the database refuses SQL changes of raw-file
and result rows, and a change made anyway (triggers dropped, file rewritten on disk) is
detected by recomputing the hashes when the run is shown, downloaded and certified.

The truth each time is the hash recorded when the row was written (``content_sha256`` from
``bench_run_analyse``, ``sha256`` from the upload's streamed hash)."""

from __future__ import annotations

import hashlib
import json

import pytest
from django.db import DatabaseError, connection, transaction
from django.urls import reverse

from dynerr_web.certification import services as cert_services
from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from dynerr_web.rawfiles import integrity as raw_integrity
from dynerr_web.testing.benchruns import dbguard, integrity
from dynerr_web.testing.benchruns.models import AnalysisResult
from tests.web import factories as F
from tests.web.certification.factories import make_done_run, make_tolerance

pytestmark = pytest.mark.django_db


@pytest.fixture
def tolerance():
    device, profile = F.make_device(), F.make_profile()
    return make_tolerance(device_model=device.device_model, profile=profile)


@pytest.fixture
def run(tolerance):
    # After the tolerance, so only the integrity condition can fail.
    return make_done_run(
        device=F.make_device(device_model=tolerance.device_model), profile=tolerance.profile
    )


def _drop_triggers():
    # Inside the test's transaction: SQLite and PostgreSQL roll the DDL back afterwards.
    with connection.cursor() as cur:
        for sql in dbguard.unguard_sql(connection.vendor):
            cur.execute(sql)


def _failures(model: str, pk) -> list[dict]:
    return [
        e.changes
        for e in AuditEntry.objects.filter(
            model=model, object_pk=str(pk), changes__event="integrity_failure"
        )
    ]


def test_an_intact_result_and_file_pass_their_hash_checks(run):
    # Truth: the digest bench_run_analyse recorded and the upload's streamed SHA-256.
    result = run.result
    assert integrity.result_content_sha256(result) == result.content_sha256
    raw = run.raw_files.get()
    assert raw_integrity.check_raw_file(raw).ok
    assert integrity.check_run(run) == []


@pytest.mark.parametrize(
    "sql",
    [
        "UPDATE benchruns_analysisresult SET sigma_deg = sigma_deg / 2",
        "DELETE FROM benchruns_analysisresult WHERE id > 0",
        "UPDATE benchruns_rawfile SET sha256 = 'ab'",
        "DELETE FROM benchruns_rawfile WHERE id > 0",
    ],
)
def test_the_database_refuses_sql_changes_of_results_and_raw_files(run, sql):
    sigma = run.result.sigma_deg
    with (
        pytest.raises(DatabaseError, match="append-only"),
        transaction.atomic(),
        connection.cursor() as cur,
    ):
        cur.execute(sql)
    assert AnalysisResult.objects.get(pk=run.result.pk).sigma_deg == sigma


def test_a_no_op_update_of_a_result_passes_the_trigger(run):
    with connection.cursor() as cur:
        cur.execute("UPDATE benchruns_analysisresult SET sigma_deg = sigma_deg")
    assert AnalysisResult.objects.get(pk=run.result.pk).sigma_deg == run.result.sigma_deg


def test_a_sigma_changed_by_sql_is_shown_as_tampered_refused_by_the_api_and_audited(run, client):
    _drop_triggers()
    with connection.cursor() as cur:
        cur.execute(
            "UPDATE benchruns_analysisresult SET sigma_deg = sigma_deg / 2 WHERE id = %s",
            [run.result.pk],
        )
    client.force_login(F.make_user(role=roles.QA_LEAD))
    page = client.get(reverse("benchruns:run_detail", args=[run.pk]))
    assert page.status_code == 200
    assert b'data-integrity="result_values_mismatch"' in page.content
    assert b"TAMPERED" in page.content
    api = client.get(f"/api/v1/bench-runs/{run.pk}/")
    assert api.status_code == 409
    assert api.json()["code"] == "result_values_mismatch"
    assert "sigma_deg" in api.json()["failures"][0]["actual"]
    curves = client.get(f"/api/v1/bench-runs/{run.pk}/curves/")
    assert curves.status_code == 409
    # Shown three times, recorded once (per result and wrong value).
    failures = _failures("benchruns.analysisresult", run.result.pk)
    assert len(failures) == 1 and failures[0]["code"] == "result_values_mismatch"


def test_a_summary_changed_by_sql_fails_the_content_hash(run, client):
    _drop_triggers()
    result = run.result
    summary = dict(result.summary, sigma_deg=result.summary["sigma_deg"] / 2)
    with connection.cursor() as cur:
        cur.execute(
            "UPDATE benchruns_analysisresult SET summary = %s, sigma_deg = %s WHERE id = %s",
            [json.dumps(summary), summary["sigma_deg"], result.pk],
        )
        cur.execute(
            "UPDATE benchruns_benchrun SET sigma_deg = %s WHERE id = %s",
            [summary["sigma_deg"], run.pk],
        )
    check = integrity.check_result(AnalysisResult.objects.get(pk=result.pk))
    assert not check.ok and check.code == "result_hash_mismatch"
    assert check.expected == result.content_sha256 and check.actual != check.expected
    client.force_login(F.make_user(role=roles.AUDITOR))
    api = client.get(f"/api/v1/bench-runs/{run.pk}/")
    assert api.status_code == 409 and api.json()["code"] == "result_hash_mismatch"


def test_certifying_a_run_whose_result_was_changed_is_refused_and_the_refusal_audited(
    run, tolerance
):
    _drop_triggers()
    with connection.cursor() as cur:
        cur.execute(
            "UPDATE benchruns_analysisresult SET sigma_deg = 0.001 WHERE id = %s", [run.result.pk]
        )
    with pytest.raises(cert_services.CertificationError) as err:
        cert_services.certificate_prepare(
            run=run, tolerance=tolerance, prepared_by=F.make_user(role=roles.QA_OPERATOR)
        )
    assert [c.code for c in err.value.conditions] == ["integrity"]
    assert _failures("benchruns.analysisresult", run.result.pk)


def _rewrite(raw, data: bytes) -> None:
    with open(raw.file.path, "wb") as fh:
        fh.write(data)


def test_a_raw_file_changed_on_disk_is_not_served_by_page_or_api_and_is_audited(run, client):
    raw = run.raw_files.get()
    with raw.file.open("rb") as fh:
        original = fh.read()
    forged = original.replace(b"1", b"2", 1)
    _rewrite(raw, forged)
    client.force_login(F.make_user(role=roles.AUDITOR))
    page = client.get(reverse("benchruns:raw_file_download", args=[raw.pk]))
    assert page.status_code == 409
    assert "X-Content-SHA256" not in page
    assert b'data-integrity="raw_file_hash_mismatch"' in page.content
    api = client.get(f"/api/v1/raw-files/{raw.pk}/download/")
    assert api.status_code == 409
    body = api.json()
    assert body["code"] == "raw_file_hash_mismatch"
    # Truth: sha256 of the bytes now on disk, computed here independently.
    assert body["failures"][0]["actual"] == hashlib.sha256(forged).hexdigest()
    assert body["failures"][0]["expected_sha256"] == raw.sha256
    assert not AuditEntry.objects.filter(
        model="benchruns.rawfile", object_pk=str(raw.pk), changes__event="download"
    ).exists()
    assert [f["code"] for f in _failures("benchruns.rawfile", raw.pk)] == ["raw_file_hash_mismatch"]
    shown = client.get(reverse("benchruns:run_detail", args=[run.pk]))
    assert b'data-integrity="raw_file_hash_mismatch"' in shown.content


def test_a_raw_file_changed_on_disk_blocks_certification(run, tolerance):
    raw = run.raw_files.get()
    _rewrite(raw, b"time_s,reference_deg,device_deg\n0,0,0\n")
    with pytest.raises(cert_services.CertificationError) as err:
        cert_services.certificate_prepare(
            run=run, tolerance=tolerance, prepared_by=F.make_user(role=roles.QA_OPERATOR)
        )
    assert [c.code for c in err.value.conditions] == ["integrity"]


def test_an_intact_download_streams_the_bytes_under_their_hash(run, client):
    raw = run.raw_files.get()
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    resp = client.get(f"/api/v1/raw-files/{raw.pk}/download/")
    assert resp.status_code == 200
    body = b"".join(resp.streaming_content)
    assert hashlib.sha256(body).hexdigest() == raw.sha256 == resp["X-Content-SHA256"]
    assert int(resp["Content-Length"]) == len(body) == raw.size
    assert "attachment" in resp["Content-Disposition"]


def test_a_file_changed_while_it_is_served_aborts_the_stream_and_is_audited(run, tmp_path):
    # The hash of what was actually sent differs from the recorded one: the stream raises.
    raw = run.raw_files.get()
    src = tmp_path / "changed.csv"
    src.write_bytes(b"not the stored bytes\n")
    stream = raw_integrity.VerifiedStream(raw, src.open("rb"), chunk=4)
    with pytest.raises(raw_integrity.IntegrityFailure) as err:
        b"".join(stream)
    assert err.value.code == "raw_file_hash_mismatch"
    assert err.value.check.actual == hashlib.sha256(b"not the stored bytes\n").hexdigest()
    assert _failures("benchruns.rawfile", raw.pk)


def test_signing_a_draft_whose_result_changed_after_it_was_prepared_is_refused(run, tolerance):
    draft = cert_services.certificate_prepare(
        run=run, tolerance=tolerance, prepared_by=F.make_user(role=roles.QA_OPERATOR)
    )
    _drop_triggers()
    with connection.cursor() as cur:
        cur.execute(
            "UPDATE benchruns_analysisresult SET sigma_ci_high_deg = 0.001 WHERE id = %s",
            [run.result.pk],
        )
    with pytest.raises(cert_services.CertificationError) as err:
        cert_services.certificate_sign(
            certificate=draft, signer=F.make_user(role=roles.QA_LEAD), password=F.PASSWORD
        )
    assert [c.code for c in err.value.conditions] == ["integrity"]
    draft.refresh_from_db()
    assert draft.state == draft.State.DRAFT and not draft.number
