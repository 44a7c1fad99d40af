"""A run's files are its own (issue 17 item 4), tried in the browser as a QA operator: one
bench log serves two devices mounted together, and its bytes also equal a sea trial's stored
reference log; each run succeeds after Confirm, lists the file under the name it uploaded it
with and the role "bench log", and the sea trial keeps its own name and role."""

from __future__ import annotations

import datetime as dt
import re

import numpy as np
import pytest

from dynerr_web.core import roles
from dynerr_web.testing.benchruns import tasks
from dynerr_web.testing.benchruns.models import BenchRun, Status
from dynerr_web.testing.seatrials import services as ref_services
from tests.web import factories as F

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]


@pytest.fixture
def deferred_worker(monkeypatch):
    queued: list[int] = []
    monkeypatch.setattr(tasks.analyse_run, "delay", lambda run_id: queued.append(run_id))
    return queued


def _logs(program):
    sim = F.simulated_run(program=program, seed=5)
    t, x, y = sim.t, sim.x, sim.y
    bench = F.csv_bytes([[a, b] for a, b in zip(t, x, strict=True)], header="time_s,reference_deg")
    rng = np.random.default_rng(3)
    y2 = y + 0.01 * rng.standard_normal(len(y))  # the second device on the same bench
    dev = [
        F.csv_bytes([[a, b] for a, b in zip(t, yy, strict=True)], header="time_s,device_deg")
        for yy in (y, y2)
    ]
    return bench, dev


@pytest.mark.parametrize("lang", ["en", "ru"])
def test_one_bench_log_for_two_devices_and_a_sea_trial(
    live_server, browser, deferred_worker, tmp_path, media_root, lang
):
    qa = F.make_user(role=roles.QA_OPERATOR, username="qa-share")
    program = F.make_program()
    bench_bytes, device_logs = _logs(program)
    model = F.make_device_model()
    trial = ref_services.sea_trial_create(
        name="trial sharing the bytes",
        device_model=model,
        vessel="RV Test",
        axis="roll",
        reference_instrument="INS",
        trial_date=dt.date(2026, 6, 1),
        reference_log=F.uploaded("trial-reference.csv", bench_bytes),
        device_log=F.uploaded("trial-device.csv", device_logs[0]),
        user=qa,
    )
    devices = [F.make_device(device_model=model) for _ in range(2)]
    (tmp_path / "bench.csv").write_bytes(bench_bytes)
    ctx = browser.new_context()
    ctx.add_cookies([{"name": "django_language", "value": lang, "url": live_server.url}])
    page = ctx.new_page()
    page.goto(f"{live_server.url}/login/")
    page.fill("#id_username", qa.username)
    page.fill("#id_password", F.PASSWORD)
    page.click("button[type=submit]")
    page.wait_for_url(f"{live_server.url}/")
    for k, device in enumerate(devices):
        (tmp_path / f"device-{k}.csv").write_bytes(device_logs[k])
        page.goto(f"{live_server.url}/runs/new/")
        page.select_option("#id_device", str(device.pk))
        page.select_option("#id_bench", str(program.bench.pk))
        page.select_option("#id_program", str(program.pk))
        page.set_input_files("#id_log", str(tmp_path / f"device-{k}.csv"))
        page.set_input_files("#id_bench_log", str(tmp_path / "bench.csv"))
        page.locator('[data-preview-file="bench.csv"]').wait_for()
        page.click("[data-confirm]")
        page.wait_for_url(re.compile(r"/runs/\d+/$"))
        run = BenchRun.objects.get(device=device)
        assert tasks.analyse_run.apply(args=[run.pk]).get() == Status.DONE
        run.refresh_from_db()
        assert run.status == Status.DONE, run.error
        page.goto(f"{live_server.url}/runs/{run.pk}/")
        text = page.inner_text("main")
        assert f"device-{k}.csv" in text and "bench.csv" in text
        assert "trial-reference.csv" not in text and "trial-device.csv" not in text
        names = {link.name: link.file_role for link in run.file_links.select_related("raw_file")}
        assert names == {f"device-{k}.csv": "device_log", "bench.csv": "bench_log"}
    # The same stored bytes, one file row: named per owner.
    trial_names = {
        link.name: link.file_role for link in trial.file_links.select_related("raw_file")
    }
    assert set(trial_names) == {"trial-reference.csv", "trial-device.csv"}
    assert trial_names["trial-reference.csv"] != "bench_log"
    shared = {link.raw_file_id for link in trial.file_links.all()}
    assert (
        len(
            shared
            & {link.raw_file_id for r in BenchRun.objects.all() for link in r.file_links.all()}
        )
        == 2
    )
    page.goto(f"{live_server.url}/sea-trials/{trial.pk}/")
    text = page.inner_text("main")
    assert "trial-reference.csv" in text and "bench.csv" not in text
    ctx.close()
