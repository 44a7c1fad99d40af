"""The QA upload in a real browser (Debian's Chromium through Playwright).

Log in as a QA operator, upload a simulated log through the form (drop zone input, preview,
progress bar, confirm), watch the run page poll its state, and see the result: the PSD plot
rendered by plotly and σ equal to the simulator's analytic σ within the 95 % interval the page
states. With DYNERR_SCREENSHOT=1 the finished page is saved as docs/screenshot.png for the README.

The analysis is the real Celery task, run eagerly (``Task.apply``) by the test while the page's
status polls are held in the browser, so the in-memory SQLite test database is never used by
two threads at once and the page goes queued → polling → done deterministically.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import pytest

from analysis import simulate
from dynerr_web.core import roles
from dynerr_web.registry.services import device_type_create
from dynerr_web.testing.benchruns import tasks
from dynerr_web.testing.benchruns.models import BenchRun, Status
from tests.web import factories as F

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True, reset_sequences=True)]

SCREENSHOT = Path(__file__).resolve().parents[2] / "docs" / "screenshot.png"


@pytest.fixture
def deferred_worker(monkeypatch):
    """Queued analyses are recorded, to be run by the test with the task's eager apply()."""
    queued: list[int] = []
    monkeypatch.setattr(tasks.analyse_run, "delay", lambda run_id: queued.append(run_id))
    return queued


def test_qa_uploads_a_run_and_sees_the_psd_and_sigma(
    live_server, browser, deferred_worker, tmp_path, media_root
):
    qa = F.make_user(
        role=roles.QA_OPERATOR, username="qa-browser", first_name="Olga", last_name="Petrova"
    )
    kind = device_type_create(
        code="mems-inclinometer", name="MEMS inclinometer", kind="inclinometer", quantity="roll"
    )
    model = F.make_device_model(device_type=kind, name="INC-7", manufacturer="Navtek")
    device = F.make_device(
        device_model=model, serial="N100", batch=F.make_batch(device_model=model, code="2025-03")
    )
    bench = F.make_bench(code="RB-1")
    profile = F.make_profile(family="paper-roll")
    program = F.make_program(profile=profile, bench=bench, duration_s=600.0)
    sim = F.simulated_run(program=program, seed=11)
    log = simulate.write_csv(sim, tmp_path / "N100_paper-roll.csv")

    page = browser.new_page(viewport={"width": 1360, "height": 900})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))

    page.goto(f"{live_server.url}/login/")
    page.fill("#id_username", qa.username)
    page.fill("#id_password", F.PASSWORD)
    page.click("button[type=submit]")
    page.wait_for_url(f"{live_server.url}/")

    page.goto(f"{live_server.url}/runs/new/")
    page.select_option("#id_device", str(device.pk))
    page.select_option("#id_bench", str(bench.pk))
    page.select_option("#id_program", str(program.pk))

    # Slow the upload down so the progress bar is seen moving (Chrome DevTools throttling).
    cdp = page.context.new_cdp_session(page)
    cdp.send("Network.enable")
    cdp.send(
        "Network.emulateNetworkConditions",
        {"offline": False, "latency": 0, "downloadThroughput": -1, "uploadThroughput": 256 * 1024},
    )

    # Choosing the file asks the server for a preview of it (nothing stored yet).
    page.set_input_files("#id_log", str(log))
    page.wait_for_function(
        "() => { const b = document.querySelector('[data-upload-progress] .bar');"
        " return b && parseFloat(b.style.width) > 0; }",
    )
    preview = page.locator('[data-preview-file="N100_paper-roll.csv"]')
    preview.wait_for()
    assert "reference_deg" in preview.inner_text() and "device_deg" in preview.inner_text()
    assert BenchRun.objects.count() == 0

    cdp.send(
        "Network.emulateNetworkConditions",
        {"offline": False, "latency": 0, "downloadThroughput": -1, "uploadThroughput": -1},
    )
    page.click("[data-confirm]")
    page.wait_for_url(re.compile(r"/runs/\d+/$"))
    run = BenchRun.objects.get()
    assert deferred_worker == [run.pk] and run.status == Status.QUEUED

    # The page shows the queued state and polls the status endpoint.
    assert page.locator("[data-status-url] .badge").get_attribute("data-status") == "queued"
    with page.expect_response(lambda r: r.url.endswith("/status.json")) as resp:
        pass
    assert resp.value.json()["status"] == "queued"

    # Hold the polls in the browser, run the worker's task, then let the polls through.
    held = []
    page.route("**/status.json", lambda route: held.append(route))
    while not held:
        page.wait_for_timeout(100)
    assert tasks.analyse_run.apply(args=[run.pk]).get() == Status.DONE
    for route in held:
        route.continue_()  # this poll reaches the server, answers "done", the page reloads
    page.unroute("**/status.json")

    page.locator("#plot-psd").scroll_into_view_if_needed()  # drawn once in view
    psd = page.locator("#plot-psd.js-plotly-plot")
    psd.wait_for()
    n_traces = page.evaluate("() => document.getElementById('plot-psd').data.length")
    assert n_traces >= 2  # the error PSD and the cumulative variance (plus the band)
    assert page.locator("#plot-psd .main-svg").count() >= 1

    figure = page.locator("[data-sigma]")
    sigma = float(figure.get_attribute("data-sigma"))
    lo = float(page.locator("[data-ci-low]").get_attribute("data-ci-low"))
    hi = float(page.locator("[data-ci-low]").get_attribute("data-ci-high"))
    # Truth: the simulator's analytic σ of ε = y − x (analysis.simulate), inside the interval.
    assert lo <= sim.sigma_analytic <= hi
    assert math.isclose(sigma, BenchRun.objects.get().result.sigma_deg, rel_tol=1e-12)
    shown = figure.inner_text().replace("°", "").replace(",", ".").strip()
    assert abs(float(shown) - sim.sigma_analytic) <= hi - lo

    # Each figure is drawn when it scrolls into view (static/js/plotdraw.js).
    for plot in ("plot-series", "plot-corr", "plot-response", "plot-motion"):
        page.locator(f"#{plot}").scroll_into_view_if_needed()
        page.locator(f"#{plot}.js-plotly-plot").wait_for()
        assert page.locator(f"#{plot}.js-plotly-plot").count() == 1, plot
    assert errors == []

    SCREENSHOT.parent.mkdir(parents=True, exist_ok=True)
    bottom = page.evaluate(
        "() => { const r = document.getElementById('plot-psd').closest('.card')"
        ".getBoundingClientRect(); return r.bottom + window.scrollY + 16; }"
    )
    page.set_viewport_size({"width": 1360, "height": int(bottom)})
    page.wait_for_timeout(600)  # plotly re-lays out on resize
    shot = page.screenshot(full_page=False)
    assert len(shot) > 10_000  # a rendered page, not a blank one
    if os.environ.get("DYNERR_SCREENSHOT"):
        SCREENSHOT.write_bytes(shot)
