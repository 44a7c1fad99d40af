"""Live runs: the journal (idempotent on seq, refusals), the HTTP append API with resume, UDP
and TCP on loopback, roles, the stop, and offline == live bit for bit."""

from __future__ import annotations

import hashlib
import itertools
import socket
import time

import numpy as np
import pytest
from django.core.exceptions import PermissionDenied, ValidationError
from rest_framework.test import APIClient

from analysis import readers
from analysis.prepare import load_pair
from analysis.spectral import evaluate_pair
from dynerr_web.core import roles
from dynerr_web.core.events import Event
from dynerr_web.testing.benchruns import services as run_services
from dynerr_web.testing.benchruns.live import services
from dynerr_web.testing.benchruns.live.listener import Listener, parse_line, tag_checksum
from dynerr_web.testing.benchruns.live.models import LiveChunk, LiveRun, LiveState
from dynerr_web.testing.benchruns.live.state import LiveMonitor, live_samples, live_state
from dynerr_web.testing.benchruns.models import AnalysisResult
from tests.web import factories as F

pytestmark = pytest.mark.django_db


@pytest.fixture
def program():
    return F.make_program(duration_s=300.0)


@pytest.fixture
def qa():
    return F.make_user(role=roles.QA_OPERATOR)


@pytest.fixture
def live(program, qa):
    return services.live_run_start(
        device=F.make_device(), bench=program.bench, operator=qa, program=program, source="GY01"
    )


def _csv_chunks(program, n_chunks: int):
    """The simulated run's CSV cut into `n_chunks` pieces at arbitrary bytes (not lines)."""
    sim = F.simulated_run(program=program)
    data = F.simulated_csv(sim).read()
    cuts = np.linspace(0, len(data), n_chunks + 1).astype(int)
    return data, [data[a:b] for a, b in itertools.pairwise(cuts)], sim


def test_the_journal_takes_the_next_seq_acknowledges_a_resend_and_refuses_a_gap(live):
    r0 = services.live_chunk_append(live=live, seq=0, data=b"time_s,reference_deg,device_deg\n")
    assert (r0.seq, r0.duplicate, r0.next_seq) == (0, False, 1)
    again = services.live_chunk_append(live=live, seq=0, data=b"time_s,reference_deg,device_deg\n")
    assert again.duplicate and again.next_seq == 1
    assert LiveChunk.objects.filter(live=live).count() == 1
    with pytest.raises(ValidationError) as gap:
        services.live_chunk_append(live=live, seq=2, data=b"0.0,1,1\n")
    assert gap.value.code == "seq_gap" and gap.value.live_params["expected_seq"] == 1
    with pytest.raises(ValidationError) as conflict:
        services.live_chunk_append(live=live, seq=0, data=b"other bytes\n")
    assert conflict.value.code == "seq_conflict"
    with pytest.raises(ValidationError) as empty:
        services.live_chunk_append(live=live, seq=1, data=b"")
    assert empty.value.code == "empty_chunk"
    assert (
        LiveChunk.objects.get(live=live, seq=0).sha256
        == hashlib.sha256(b"time_s,reference_deg,device_deg\n").hexdigest()
    )


def test_chunks_are_append_only(live):
    services.live_chunk_append(live=live, seq=0, data=b"abc\n")
    chunk = LiveChunk.objects.get(live=live)
    chunk.data = b"xyz\n"
    with pytest.raises(ValidationError):
        chunk.save()
    with pytest.raises(ValidationError):
        chunk.delete()
    with pytest.raises(ValidationError):
        LiveChunk.objects.filter(live=live).update(data=b"x")


def test_only_operators_and_leads_feed_and_stop_a_live_run(live):
    manager = F.make_user(role=roles.MANAGER)
    with pytest.raises(PermissionDenied):
        services.live_chunk_append(live=live, seq=0, data=b"a\n", user=manager)
    with pytest.raises(PermissionDenied):
        services.live_run_stop(live=live, user=manager)
    lead = F.make_user(role=roles.QA_LEAD)
    assert services.live_chunk_append(live=live, seq=0, data=b"a\n", user=lead).seq == 0
    api = APIClient()
    api.force_authenticate(manager)
    resp = api.post(
        f"/api/v1/live-runs/{live.pk}/samples/?seq=1", b"b\n", content_type="text/plain"
    )
    assert resp.status_code == 403


