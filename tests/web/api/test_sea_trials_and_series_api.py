"""Sea trials and deterministic series through the API."""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest

from analysis import simulate
from dynerr_web.lab.seastates.services import analysis_program
from tests.web import factories as F

pytestmark = pytest.mark.django_db


def test_a_sea_trial_is_uploaded_analysed_and_gives_a_profile(
    clients, django_capture_on_commit_callbacks
):
    program = F.make_program(profile=F.make_profile(axis="yaw"), duration_s=300)
    model = F.make_device_model(kind="magnetic_compass", name="KM-9")
    sim = simulate.simulate_run(
        analysis_program(program),
        simulate.make_device("compass"),
        fs=10.0,
        seed=8,
        base_heading_deg=350.0,
    )
    with tempfile.TemporaryDirectory() as tmp:
        info = simulate.write_pair(sim, Path(tmp) / "ins.csv", Path(tmp) / "compass.nmea")
        ref_log = F.uploaded("ins.csv", Path(info["bench_path"]).read_bytes())
        dev_log = F.uploaded("compass.nmea", Path(info["device_path"]).read_bytes())
    with django_capture_on_commit_callbacks(execute=True):
        resp = clients["qa_operator"].post(
            "/api/v1/sea-trials/",
            {
                "name": "trial",
                "device_model": "KM-9",
                "vessel": "100 t vessel",
                "axis": "yaw",
                "reference_instrument": "FOG INS",
                "trial_date": "2025-05-01",
                "reference_log": ref_log,
                "device_log": dev_log,
                "profile": program.profile.pk,
            },
            format="multipart",
        )
    assert resp.status_code == 201, resp.content
    trial_id = resp.json()["id"]
    detail = clients["auditor"].get(f"/api/v1/sea-trials/{trial_id}/").json()
    assert detail["status"] == "done" and detail["heading"] is True
    # Reference: the simulator's analytic σ of the compass (card lag, drift, 0.1° steps);
    # the log crosses north (base heading 350°), so wrapping must be right for this to hold.
    assert detail["sigma_deg"] == pytest.approx(sim.sigma_analytic, rel=0.10)
    assert model.pk == detail["device_model"]
    curves = clients["manager"].get(f"/api/v1/sea-trials/{trial_id}/curves/")
    assert curves.status_code == 200 and "psd" in curves.json()["curves"]
    url = f"/api/v1/sea-trials/{trial_id}/derive-profile/"
    body = {"name": "from trial", "family": "from-trial"}
    assert clients["qa_operator"].post(url, body, format="json").status_code == 403
    resp = clients["qa_lead"].post(url, body, format="json")
    assert resp.status_code == 201, resp.content
    assert resp.json()["source"] == "sea_trial" and resp.json()["axis"] == "yaw"


def test_a_deterministic_series_is_uploaded_through_the_api(
    clients, django_capture_on_commit_callbacks
):
    device = F.make_device()
    bench = F.make_bench()
    files = []
    for amp, per in ((2.0, 5.0), (5.0, 5.0)):
        sim = simulate.simulate_harmonic(
            simulate.make_device("inclinometer"),
            amplitude_deg=amp,
            period_s=per,
            fs=20.0,
            duration_s=40.0,
            seed=1,
        )
        with tempfile.TemporaryDirectory() as tmp:
            name = f"A{amp:g}_T{per:g}.csv"
            files.append(F.uploaded(name, simulate.write_csv(sim, Path(tmp) / name).read_bytes()))
    with django_capture_on_commit_callbacks(execute=True):
        resp = clients["qa_operator"].post(
            "/api/v1/deterministic-series/",
            {"device": device.serial, "bench": bench.code, "files": files},
            format="multipart",
        )
    assert resp.status_code == 201, resp.content
    series = clients["manager"].get(f"/api/v1/deterministic-series/{resp.json()['id']}/").json()
    assert series["status"] == "done" and len(series["runs"]) == 2
    assert series["table"]["amplitudes_deg"] == [2.0, 5.0]
