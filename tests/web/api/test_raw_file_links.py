"""A run's raw files are its own (issue 17 item 4): the same bytes may be a sea trial's log
and the bench log of several runs, each with its own name and role (the link rows,
``BenchRunRawFile``), and the shared-log rule still warns about a shared *device* log."""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest
from django.test import Client
from django.urls import reverse

from analysis import simulate
from dynerr_web.core import roles
from dynerr_web.lab.seastates.services import analysis_program
from dynerr_web.rawfiles.models import RawFile
from dynerr_web.rawfiles.services import raw_file_store
from dynerr_web.testing.benchruns import selectors as run_selectors
from dynerr_web.testing.benchruns.models import BenchRun, BenchRunRawFile
from tests.web import factories as F

pytestmark = pytest.mark.django_db


def _pair(program, seed: int):
    sim = simulate.simulate_run(
        analysis_program(program), simulate.make_device("inclinometer"), fs=20.0, seed=seed
    )
    with tempfile.TemporaryDirectory() as tmp:
        info = simulate.write_pair(
            sim, Path(tmp) / "bench.csv", Path(tmp) / "device.nmea", clock_offset_s=0.0
        )
        return Path(info["device_path"]).read_bytes(), Path(info["bench_path"]).read_bytes()


def _post(client, world, *, device, log: tuple[str, bytes], bench: tuple[str, bytes], capture):
    with capture(execute=True):
        resp = client.post(
            "/api/v1/bench-runs/",
            {
                "device": device.serial,
                "bench": str(world["bench"].pk),
                "program": str(world["program"].pk),
                "log": F.uploaded(*log),
                "bench_log": F.uploaded(*bench),
            },
            format="multipart",
        )
    assert resp.status_code == 201, resp.content
    return BenchRun.objects.get(pk=resp.json()["id"])


def _names(client, run) -> dict[str, str]:
    body = client.get(f"/api/v1/bench-runs/{run.pk}/").json()
    return {f["role"]: f["original_name"] for f in body["raw_files"]}


def test_a_bench_log_equal_to_a_stored_sea_trial_log_is_this_runs_bench_log(
    world, clients, django_capture_on_commit_callbacks
):
    device_bytes, bench_bytes = _pair(world["program"], seed=4)
    # the same bytes already stored as a sea trial's reference log, under another name
    trial_log = raw_file_store(
        uploaded=F.uploaded("trial_reference.csv", bench_bytes),
        role=RawFile.Role.REFERENCE_LOG,
        user=world["run"].operator,
    )
    client = clients["qa_operator"]
    run = _post(
        client,
        world,
        device=world["device"],
        log=("device.nmea", device_bytes),
        bench=("bench.csv", bench_bytes),
        capture=django_capture_on_commit_callbacks,
    )
    assert run.status == "done", run.error
    # one stored file for the bytes, but the run names it as it uploaded it
    assert RawFile.objects.filter(sha256=trial_log.sha256).count() == 1
    assert run.raw_files.filter(pk=trial_log.pk).exists()
    assert _names(client, run) == {"device_log": "device.nmea", "bench_log": "bench.csv"}
    web = Client()
    web.force_login(client.user)
    page = web.get(reverse("benchruns:run_detail", args=[run.pk])).content.decode()
    table = page[page.index('data-table="raw-files"') :]
    assert "bench.csv" in table and "device.nmea" in table
    assert "trial_reference.csv" not in page
    # the stored file row keeps its first name and role (append-only)
    trial_log.refresh_from_db()
    assert (trial_log.original_name, trial_log.role) == ("trial_reference.csv", "reference_log")