def test_http_append_resumes_after_a_drop_without_loss_or_duplicates(live, qa, program, media_root):
    data, chunks, _sim = _csv_chunks(program, 12)
    api = APIClient()
    api.force_authenticate(qa)
    url = f"/api/v1/live-runs/{live.pk}/samples/"
    for seq, chunk in enumerate(chunks):
        resp = api.post(f"{url}?seq={seq}", chunk, content_type="application/octet-stream")
        assert resp.status_code == 201, resp.content
        if seq == 5:  # the acknowledgement was lost: the sender resends the same chunk
            again = api.post(f"{url}?seq={seq}", chunk, content_type="application/octet-stream")
            assert again.status_code == 200 and again.json()["duplicate"] is True
            assert again.json()["next_seq"] == 6
    gap = api.post(f"{url}?seq=20", b"x\n", content_type="application/octet-stream")
    assert gap.status_code == 409
    assert gap.json()["code"] == "seq_gap" and gap.json()["expected_seq"] == len(chunks)
    assert services.stream_bytes(live=live) == data  # no loss, no duplicate, byte for byte
    state = api.get(f"/api/v1/live-runs/{live.pk}/state/").json()
    assert state["state"] == "recording" and state["live"]["n"] > 0
    assert state["live"]["sequential"]["verdict"] == "continue"
    stopped = api.post(f"/api/v1/live-runs/{live.pk}/stop/", {"reason": "end"}, format="json")
    assert stopped.status_code == 200 and stopped.json()["state"] == "finished"
    late = api.post(f"{url}?seq={len(chunks)}", b"x\n", content_type="application/octet-stream")
    assert late.status_code == 409 and late.json()["code"] == "not_recording"


def test_offline_recompute_of_the_stored_log_equals_the_live_state_bit_for_bit(
    live, qa, program, media_root
):
    data, chunks, sim = _csv_chunks(program, 7)
    for seq, chunk in enumerate(chunks):
        services.live_chunk_append(live=live, seq=seq, data=chunk)
    last = LiveMonitor(LiveRun.objects.get(pk=live.pk)).state()
    finished = services.live_run_stop(live=live, user=qa, reason="program over")
    assert finished.state == LiveState.FINISHED
    run = finished.run
    raw = run.raw_files.get()
    assert raw.sha256 == hashlib.sha256(data).hexdigest() and raw.size == len(data)
    run_services.bench_run_analyse(run_id=run.pk)
    result = AnalysisResult.objects.get(run=run)
    # offline: the stored bytes read and evaluated by the analysis package alone
    with raw.file.open("rb") as fh:
        stored = fh.read()
    assert stored == data
    path = media_root / "offline.csv"
    path.write_bytes(stored)
    profile = program.profile
    ev = evaluate_pair(
        load_pair(readers.read_log(path)), motion_band=(profile.band_lo_hz, profile.band_hi_hz)
    )
    assert last.estimate == "full"
    assert result.sigma_deg == ev.sigma == last.sigma_deg
    assert (result.sigma_ci_low_deg, result.sigma_ci_high_deg) == tuple(ev.sigma_ci95)
    assert tuple(last.sigma_ci95_deg) == tuple(ev.sigma_ci95)
    assert result.summary["dof_sigma"] == ev.dof_sigma == last.dof_sigma
    # and the physics: σ within the interval of the simulator's analytic σ
    lo, hi = ev.sigma_ci95
    assert lo <= sim.sigma_analytic * 1.05 and hi >= sim.sigma_analytic * 0.95
    assert last.motion is not None and last.motion["status"] == result.motion_check["status"]


def test_the_live_state_grows_and_waits_for_enough_samples(live, program):
    _data, chunks, _sim = _csv_chunks(program, 50)
    services.live_chunk_append(live=live, seq=0, data=chunks[0])
    mon = LiveMonitor(live)
    first = mon.state()
    assert first.estimate == "waiting" and first.sequential["reason"] == "no_tolerance"
    for seq, chunk in enumerate(chunks[1:25], start=1):
        services.live_chunk_append(live=live, seq=seq, data=chunk)
    half = mon.state()
    for seq, chunk in enumerate(chunks[25:], start=25):
        services.live_chunk_append(live=live, seq=seq, data=chunk)
    full = mon.state()
    assert 0 < half.n < full.n
    assert full.estimate == "full" and len(full.psd["f_hz"]) > 10


