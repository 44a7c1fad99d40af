"""A streamed run in a real browser (Debian's Chromium through Playwright): the live page
polls its state while chunks arrive, shows σ, its interval, ν and the PSD as it grows, and the
run stops — by the operator's "Stop run", and by itself once the sequential state is certain
(the bench controller answers ``run.verdict_certain`` with a stop).

Each chunk is appended by the test inside the page's poll (a Playwright route holds the
request, the test writes the chunk, the request goes on), so the in-memory SQLite test database
is never used by two threads at once.
"""

from __future__ import annotations

import itertools
import re
import time

import numpy as np
import pytest

from analysis import simulate
from dynerr_web.core import roles
from dynerr_web.core.events import event_committed
from dynerr_web.lab.seastates.services import analysis_program
from dynerr_web.testing.benchruns import tasks
from dynerr_web.testing.benchruns.live import services
from dynerr_web.testing.benchruns.live.models import LiveRun, LiveState
from tests.browser.conftest import signed_in_page
from tests.web import factories as F

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True, reset_sequences=True)]


@pytest.fixture
def deferred_worker(monkeypatch):
    queued: list[int] = []
    monkeypatch.setattr(tasks.analyse_run, "delay", lambda run_id: queued.append(run_id))
    return queued


def _streamed_run(n_chunks: int):
    qa = F.make_user(role=roles.QA_OPERATOR, username="qa-live")
    program = F.make_program(duration_s=300.0)
    live = services.live_run_start(
        device=F.make_device(), bench=program.bench, operator=qa, program=program
    )
    data = F.simulated_csv(F.simulated_run(program=program)).read()
    cuts = np.linspace(0, len(data), n_chunks + 1).astype(int)
    chunks = [data[a:b] for a, b in itertools.pairwise(cuts)]
    return qa, live, chunks


class _Feeder:
    """Appends the next chunk inside each state poll (the route holds the request meanwhile);
    ``hold()``: polls wait unanswered (nothing else touches the database)."""

    def __init__(self, page, live, chunks) -> None:
        self.live, self.chunks = live, chunks
        self.sent = 0
        self.held: list = []
        self.holding = False
        # the page's polling fallback (no EventSource): one request per state, fed in turn
        page.add_init_script("window.EventSource = undefined;")
        page.route("**/state.json", self._on_state)

    def _on_state(self, route) -> None:
        if self.holding:
            self.held.append(route)
            return
        recording = LiveRun.objects.get(pk=self.live.pk).state == LiveState.RECORDING
        if self.sent < len(self.chunks) and recording:
            services.live_chunk_append(live=self.live, seq=self.sent, data=self.chunks[self.sent])
            self.sent += 1
        route.continue_()

    def hold(self) -> None:
        self.holding = True