def test_two_runs_share_one_bench_log_each_under_its_own_name(
    world, clients, django_capture_on_commit_callbacks
):
    dev_a, bench_bytes = _pair(world["program"], seed=5)
    dev_b, _ = _pair(world["program"], seed=6)  # another device, mounted beside it
    client = clients["qa_operator"]
    other = F.make_device(device_model=world["device"].device_model)
    a = _post(
        client,
        world,
        device=world["device"],
        log=("a.nmea", dev_a),
        bench=("bench_monday.csv", bench_bytes),
        capture=django_capture_on_commit_callbacks,
    )
    b = _post(
        client,
        world,
        device=other,
        log=("b.nmea", dev_b),
        bench=("bench_copy.csv", bench_bytes),
        capture=django_capture_on_commit_callbacks,
    )
    assert (a.status, b.status) == ("done", "done"), (a.error, b.error)
    shared = BenchRunRawFile.objects.filter(role="bench_log", raw_file__bench_run_links__run=a)
    assert {link.run_id for link in shared} == {a.pk, b.pk}
    assert _names(client, a)["bench_log"] == "bench_monday.csv"
    assert _names(client, b)["bench_log"] == "bench_copy.csv"
    # a shared bench log is two devices on one bench: not a shared device log
    assert run_selectors.shared_log(run=a) is None and run_selectors.shared_log(run=b) is None

    # the download names the file as the run it is taken from does
    raw_id = shared.first().raw_file_id
    reader = F.make_user(role=roles.QA_LEAD)
    web = Client()
    web.force_login(reader)
    url = reverse("benchruns:raw_file_download", args=[raw_id])
    for run, name in ((a, "bench_monday.csv"), (b, "bench_copy.csv")):
        resp = web.get(f"{url}?run={run.pk}")
        assert resp.status_code == 200
        assert name in resp["Content-Disposition"]
        assert b"".join(resp.streaming_content) == bench_bytes
        api_url = next(
            f["download_url"]
            for f in client.get(f"/api/v1/bench-runs/{run.pk}/").json()["raw_files"]
            if f["role"] == "bench_log"
        )
        api_resp = clients["qa_lead"].get(api_url)
        assert api_resp.status_code == 200 and name in api_resp["Content-Disposition"]
    # a run that does not hold the file is no owner to name it by
    assert web.get(f"{url}?run={world['run'].pk}").status_code == 404
    assert web.get(f"{url}?run=x").status_code == 404


def test_a_device_log_serving_two_devices_is_still_warned_about(
    world, clients, django_capture_on_commit_callbacks
):
    device_bytes, bench_bytes = _pair(world["program"], seed=7)
    _, other_bench = _pair(world["program"], seed=8)
    client = clients["qa_operator"]
    first = _post(
        client,
        world,
        device=world["device"],
        log=("device.nmea", device_bytes),
        bench=("bench.csv", bench_bytes),
        capture=django_capture_on_commit_callbacks,
    )
    second = _post(
        client,
        world,
        device=F.make_device(device_model=world["device"].device_model),
        log=("renamed.nmea", device_bytes),
        bench=("bench2.csv", other_bench),
        capture=django_capture_on_commit_callbacks,
    )
    shared = run_selectors.shared_log(run=second)
    assert shared is not None and shared.blocks_certification
    assert [r.pk for r in shared.other_devices] == [first.pk]
    assert shared.name == "renamed.nmea"  # the name this run gave it
    body = client.get(f"/api/v1/bench-runs/{second.pk}/").json()
    assert body["shared_log"]["other_device_runs"] == [first.pk]
    assert body["shared_log"]["blocks_certification"] is True


def test_the_same_file_as_device_and_bench_log_is_refused_with_a_code(
    world, clients, django_capture_on_commit_callbacks
):
    device_bytes, _ = _pair(world["program"], seed=9)
    n = BenchRun.objects.count()
    resp = clients["qa_operator"].post(
        "/api/v1/bench-runs/",
        {
            "device": world["device"].serial,
            "bench": str(world["bench"].pk),
            "program": str(world["program"].pk),
            "log": F.uploaded("device.nmea", device_bytes),
            "bench_log": F.uploaded("bench.nmea", device_bytes),
        },
        format="multipart",
    )
    assert resp.status_code == 400, resp.content
    assert BenchRun.objects.count() == n