def test_a_stop_with_nothing_received_is_refused_and_kept(live, qa):
    out = services.live_run_stop(live=live, user=qa)
    assert out.state == LiveState.REFUSED and out.error


def test_the_verdict_certain_event_is_sent_once(live, django_capture_on_commit_callbacks):
    from dynerr_web.core.events import event_committed

    seen = []

    def _rx(sender, event, pk, **kw):
        seen.append((event, pk))

    event_committed.connect(_rx)
    try:
        with django_capture_on_commit_callbacks(execute=True):
            assert services.live_run_record_verdict(live=live, verdict="pass")
            assert not services.live_run_record_verdict(live=live, verdict="fail")
    finally:
        event_committed.disconnect(_rx)
    assert seen == [(Event.RUN_VERDICT_CERTAIN, live.pk)]
    kind, payload = LiveRun.objects.get(pk=live.pk).event_payload()
    assert kind == "live_run" and payload["verdict"] == "pass"


# ---- the listener ----------------------------------------------------------------------------


def _tagged(sentence: str, *, source: str, c: float, n: int) -> bytes:
    body = f"s:{source},c:{c:.3f},n:{n}".encode()
    return b"\\" + body + b"*" + tag_checksum(body).encode() + b"\\" + sentence.encode()


def _hdt(value: float) -> str:
    body = f"HEHDT,{value:.2f},T"
    check = 0
    for ch in body.encode():
        check ^= ch
    return f"${body}*{check:02X}"


def test_a_tag_block_with_a_bad_checksum_is_not_taken():
    good = _tagged(_hdt(10.0), source="GY01", c=1.7e9, n=1)
    source, line = parse_line(good, arrived=0.0)
    assert source == "GY01" and line.endswith(_hdt(10.0).encode() + b"\r\n")
    assert line.startswith(b"2023-11-14T22:13:20.000000Z ")
    check = tag_checksum(b"s:GY01,c:1700000000.000,n:1").encode()
    wrong = f"{(int(check, 16) ^ 0x5A):02X}".encode()
    bad = good.replace(b"*" + check + b"\\", b"*" + wrong + b"\\", 1)
    assert bad != good
    assert parse_line(bad, arrived=0.0) == (None, None)


def _wait(cond, timeout=10.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.02)
    return False


def test_udp_datagrams_on_loopback_reach_the_journal(live):
    listener = Listener(udp_port=0)
    listener.start()
    try:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sent = [_hdt(100 + 0.1 * k) for k in range(200)]
        for k, s in enumerate(sent):
            datagram = b"UdPbC\x00" + _tagged(s, source="GY01", c=1.7e9 + k / 20, n=k) + b"\r\n"
            sock.sendto(datagram, listener.udp_address)
        sock.sendto(
            b"UdPbC\x00" + _tagged(_hdt(1.0), source="NOBODY", c=1.7e9, n=1), listener.udp_address
        )
        sock.close()
        assert _wait(lambda: listener.counts.received >= 201)
    finally:
        listener.shutdown()
    listener.flush()
    assert listener.counts.stored == 200 and listener.counts.unrouted == 1
    journal = services.stream_bytes(live=live).decode().splitlines()
    assert [line.split(" ", 1)[1] for line in journal] == sent
    rec = readers.read_log(_write(journal))
    assert rec.channels["heading"].values.size == 200


def _write(lines):
    import tempfile
    from pathlib import Path

    p = Path(tempfile.mkdtemp()) / "live.nmea"
    p.write_text("\r\n".join(lines) + "\r\n")
    return p


def test_tcp_lines_on_loopback_keep_their_order_and_a_cut_line_is_not_taken(live):
    listener = Listener(tcp_port=0, default_source="GY01")
    listener.start()
    try:
        sent = [f"2025-03-01T10:00:{k / 10:06.3f}Z {_hdt(50 + k)}" for k in range(100)]
        with socket.create_connection(listener.tcp_address) as conn:
            conn.sendall(("\r\n".join(sent) + "\r\n").encode())
            conn.sendall(b"2025-03-01T10:00:59.000Z $HEHDT,1")  # dropped inside a line
        assert _wait(lambda: listener.counts.received >= 100)
        time.sleep(0.2)
    finally:
        listener.shutdown()
    listener.flush()
    journal = services.stream_bytes(live=live).decode().splitlines()
    assert journal == sent
    assert listener.counts.stored == 100


