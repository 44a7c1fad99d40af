"""The bench-run API as a bench controller uses it: token, multipart upload, poll for the result."""

from __future__ import annotations

import hashlib
import tempfile
from pathlib import Path

import pytest
from django.core.management import call_command

from analysis import simulate
from dynerr_web.core.models import AuditEntry
from dynerr_web.lab.seastates.services import analysis_program
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.testing.benchruns.models import BenchRun
from tests.web import factories as F
from tests.web.conftest import media_files

pytestmark = pytest.mark.django_db

RESULT_KEYS = {
    "sigma_deg",
    "mean_deg",
    "rms_deg",
    "sigma_time_deg",
    "sigma_ci95_deg",
    "dof",
    "bands",
    "findings",
}


def test_a_run_pushed_with_a_token_is_analysed_to_the_analytic_sigma(
    world, clients, django_capture_on_commit_callbacks
):
    program, sim = world["program"], world["sim"]
    api = clients["qa_operator"]
    with django_capture_on_commit_callbacks(execute=True):
        resp = api.post(
            "/api/v1/bench-runs/",
            {
                "device": world["device"].serial,
                "bench": world["bench"].code,
                "program": program.code,
                "method": "spectral",
                "log": F.simulated_csv(sim),
            },
            format="multipart",
        )
    assert resp.status_code == 201, resp.content
    body = resp.json()
    assert body["status"] == "queued" and isinstance(body["id"], int)
    detail = api.get(f"/api/v1/bench-runs/{body['id']}/").json()
    assert detail["status"] == "done" and detail["error"] == ""
    assert set(detail["result"]) >= RESULT_KEYS
    # Reference: the simulator's analytic σ lies in the reported 95 % interval.
    lo, hi = detail["result"]["sigma_ci95_deg"]
    assert lo <= sim.sigma_analytic <= hi
    assert detail["result"]["sigma_deg"] == pytest.approx(sim.sigma_analytic, rel=0.05)
    curves = api.get(detail["curves_url"]).json()["curves"]
    assert {"psd", "series", "corr", "response", "motion"} <= set(curves)


def test_a_bad_file_gets_400_with_the_readers_message_and_nothing_is_stored(
    world, clients, media_root
):
    before_runs, before_files = BenchRun.objects.count(), RawFile.objects.count()
    before_disk = len(media_files(media_root))
    bad = F.csv_bytes([[0.0, 1.0, 1.0], [0.05, 1.0, 1.1]]) + b"0.04,1.0,1.2\n"
    resp = clients["qa_operator"].post(
        "/api/v1/bench-runs/",
        {
            "device": world["device"].serial,
            "bench": world["bench"].code,
            "profile": world["profile"].pk,
            "log": F.uploaded("backwards.csv", bad),
        },
        format="multipart",
    )
    assert resp.status_code == 400
    message = " ".join(resp.json()["log"])
    assert "backwards.csv" in message and "line 4" in message
    assert resp.json()["codes"] == {"log": ["time_backwards"]}  # the reader's refusal code
    assert BenchRun.objects.count() == before_runs and RawFile.objects.count() == before_files
    assert len(media_files(media_root)) == before_disk


def test_an_unknown_serial_or_bench_is_a_400_naming_the_field(world, clients):
    api = clients["qa_lead"]
    resp = api.post(
        "/api/v1/bench-runs/",
        {
            "device": "NOPE",
            "bench": world["bench"].code,
            "profile": world["profile"].pk,
            "log": F.simulated_csv(world["sim"]),
        },
        format="multipart",
    )
    assert resp.status_code == 400 and "device" in resp.json()
    resp = api.post(
        "/api/v1/bench-runs/",
        {
            "device": world["device"].serial,
            "bench": "no-such-bench",
            "profile": world["profile"].pk,
            "log": F.simulated_csv(world["sim"]),
        },
        format="multipart",
    )
    assert resp.status_code == 400 and "bench" in resp.json()


