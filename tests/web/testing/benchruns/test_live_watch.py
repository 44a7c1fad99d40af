"""A run fed only over HTTP, with no page open, is still watched: the listener process
(``manage.py bench_listen``) asks for the state of every recording run, whatever feeds it,
and the certain verdict is recorded and announced (``run.verdict_certain``) once — at the
look the offline sequential decision on the same samples stops at."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from rest_framework.test import APIClient

from analysis import readers, simulate
from analysis.prepare import load_pair
from analysis.sequential import decide_sequentially
from dynerr_web.core import roles
from dynerr_web.core.events import Event, event_committed
from dynerr_web.lab.seastates.services import analysis_program
from dynerr_web.testing.benchruns.live import services
from dynerr_web.testing.benchruns.live import state as live_state_module
from dynerr_web.testing.benchruns.live.listener import Listener
from dynerr_web.testing.benchruns.live.models import LiveRun
from tests.web import factories as F

pytestmark = pytest.mark.django_db

RUN_S = 900.0


def test_a_run_fed_only_over_http_is_watched_by_the_listener_and_its_verdict_recorded(
    media_root, django_capture_on_commit_callbacks
):
    qa = F.make_user(role=roles.QA_OPERATOR)
    program = F.make_program(duration_s=60.0)
    sim = simulate.simulate_run(
        analysis_program(program), simulate.make_device("inclinometer"), fs=20.0, seed=11,
        duration_s=RUN_S,
    )  # fmt: skip
    data = F.simulated_csv(sim).read()
    chunks = [data[a:b] for a, b in itertools.pairwise(np.linspace(0, len(data), 11).astype(int))]
    api = APIClient()
    api.force_authenticate(qa)
    opened = api.post(
        "/api/v1/live-runs/",
        {
            "device": F.make_device().serial,
            "bench": program.bench.code,
            "program": program.code,
            "sigma_limit_deg": 8 * sim.sigma_analytic,
            "duration_s": RUN_S,
        },
        format="json",
    )
    assert opened.status_code == 201, opened.content
    pk = opened.json()["id"]
    idle = services.live_run_start(  # a second recording run nobody feeds: watched, quiet
        device=F.make_device(), bench=program.bench, operator=qa, program=program
    )
    seen: list[tuple[str, int]] = []

    def receiver(sender, event, pk, **kw):
        seen.append((event, pk))

    listener = Listener()  # the listener process, no socket of its own needed here
    event_committed.connect(receiver, dispatch_uid="test-live-watch")
    try:
        with django_capture_on_commit_callbacks(execute=True):
            for seq, chunk in enumerate(chunks):
                resp = api.post(
                    f"/api/v1/live-runs/{pk}/samples/?seq={seq}",
                    chunk,
                    content_type="application/octet-stream",
                )
                assert resp.status_code == 201
                assert listener.watch_verdicts(min_interval_s=0.0) >= 1
                if LiveRun.objects.get(pk=pk).verdict:
                    break
    finally:
        event_committed.disconnect(dispatch_uid="test-live-watch")
    live = LiveRun.objects.get(pk=pk)
    assert live.verdict == "pass" and seq < len(chunks) - 1  # before the program ended
    assert seen.count((Event.RUN_VERDICT_CERTAIN, pk)) == 1
    assert (Event.RUN_VERDICT_CERTAIN, idle.pk) not in seen
    # once recorded, it is not announced again
    with django_capture_on_commit_callbacks(execute=True):
        listener.watch_verdicts(min_interval_s=0.0)
    assert seen.count((Event.RUN_VERDICT_CERTAIN, pk)) == 1
    # the independent truth: the offline decision on the whole record stops at that look
    path = media_root / "offline.csv"
    path.write_bytes(data)
    pair = load_pair(readers.read_log(path))
    d = live.decision
    profile = program.profile
    offline = decide_sequentially(
        pair.x, pair.y, pair.fs, k=d["k"], sigma_limit=d["sigma_limit_deg"],
        mean_limit=d["mean_limit_deg"], rule=d["rule"], looks=tuple(d["design"]["looks_s"]),
        min_duration_s=d["design"]["min_duration_s"], min_dof=d["design"]["min_dof"],
        evaluate_options={"motion_band": (profile.band_lo_hz, profile.band_hi_hz)},
    )  # fmt: skip
    assert offline.verdict == "pass"
    assert live.sequential["t_s"] == pytest.approx(offline.stop_s)


def test_the_listener_drops_the_monitor_of_a_run_that_stopped(media_root):
    qa = F.make_user(role=roles.QA_OPERATOR)
    program = F.make_program(duration_s=300.0)
    live = services.live_run_start(
        device=F.make_device(), bench=program.bench, operator=qa, program=program
    )
    data = F.simulated_csv(F.simulated_run(program=program)).read()
    services.live_chunk_append(live=live, seq=0, data=data)
    listener = Listener()
    assert listener.watch_verdicts(min_interval_s=0.0) == 1
    assert live.pk in live_state_module._MONITORS
    services.live_run_stop(live=live, user=qa, reason="done")
    assert listener.watch_verdicts(min_interval_s=0.0) == 0
    assert live.pk not in live_state_module._MONITORS


@pytest.mark.parametrize("role", [roles.QA_OPERATOR, roles.MANAGER, roles.AUDITOR])
def test_a_live_run_is_reachable_from_the_run_list_and_its_run_and_links_back(
    role, media_root, client
):
    import re

    qa = F.make_user(role=roles.QA_OPERATOR)
    program = F.make_program(duration_s=300.0)
    recording = services.live_run_start(
        device=F.make_device(), bench=program.bench, operator=qa, program=program
    )
    done = services.live_run_start(
        device=F.make_device(), bench=program.bench, operator=qa, program=program
    )
    services.live_chunk_append(
        live=done, seq=0, data=F.simulated_csv(F.simulated_run(program=program)).read()
    )
    done = services.live_run_stop(live=done, user=qa, reason="end")
    assert done.run_id
    client.force_login(F.make_user(role=role))
    listing = client.get("/runs/").content.decode()
    links = set(re.findall(r'href="(/runs/live/\d+/)"', listing))
    assert {f"/runs/live/{recording.pk}/", f"/runs/live/{done.pk}/"} <= links
    assert f'href="/runs/{done.run_id}/"' in listing
    run_page = client.get(f"/runs/{done.run_id}/").content.decode()
    assert f'href="/runs/live/{done.pk}/" data-run-live' in run_page
    live_page = client.get(f"/runs/live/{done.pk}/").content.decode()
    assert f'href="/runs/{done.run_id}/" data-live-bench-run' in live_page
    assert 'href="/runs/" data-live-back' in live_page


def _events(resp) -> list[tuple[str, dict | None]]:
    import json

    text = b"".join(resp.streaming_content).decode()
    out = []
    for block in text.strip().split("\n\n"):
        fields = dict(line.split(": ", 1) for line in block.splitlines())
        out.append(
            (fields.get("event", ""), json.loads(fields["data"]) if "data" in fields else None)
        )
    return out


def test_the_event_stream_sends_the_json_endpoint_s_state_and_ends_once_stopped(
    client, monkeypatch, media_root
):
    from dynerr_web.testing.benchruns.live import views as live_views

    qa = F.make_user(role=roles.QA_OPERATOR)
    program = F.make_program(duration_s=300.0)
    live = services.live_run_start(
        device=F.make_device(), bench=program.bench, operator=qa, program=program
    )
    services.live_chunk_append(
        live=live, seq=0, data=F.simulated_csv(F.simulated_run(program=program)).read()
    )
    assert client.get(f"/runs/live/{live.pk}/events/").status_code == 302  # sign in first
    client.force_login(F.make_user(role=roles.MANAGER))  # a reader
    monkeypatch.setattr(live_views, "SSE_MAX_S", 0.0)  # one state, then the stream ends
    resp = client.get(f"/runs/live/{live.pk}/events/")
    assert resp.status_code == 200 and resp["Content-Type"].startswith("text/event-stream")
    events = _events(resp)
    assert [e for e, _ in events] == ["", "state"]  # retry, then the state
    polled = client.get(f"/runs/live/{live.pk}/state.json").json()
    sent = events[1][1]
    for body in (sent, polled):
        body["live"].pop("computed_in_s")
    assert sent == polled and sent["live"]["sigma_deg"] > 0
    services.live_run_stop(live=live, user=qa, reason="end")
    monkeypatch.setattr(live_views, "SSE_MAX_S", 60.0)
    stopped = _events(client.get(f"/runs/live/{live.pk}/events/"))
    assert [e for e, _ in stopped] == ["", "state", "end"]
    assert stopped[1][1]["state"] == "finished" and "live" not in stopped[1][1]


def _close(resp):
    # As the server closes a response, without request_finished closing the test's connection
    # (Django's test client disconnects close_old_connections around its own requests too).
    from django.core.signals import request_finished
    from django.db import close_old_connections

    request_finished.disconnect(close_old_connections)
    try:
        resp.close()
    finally:
        request_finished.connect(close_old_connections)


def test_event_streams_beyond_the_process_limit_answer_503_and_the_page_polls(
    client, settings, media_root
):
    # Each stream holds a web thread: with the limit reached the next page is told to poll
    # (503 + Retry-After; the page's EventSource then falls back to the state JSON), and a
    # closed stream gives its place back.
    settings.DYNERR_LIVE_SSE_STREAMS = 1
    qa = F.make_user(role=roles.QA_OPERATOR)
    program = F.make_program(duration_s=300.0)
    live = services.live_run_start(
        device=F.make_device(), bench=program.bench, operator=qa, program=program
    )
    client.force_login(F.make_user(role=roles.MANAGER))
    url = f"/runs/live/{live.pk}/events/"
    first = client.get(url)
    assert first.status_code == 200
    busy = client.get(url)
    assert busy.status_code == 503 and busy["Retry-After"] == "30"
    assert client.get(f"/runs/live/{live.pk}/state.json").status_code == 200  # the fallback
    _close(first)
    again = client.get(url)
    assert again.status_code == 200
    _close(again)
    _close(again)  # closed twice, given back once
    settings.DYNERR_LIVE_SSE_STREAMS = 2
    a, b = client.get(url), client.get(url)
    assert (a.status_code, b.status_code) == (200, 200)
    assert client.get(url).status_code == 503
    _close(a)
    _close(b)
