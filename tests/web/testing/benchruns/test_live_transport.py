"""What UDP does to a live run's lines, counted from the tag block's line count ``n:``: lost
datagrams (a gap in n), repeats (an n already taken: dropped, the journal holds each line
once) and reordering (put back in order), on loopback, against the list the test sent; the
counts on the run, in its state JSON, on its page and as a finding (English and Russian); a
hole in the record refuses the sequential verdict as the upload's reader refuses the bytes."""

from __future__ import annotations

import itertools
import socket
import time

import numpy as np
import pytest
from django.utils import translation

from analysis.errors import GapError
from analysis.prepare import load_pair
from dynerr_web.core import roles
from dynerr_web.testing.benchruns.live import services
from dynerr_web.testing.benchruns.live.listener import (
    REORDER_S,
    Listener,
    _Sequence,
    parse_tagged,
    tag_checksum,
)
from dynerr_web.testing.benchruns.live.models import LiveRun
from dynerr_web.testing.benchruns.live.state import LiveMonitor, stream_findings
from dynerr_web.testing.benchruns.live.views import state_payload
from tests.web import factories as F

pytestmark = pytest.mark.django_db


@pytest.fixture
def qa():
    return F.make_user(role=roles.QA_OPERATOR)


@pytest.fixture
def live(qa):
    program = F.make_program(duration_s=300.0)
    return services.live_run_start(
        device=F.make_device(), bench=program.bench, operator=qa, program=program, source="GY07"
    )


def _hdt(value: float) -> str:
    body = f"HEHDT,{value:.2f},T"
    check = 0
    for ch in body.encode():
        check ^= ch
    return f"${body}*{check:02X}"


def _tagged(sentence: str, *, source: str, c: float, n: int) -> bytes:
    body = f"s:{source},c:{c:.3f},n:{n}".encode()
    return b"\\" + body + b"*" + tag_checksum(body).encode() + b"\\" + sentence.encode()


def _wait(cond, timeout=10.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.02)
    return False


def _datagrams(count: int, per: int, first_n: int, period: int):
    """`count` datagrams of `per` lines; line k has n = the standard's count from
    `first_n` (1…999 wrapping to 1 for period 999, 0…999 for 1000). Returns
    (datagrams, sentences of each datagram)."""
    grams, sentences = [], []
    k = 0
    for _g in range(count):
        lines, sent = [], []
        for _i in range(per):
            n = (first_n - 1 + k) % 999 + 1 if period == 999 else (first_n + k) % 1000
            s = _hdt(100.0 + 0.01 * k)
            lines.append(_tagged(s, source="GY07", c=1.7e9 + k / 20, n=n))
            sent.append(s)
            k += 1
        grams.append(b"UdPbC\x00" + b"\r\n".join(lines) + b"\r\n")
        sentences.append(sent)
    return grams, sentences


def _journal_sentences(live) -> list[str]:
    return [ln.split(" ", 1)[1] for ln in services.stream_bytes(live=live).decode().splitlines()]