def test_a_device_and_bench_log_on_their_own_clocks_are_accepted(
    world, clients, django_capture_on_commit_callbacks
):
    program = world["program"]
    sim = simulate.simulate_run(
        analysis_program(program), simulate.make_device("inclinometer"), fs=20.0, seed=4
    )
    with tempfile.TemporaryDirectory() as tmp:
        info = simulate.write_pair(
            sim, Path(tmp) / "bench.csv", Path(tmp) / "device.nmea", clock_offset_s=0.0
        )
        bench_log = F.uploaded("bench.csv", Path(info["bench_path"]).read_bytes())
        device_log = F.uploaded("device.nmea", Path(info["device_path"]).read_bytes())
    with django_capture_on_commit_callbacks(execute=True):
        resp = clients["qa_operator"].post(
            "/api/v1/bench-runs/",
            {
                "device": world["device"].serial,
                "bench": str(world["bench"].pk),
                "program": str(program.pk),
                "log": device_log,
                "bench_log": bench_log,
            },
            format="multipart",
        )
    assert resp.status_code == 201, resp.content
    run = BenchRun.objects.get(pk=resp.json()["id"])
    assert run.status == "done", run.error
    assert sorted(run.raw_files.values_list("role", flat=True)) == ["bench_log", "device_log"]
    # The NMEA log carries 2 decimals (0.01° quantisation ≈ 0.003° RMS): a 10 % band around
    # the simulator's analytic σ.
    assert run.sigma_deg == pytest.approx(sim.sigma_analytic, rel=0.10)


def test_a_raw_file_download_is_the_original_and_is_audited(world, clients):
    raw = world["raw"]
    resp = clients["auditor"].get(f"/api/v1/raw-files/{raw.pk}/download/")
    assert resp.status_code == 200
    content = b"".join(resp.streaming_content)
    assert hashlib.sha256(content).hexdigest() == raw.sha256 == resp["X-Content-SHA256"]
    entry = AuditEntry.objects.filter(model="benchruns.rawfile", object_pk=str(raw.pk)).last()
    assert entry.changes["event"] == "download"
    assert entry.actor_username == clients["auditor"].user.username
    assert clients["manager"].get(f"/api/v1/raw-files/{raw.pk}/download/").status_code == 403


def test_the_program_file_downloads_as_csv(world, clients):
    resp = clients["qa_operator"].get(f"/api/v1/programs/{world['program'].pk}/file/?fs_hz=10")
    assert resp.status_code == 200 and resp["Content-Type"].startswith("text/csv")
    assert "attachment" in resp["Content-Disposition"]
    text = resp.content.decode()
    assert "t_s,angle_deg,rate_dps" in text
    assert (
        clients["qa_operator"]
        .get(f"/api/v1/programs/{world['program'].pk}/file/?fs_hz=0.1")
        .status_code
        == 400
    )


def test_profiles_and_programs_are_made_through_the_api(clients, world):
    lead = clients["qa_lead"]
    resp = lead.post(
        "/api/v1/profiles/",
        {
            "source": "parametric",
            "name": "North Sea",
            "family": "north-sea",
            "axis": "roll",
            "model": "jonswap",
            "hs_m": 1.0,
            "tp_s": 6.0,
            "roll_period_s": 6.0,
            "damping": 0.1,
            "band_lo_hz": 0.05,
            "band_hi_hz": 0.6,
        },
        format="json",
    )
    assert resp.status_code == 201, resp.content
    profile = resp.json()
    assert profile["version"] == 1 and profile["spectrum"]["f"]
    resp = lead.post(
        "/api/v1/programs/",
        {
            "profile": profile["id"],
            "bench": world["bench"].code,
            "seed": 3,
            "duration_s": 300,
            "on_exceed": "scale",
        },
        format="json",
    )
    assert resp.status_code == 201, resp.content
    v2 = lead.post(f"/api/v1/profiles/{profile['id']}/versions/", {"hs_m": 1.5}, format="json")
    assert v2.status_code == 201 and v2.json()["version"] == 2
    assert v2.json()["supersedes"] == profile["id"]
    bad = lead.post(
        "/api/v1/profiles/",
        {"source": "parametric", "name": "x", "family": "x", "axis": "roll"},
        format="json",
    )
    assert bad.status_code == 400 and "hs_m" in bad.json()


def test_the_run_list_filters_and_does_not_send_curves(world, clients):
    api = clients["manager"]
    rows = api.get(f"/api/v1/bench-runs/?device={world['device'].pk}&status=done").json()
    assert rows["count"] == 1 and "curves" not in rows["results"][0]
    assert api.get("/api/v1/bench-runs/?status=failed").json()["count"] == 0


def test_the_schema_generates_without_warnings(tmp_path):
    # drf-spectacular's own validator; --fail-on-warn turns any warning into an error.
    call_command(
        "spectacular", "--validate", "--fail-on-warn", "--file", str(tmp_path / "schema.yml")
    )
    text = (tmp_path / "schema.yml").read_text()
    assert "/api/v1/bench-runs/" in text and "/api/v1/programs/{id}/file/" in text
    # the calibrations API (issue 22): read-only endpoints and the DCC import
    for path in (
        "/api/v1/standards/{id}/:",
        "/api/v1/standards/{id}/calibrations/:",
        "/api/v1/standards/{id}/import-dcc/:",
        "/api/v1/calibrations/{id}/file/:",
    ):
        assert path in text, path
