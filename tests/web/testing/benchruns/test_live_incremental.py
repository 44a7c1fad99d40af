"""The hot path of a run streamed as NMEA with its bench log: each state reads only the lines
appended since the last one, and a stream fed in random chunk sizes gives, state for state,
the numbers a monitor reading the whole journal at once gives — bit for bit (σ, interval,
ν, mean, the sequential state) — with σ inside the interval the upload's own reading of the
same bytes gives, and the verdict the offline sequential decision gives."""

from __future__ import annotations

import datetime as dt
import itertools
from pathlib import Path

import numpy as np
import pytest

from analysis import simulate
from analysis.prepare import load_pair
from analysis.sequential import decide_sequentially
from analysis.spectral import evaluate_pair
from dynerr_web.core import roles
from dynerr_web.lab.seastates.services import analysis_program
from dynerr_web.testing.benchruns.live import services
from dynerr_web.testing.benchruns.live import state as live_state_module
from dynerr_web.testing.benchruns.live.models import LiveRun, Stream
from dynerr_web.testing.benchruns.live.state import LiveMonitor
from tests.web import factories as F

pytestmark = pytest.mark.django_db

RUN_S = 900.0
T0 = dt.datetime(2025, 3, 1, 10, 0, 0, tzinfo=dt.UTC)


def _hdt(value: float) -> str:
    body = f"HEHDT,{value:.2f},T"
    check = 0
    for ch in body.encode():
        check ^= ch
    return f"${body}*{check:02X}"


def _iso(seconds: float) -> str:
    return (T0 + dt.timedelta(microseconds=round(seconds * 1e6))).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


def _streams(program):
    """A compass on the yaw program: its NMEA log as the listener journals it (3 ms behind
    the bench's instants) and the bench's reference CSV (absolute instants)."""
    sim = simulate.simulate_run(
        analysis_program(program), simulate.make_device("compass"), fs=20.0, seed=5,
        duration_s=RUN_S,
    )  # fmt: skip
    device = "".join(
        f"{_iso(t + 0.003)} {_hdt(y % 360.0)}\r\n" for t, y in zip(sim.t, sim.y, strict=True)
    ).encode()
    bench = ("time,reference_deg\n" + "".join(
        f"{_iso(t)},{x % 360.0:.4f}\n" for t, x in zip(sim.t, sim.x, strict=True)
    )).encode()  # fmt: skip
    return device, bench, sim


def _cuts(rng, data: bytes, n: int) -> list[bytes]:
    cuts = np.sort(rng.choice(np.arange(1, len(data)), n - 1, replace=False))
    edges = [0, *cuts.tolist(), len(data)]
    return [data[a:b] for a, b in itertools.pairwise(edges)]


def _numbers(state) -> tuple:
    seq = dict(state.sequential)
    return (
        state.n,
        state.estimate,
        state.sigma_deg,
        tuple(state.sigma_ci95_deg),
        state.dof_sigma,
        state.mean_deg,
        seq.get("verdict"),
        seq.get("reason"),
        seq.get("look"),
    )