def test_udp_loss_repeat_and_swap_on_loopback_leave_an_exact_journal_and_exact_counts(live):
    # 60 datagrams of 5 lines, n from 990 so that it wraps past 999 to 1 (the standard's count)
    grams, sentences = _datagrams(60, 5, first_n=990, period=999)
    dropped = {7, 31}  # two datagrams lost: 10 lines
    repeated = 12  # sent twice: 5 repeats
    swapped = (40, 41)  # 41 arrives before 40: 5 lines out of order
    order = [g for g in range(60) if g not in dropped]
    i = order.index(swapped[0])
    order[i], order[i + 1] = order[i + 1], order[i]
    order.insert(order.index(repeated) + 3, repeated)
    listener = Listener(udp_port=0)
    listener.start()
    try:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for g in order:
            sock.sendto(grams[g], listener.udp_address)
            time.sleep(0.001)
        sock.close()
        assert _wait(lambda: listener.counts.received >= 5 * len(order))
    finally:
        listener.shutdown()
    listener.flush(final=True)
    expected = [s for g in range(60) if g not in dropped for s in sentences[g]]
    assert _journal_sentences(live) == expected  # each line once, in n order, none invented
    live.refresh_from_db()
    assert live.lines_lost == 10 and listener.counts.lost == 10
    assert live.duplicates_dropped == 5 and listener.counts.duplicates == 5
    assert live.lines_reordered == 5 and listener.counts.reordered == 5
    # where: after the last line of datagram 6 and of datagram 30 (n as the sender wrote it)
    n_of = [(990 - 1 + k) % 999 + 1 for k in range(300)]
    assert [(g["after_n"], g["missing"]) for g in live.losses] == [
        (n_of[7 * 5 - 1], 5),
        (n_of[31 * 5 - 1], 5),
    ]
    assert live.losses[0]["at"] == "2023-11-14T22:13:22.000000Z"  # the line after the gap
    assert listener.counts.stored == len(expected)


def test_a_line_arriving_after_its_gap_was_written_is_dropped_and_stays_lost(live):
    grams, sentences = _datagrams(6, 2, first_n=1, period=999)
    listener = Listener()  # no sockets: the datagrams handed over as the server would
    now = time.time()
    for g in (0, 1, 3, 4):
        listener.take_datagram(grams[g], arrived=now)
    listener.flush()  # 0, 1 written; 3, 4 wait behind the gap
    assert _journal_sentences(live) == sentences[0] + sentences[1]
    time.sleep(REORDER_S + 0.05)
    listener.flush()  # the gap waited long enough: lost
    listener.take_datagram(grams[2], arrived=time.time())  # too late
    listener.take_datagram(grams[5], arrived=time.time())
    listener.flush(final=True)
    assert _journal_sentences(live) == [s for g in (0, 1, 3, 4, 5) for s in sentences[g]]
    live.refresh_from_db()
    assert (live.lines_lost, live.duplicates_dropped, live.lines_reordered) == (2, 0, 0)
    assert listener.counts.late == 2


def test_the_tag_block_line_count_is_read():
    line = _tagged(_hdt(5.0), source="GY07", c=1.7e9, n=412)
    source, n, out, c = parse_tagged(line, arrived=0.0)
    assert (source, n, c) == ("GY07", 412, 1.7e9)
    assert out.endswith(_hdt(5.0).encode() + b"\r\n")
    assert parse_tagged(_hdt(5.0).encode(), arrived=0.0).n is None  # no tag block, no count


def test_the_line_count_unwraps_as_the_standard_and_a_zero_based_sender_count():
    for period, first in ((999, 995), (1000, 0), (1000, 997)):
        seq = _Sequence()
        ns = [(first - 1 + k) % 999 + 1 if period == 999 else (first + k) % 1000 for k in range(40)]
        if period == 1000 and first == 997:
            ns = [997, 998, 999, 0, 1, 2]  # 0 after 999: a count from 0
        for k, n in enumerate(ns):
            assert seq.take(n, f"{k}\n".encode(), 0.0) == "held"
        out = seq.release(0.0)
        assert out == [f"{k}\n".encode() for k in range(len(ns))]
        assert not seq.take_counts()
    unbounded = _Sequence()  # a sender that counts past 999 never wraps
    for n in (1500, 1501, 1503):
        unbounded.take(n, b"x\n", 0.0)
    unbounded.release(0.0, final=True)
    assert unbounded.take_counts().lost == 1