def _number(page, name: str) -> float:
    text = page.locator(f'[data-live="{name}"]').inner_text()
    m = re.search(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?", text)
    return float(m.group()) if m else float("nan")


def test_the_operator_watches_a_streamed_run_grow_and_stops_it(
    live_server, browser, deferred_worker, media_root
):
    qa, live, chunks = _streamed_run(8)
    rows = chunks[-1].count(b"\n") and sum(c.count(b"\n") for c in chunks) - 1  # minus header
    ctx, page = signed_in_page(browser, live_server.url, qa)
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    feeder = _Feeder(page, live, chunks)
    page.goto(f"{live_server.url}/runs/live/{live.pk}/")
    box = page.locator("[data-live-url]")
    page.wait_for_function("() => Number(document.querySelector('[data-live-url]').dataset.n) > 0")
    first_n = int(box.get_attribute("data-n"))
    page.wait_for_function(
        f"() => Number(document.querySelector('[data-live-url]').dataset.n) > {first_n}"
    )
    page.wait_for_function(
        "() => document.querySelector('[data-live-psd]').dataset.points > 10"
    )  # the PSD drawn by plotly as it grows
    page.locator("[data-live-psd] .main-svg").first.wait_for()
    sigma = _number(page, "sigma")
    assert sigma > 0
    ci = re.findall(
        r"\d+(?:\.\d+)?(?:e[-+]?\d+)?", page.locator('[data-live="interval"]').inner_text()
    )
    assert float(ci[0]) < sigma < float(ci[1])
    assert page.locator('[data-live="sequential"]').inner_text() == "continue"
    while feeder.sent < len(chunks):  # the whole program streamed (the polls feed it)
        page.wait_for_timeout(200)
    page.wait_for_function(
        f"() => Number(document.querySelector('[data-live-url]').dataset.n) >= {rows}"
    )
    page.fill("[data-live-stop] input[name=reason]", "the program ended")
    feeder.hold()  # the stop is the only request the server serves now
    with page.expect_navigation():
        page.click("[data-live-stop] button[type=submit]")
    page.unroute("**/state.json")
    page.wait_for_selector("[data-live-run]:not([hidden])", state="attached")
    page.locator('[data-live-badge]:has-text("finished")').wait_for()
    live.refresh_from_db()
    assert live.state == LiveState.FINISHED, live.error
    assert live.stop_reason == "the program ended"
    assert live.run_id in deferred_worker and feeder.sent >= 2
    assert not errors
    ctx.close()


def test_a_streamed_run_stops_itself_once_its_verdict_is_certain(
    live_server, browser, deferred_worker, media_root
):
    """The run is opened with a tolerance (the sequential design fixed before any sample);
    ``analysis.sequential`` finds the pass certain at an early look; the page shows it and
    the bench controller (a receiver of ``run.verdict_certain``) stops the run."""
    qa = F.make_user(role=roles.QA_OPERATOR, username="qa-live")
    program = F.make_program(duration_s=60.0)
    sim = simulate.simulate_run(
        analysis_program(program),
        simulate.make_device("inclinometer"),
        fs=20.0,
        seed=11,
        duration_s=900.0,
    )
    live = services.live_run_start(
        device=F.make_device(),
        bench=program.bench,
        operator=qa,
        program=program,
        decision={"sigma_limit_deg": 8 * sim.sigma_analytic, "duration_s": 900.0},
    )
    data = F.simulated_csv(sim).read()
    cuts = np.linspace(0, len(data), 11).astype(int)
    chunks = [data[a:b] for a, b in itertools.pairwise(cuts)]

    def controller(sender, event, pk, **kw):  # the bench controller stops the program
        if event == "run.verdict_certain":
            services.live_run_stop(live=LiveRun.objects.get(pk=pk), user=qa, reason="certain")

    event_committed.connect(controller, dispatch_uid="test-bench-controller")
    try:
        ctx, page = signed_in_page(browser, live_server.url, qa)
        _Feeder(page, live, chunks)
        page.goto(f"{live_server.url}/runs/live/{live.pk}/")
        page.locator('[data-live-badge]:has-text("finished")').wait_for(timeout=60_000)
        page.wait_for_selector("[data-live-run]:not([hidden])", state="attached")
        ctx.close()
    finally:
        event_committed.disconnect(dispatch_uid="test-bench-controller")
    live.refresh_from_db()
    assert live.verdict == "pass" and live.state == LiveState.FINISHED, live.error
    assert live.stop_reason == "certain" and live.chunks.count() < len(chunks)
    assert live.sequential["state"] == "pass" and live.sequential["t_s"] <= 450.0


@pytest.mark.parametrize("role", [roles.QA_OPERATOR, roles.MANAGER])
def test_the_live_run_is_found_from_the_run_list_states_its_losses_and_links_back(
    live_server, browser, role, media_root
):
    """From the run list to the live page and back, as an operator and as a reader: the
    counts of lost, repeated and reordered lines (the listener's, sent with the chunks)
    grow on the page as the poll brings them, with the loss stated as a finding."""
    qa, live, chunks = _streamed_run(6)
    viewer = qa if role == roles.QA_OPERATOR else F.make_user(role=role, username="reader")
    ctx, page = signed_in_page(browser, live_server.url, viewer)
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    sent = {"n": 0}

    def on_state(route):
        k = sent["n"]
        if k < len(chunks):
            counts = services.StreamCounts(
                lost=5 * k,
                duplicates=k,
                gaps=({"after_n": 100 * k, "missing": 5 * k, "at": "2025-03-01T10:00:00Z"},)
                if k
                else (),
            )
            services.live_chunk_append(live=live, seq=k, data=chunks[k], counts=counts)
            sent["n"] += 1
        route.continue_()

    page.add_init_script("window.EventSource = undefined;")  # the polling fallback
    page.route("**/state.json", on_state)
    page.goto(f"{live_server.url}/runs/")
    page.click(f'[data-live-run-row="{live.pk}"] a[href="/runs/live/{live.pk}/"]')
    page.wait_for_url(f"**/runs/live/{live.pk}/")
    lost_total = sum(5 * k for k in range(len(chunks)))
    page.wait_for_function(
        f"() => document.querySelector('[data-live=\"lost\"]').textContent === '{lost_total}'",
        timeout=30_000,
    )
    assert page.locator('[data-live="duplicates"]').inner_text() == str(sum(range(len(chunks))))
    finding = page.locator('[data-live-findings] li[data-code="stream_lines_lost"]')
    assert f"{lost_total} lines of the stream were lost" in finding.inner_text()
    assert page.locator("[data-live-stop]").count() == (1 if role == roles.QA_OPERATOR else 0)
    page.unroute("**/state.json")
    page.click("[data-live-back]")
    page.wait_for_url(f"{live_server.url}/runs/")
    assert not errors
    ctx.close()


def test_the_live_page_follows_the_state_by_server_sent_events(
    live_server, browser, media_root, monkeypatch
):
    """With EventSource (every current browser) the page is fed by the event stream, not by
    polling: σ and its interval arrive, the JSON endpoint is not asked."""
    from dynerr_web.testing.benchruns.live import views as live_views

    monkeypatch.setattr(live_views, "SSE_MAX_S", 2.0)  # streams end soon; the page reconnects
    _qa, live, chunks = _streamed_run(4)
    for seq, chunk in enumerate(chunks):  # all stored before the page opens: no writer races
        services.live_chunk_append(live=live, seq=seq, data=chunk)
    reader = F.make_user(role=roles.AUDITOR, username="auditor-live")
    ctx, page = signed_in_page(browser, live_server.url, reader)
    polled: list[str] = []
    page.on("request", lambda r: polled.append(r.url) if r.url.endswith("state.json") else None)
    page.goto(f"{live_server.url}/runs/live/{live.pk}/")
    page.wait_for_function(
        "() => Number(document.querySelector('[data-live-url]').dataset.n) > 0", timeout=30_000
    )
    box = page.locator("[data-live-url]")
    assert box.get_attribute("data-transport") == "sse"
    sigma = _number(page, "sigma")
    ci = re.findall(
        r"\d+(?:\.\d+)?(?:e[-+]?\d+)?", page.locator('[data-live="interval"]').inner_text()
    )
    assert float(ci[0]) < sigma < float(ci[1])
    page.wait_for_timeout(2500)  # past one stream's end: reconnected, still no polling
    assert box.get_attribute("data-transport") == "sse" and polled == []
    ctx.close()
    time.sleep(2.5)  # the last stream ends before the database is flushed