# ---- the page, the incremental estimate ------------------------------------------------------


def test_the_page_shows_the_state_and_an_operator_stops_the_run_audited(live, qa, program, client):
    from dynerr_web.core.models import AuditEntry

    _data, chunks, _sim = _csv_chunks(program, 5)
    for seq, chunk in enumerate(chunks):
        services.live_chunk_append(live=live, seq=seq, data=chunk)
    manager = F.make_user(role=roles.MANAGER)
    client.force_login(manager)
    page = client.get(f"/runs/live/{live.pk}/")
    assert page.status_code == 200 and b"data-live-url" in page.content
    assert b"data-live-stop" not in page.content  # a manager reads, never stops
    assert client.post(f"/runs/live/{live.pk}/stop/").status_code == 403
    body = client.get(f"/runs/live/{live.pk}/state.json").json()
    assert body["live"]["estimate"] == "full" and body["live"]["sigma_deg"] > 0
    lo, hi = body["live"]["sigma_ci95_deg"]
    assert lo < body["live"]["sigma_deg"] < hi
    client.force_login(qa)
    assert b"data-live-stop" in client.get(f"/runs/live/{live.pk}/").content
    resp = client.post(f"/runs/live/{live.pk}/stop/", {"reason": "operator stop"})
    assert resp.status_code == 302
    live.refresh_from_db()
    assert live.state == LiveState.FINISHED and live.stopped_by == qa
    entry = AuditEntry.objects.filter(model="benchruns.liverun", object_pk=str(live.pk)).last()
    assert entry.reason == "operator stop" and entry.actor_id == qa.pk


def test_beyond_the_full_limit_the_running_estimate_agrees_with_the_full_one(
    live, program, monkeypatch
):
    from dynerr_web.testing.benchruns.live import state as live_state_module

    _data, chunks, _sim = _csv_chunks(program, 10)
    for seq, chunk in enumerate(chunks):
        services.live_chunk_append(live=live, seq=seq, data=chunk)
    full = LiveMonitor(live).state()
    monkeypatch.setattr(live_state_module, "FULL_SAMPLES", 1000)
    mon = LiveMonitor(live)
    inc = mon.state()
    assert full.estimate == "full" and inc.estimate == "incremental" and inc.n == full.n
    # two estimators of one record: the running Welch σ inside the full estimate's interval
    lo, hi = full.sigma_ci95_deg
    assert lo <= inc.sigma_deg <= hi
    assert inc.sigma_ci95_deg[0] < inc.sigma_deg < inc.sigma_ci95_deg[1]
    samples = live_samples(live, {"log": services.stream_bytes(live=live)})
    again = live_state(live, samples, monitor=mon)  # nothing new: no sample fed twice
    assert again.sigma_deg == inc.sigma_deg


def test_a_long_csv_record_grows_by_its_new_lines_as_the_whole_read_gives_them(
    live, program, monkeypatch
):
    from dynerr_web.testing.benchruns.live import state as live_state_module

    monkeypatch.setattr(live_state_module, "FULL_SAMPLES", 1000)
    _data, chunks, _sim = _csv_chunks(program, 12)
    mon = LiveMonitor(live)
    for seq, chunk in enumerate(chunks):
        services.live_chunk_append(live=live, seq=seq, data=chunk)
        if seq in (5, 8, 11):
            mon.state()
    grown = mon._samples()  # the record read block by block since chunk 5
    whole = live_samples(live, {"log": services.stream_bytes(live=live)})
    assert mon._tail is not None
    np.testing.assert_array_equal(grown.x, whole.x)
    np.testing.assert_array_equal(grown.y, whole.y)
    assert grown.fs == whole.fs


def test_a_line_cut_by_the_stop_stays_in_the_journal_but_not_in_the_log(
    live, qa, program, media_root
):
    data, chunks, _sim = _csv_chunks(program, 4)
    partial = b"299.95,1.2"  # a line still arriving
    for seq, chunk in enumerate([*chunks, partial]):
        services.live_chunk_append(live=live, seq=seq, data=chunk)
    out = services.live_run_stop(live=live, user=qa)
    assert out.state == LiveState.FINISHED and out.cut_bytes == len(partial)
    raw = out.run.raw_files.get()
    with raw.file.open("rb") as fh:
        assert fh.read() == data
    assert services.stream_bytes(live=live) == data + partial