def test_the_state_json_the_page_and_the_findings_state_the_counts(live, qa, client):
    counts = services.StreamCounts(
        lost=12,
        duplicates=3,
        reordered=4,
        gaps=({"source": "GY07", "after_n": 998, "missing": 12, "at": "2025-03-01T10:00:00Z"},),
    )
    services.live_chunk_append(
        live=live, seq=0, data=b"2025-03-01T10:00:00.000000Z " + _hdt(1.0).encode() + b"\r\n",
        counts=counts,
    )  # fmt: skip
    # a resend of the same chunk is stored once and counted once
    services.live_chunk_append(
        live=live, seq=0, data=b"2025-03-01T10:00:00.000000Z " + _hdt(1.0).encode() + b"\r\n",
        counts=counts,
    )  # fmt: skip
    live = LiveRun.objects.get(pk=live.pk)
    assert (live.lines_lost, live.duplicates_dropped, live.lines_reordered) == (12, 3, 4)
    body = state_payload(live)
    assert body["transport"]["lines_lost"] == 12 and body["transport"]["gaps"] == 1
    codes = [f["code"] for f in body["findings"]]
    assert codes == ["stream_lines_lost", "stream_duplicates_dropped", "stream_lines_reordered"]
    assert "12 lines of the stream were lost" in body["findings"][0]["text"]
    assert "n:998" in body["findings"][0]["text"]
    with translation.override("ru"):
        ru = stream_findings(live)
    assert all(r["text"] != e["text"] for r, e in zip(ru, body["findings"], strict=True))
    assert "n:998" in ru[0]["text"] and "12" in ru[0]["text"]
    from rest_framework.test import APIClient

    api = APIClient()
    api.force_authenticate(qa)
    got = api.get(f"/api/v1/live-runs/{live.pk}/").json()
    assert (got["lines_lost"], got["duplicates_dropped"], got["lines_reordered"]) == (12, 3, 4)
    client.force_login(F.make_user(role=roles.MANAGER))
    page = client.get(f"/runs/live/{live.pk}/").content.decode()
    assert 'data-live="lost">12<' in page and 'data-code="stream_lines_lost"' in page


def _csv_with_hole(program, hole_at_s: float, hole_s: float):
    sim = F.simulated_run(program=program)
    data = F.simulated_csv(sim).read().decode().splitlines(keepends=True)
    header, rows = data[0], data[1:]
    kept = [r for r in rows if not hole_at_s <= float(r.split(",")[0]) < hole_at_s + hole_s]
    return (header + "".join(kept)).encode(), len(rows) - len(kept)


def test_a_hole_refuses_the_live_state_and_its_verdict_as_the_reader_refuses_the_bytes(
    live, media_root
):
    program = live.program
    data, missing = _csv_with_hole(program, 150.0, 2.0)
    assert missing == 40
    # the independent truth: the upload's own reading of these bytes refuses the hole
    path = media_root / "hole.csv"
    path.write_bytes(data)
    with pytest.raises(GapError):
        load_pair(path)
    cuts = np.linspace(0, len(data), 6).astype(int)
    for seq, (a, b) in enumerate(itertools.pairwise(cuts)):
        services.live_chunk_append(live=live, seq=seq, data=data[a:b])
    state = LiveMonitor(LiveRun.objects.get(pk=live.pk)).state()
    assert state.estimate == "refused" and state.refusal["code"] == "hole"
    assert state.sequential["certain"] is False
    assert state.sequential["reason"] == "record_refused"
    assert state.sigma_deg is None


def test_a_gap_longer_than_the_counter_s_period_is_counted_by_the_lines_time():
    """2 500 lines (2.5 periods of the 1…999 count) lost at 50 lines/s: the count alone would
    see 502 (2 500 mod 999); the tag's c: tells the periods."""
    seq = _Sequence()
    fs = 50.0
    kept = [k for k in range(6000) if not 3000 <= k < 5500]
    for k in kept:
        seq.take(k % 999 + 1, f"{k}\n".encode(), 0.0, c=1.7e9 + k / fs)
    out = seq.release(0.0, final=True)
    assert out == [f"{k}\n".encode() for k in kept]
    counts = seq.take_counts()
    assert counts.lost == 2500 and counts.duplicates == 0 and len(counts.gaps) == 1
    assert counts.gaps[0]["after_n"] == 2999 % 999 + 1