def test_a_stream_in_random_chunks_gives_the_whole_journal_s_states_bit_for_bit(
    monkeypatch, media_root
):
    monkeypatch.setattr(live_state_module, "FULL_SAMPLES", 3000)
    qa = F.make_user(role=roles.QA_OPERATOR)
    program = F.make_program(profile=F.make_profile(axis="yaw"), duration_s=60.0)
    device, bench, sim = _streams(program)
    live = services.live_run_start(
        device=F.make_device(kind="gyrocompass"), bench=program.bench, operator=qa,
        program=program, source="GY09",
        decision={"sigma_limit_deg": 8 * sim.sigma_analytic, "duration_s": RUN_S},
    )  # fmt: skip
    assert live.heading
    rng = np.random.default_rng(2026)
    pieces = {Stream.LOG: _cuts(rng, device, 60), Stream.BENCH_LOG: _cuts(rng, bench, 45)}
    sent = dict.fromkeys(pieces, 0)
    mon = LiveMonitor(LiveRun.objects.get(pk=live.pk))
    compared, estimates, verdicts = 0, set(), []
    step = 0
    while any(sent[s] < len(pieces[s]) for s in pieces):
        # the streams arrive unevenly: one or the other, at random
        stream = rng.choice([s for s in pieces if sent[s] < len(pieces[s])])
        services.live_chunk_append(
            live=live, seq=sent[stream], data=pieces[stream][sent[stream]], stream=stream
        )
        sent[stream] += 1
        step += 1
        inc = mon.state()
        estimates.add(inc.estimate)
        verdicts.append(inc.sequential["verdict"])
        if step % 9 == 0 or all(sent[s] == len(pieces[s]) for s in pieces):
            whole = LiveMonitor(LiveRun.objects.get(pk=live.pk)).state()  # from scratch
            assert _numbers(inc) == _numbers(whole), step
            compared += 1
    assert compared >= 10 and {"full", "incremental"} <= estimates
    last = mon.state()
    assert last.estimate == "incremental" and last.n > 17_000
    # the independent truth: the upload's reading and spline pairing of the same bytes
    (media_root / "dev.nmea").write_bytes(device)
    (media_root / "bench.csv").write_bytes(bench)
    pair = load_pair(media_root / "dev.nmea", media_root / "bench.csv", heading=True)
    band = (program.profile.band_lo_hz, program.profile.band_hi_hz)
    ev = evaluate_pair(pair, heading=True, motion_band=band)
    lo, hi = ev.sigma_ci95
    assert lo <= last.sigma_deg <= hi
    assert abs(last.n - pair.x.size) <= 2
    # and the sequential rule, certain early, decides as the offline decision on that pair
    d = live.decision
    offline = decide_sequentially(
        pair.x, pair.y, pair.fs, k=d["k"], sigma_limit=d["sigma_limit_deg"],
        mean_limit=d["mean_limit_deg"], rule=d["rule"], looks=tuple(d["design"]["looks_s"]),
        min_duration_s=d["design"]["min_duration_s"], min_dof=d["design"]["min_dof"],
        evaluate_options={"heading": True, "motion_band": band},
    )  # fmt: skip
    assert offline.verdict == "pass" and verdicts[-1] == "pass"
    assert last.sequential["look"]["t_s"] == pytest.approx(offline.stop_s)


def test_each_state_reads_only_the_new_lines(monkeypatch):
    """Counted, not timed: the bytes each state hands the reader are the bytes appended
    since the last one (and a CSV block's header line)."""
    monkeypatch.setattr(live_state_module, "FULL_SAMPLES", 500)
    qa = F.make_user(role=roles.QA_OPERATOR)
    program = F.make_program(profile=F.make_profile(axis="yaw"), duration_s=60.0)
    device, bench, _sim = _streams(program)
    live = services.live_run_start(
        device=F.make_device(kind="gyrocompass"), bench=program.bench, operator=qa,
        program=program,
    )  # fmt: skip
    read: list[int] = []
    real = live_state_module.readers.read_log

    def counting(path, **kw):
        read.append(path.stat().st_size)
        return real(path, **kw)

    monkeypatch.setattr(live_state_module.readers, "read_log", counting)
    monkeypatch.setattr(live_state_module, "read_pair", _no_whole_read_after(500))
    mon = LiveMonitor(LiveRun.objects.get(pk=live.pk))
    d_lines, b_lines = device.splitlines(keepends=True), bench.splitlines(keepends=True)
    header = b_lines[0]
    services.live_chunk_append(live=live, seq=0, data=b"".join(d_lines[:2000]))
    services.live_chunk_append(
        live=live, seq=0, data=b"".join(b_lines[:2001]), stream=Stream.BENCH_LOG
    )
    assert mon.state().estimate == "incremental"
    for k in range(1, 6):
        read.clear()
        new_d = b"".join(d_lines[2000 + 100 * (k - 1) : 2000 + 100 * k])
        new_b = b"".join(b_lines[2001 + 100 * (k - 1) : 2001 + 100 * k])
        services.live_chunk_append(live=live, seq=k, data=new_d)
        services.live_chunk_append(live=live, seq=k, data=new_b, stream=Stream.BENCH_LOG)
        assert mon.state().estimate == "incremental"
        assert sorted(read) == sorted([len(new_d), len(header) + len(new_b)])


def _no_whole_read_after(limit):
    from dynerr_web.testing.benchruns.live.state import read_pair as real

    def guarded(log, bench, **kw):
        n = Path(log).read_bytes().count(b"\n")
        assert n <= 2 * limit + 10, "the whole journal was read again"
        return real(log, bench, **kw)

    return guarded
