"""Live runs: lines lost in a 1-hour stream, arrival → σ latency, incremental vs full estimate.

Run: ``.venv/bin/python benchmarks/bench_live.py [--quick]``

Everything happens in a scratch folder (a SQLite database migrated there, its own media
folder), removed at the end; nothing touches the configured database.

1. **0 lines lost in a 1-hour stream at 50 Hz.** 180 000 ``$HEHDT`` sentences (one hour at
   50 Hz; 10 minutes with ``--quick``), each in an IEC 61162-450 tag block whose ``c:`` is its
   instant, are sent over loopback UDP (10 sentences a datagram) and TCP (one connection) to
   a :class:`~dynerr_web.testing.benchruns.live.listener.Listener` flushing every 0.25 s into
   two live runs: UDP paced 60× faster than real time (the hour in a minute), TCP as fast as
   the connection goes. Counted: lines
   sent, lines in each run's journal, sentences equal to those sent in order, and the heading
   samples :func:`analysis.readers.read_log` reads back from the finished run's raw log.
2. **Arrival → σ at 100 Hz × 2 channels.** A live run holding 30 minutes of a 100 Hz CSV
   (time, reference, device: 180 000 rows; 5 minutes with ``--quick``) takes 0.1 s chunks in
   real time for 30 s (10 s) through :func:`~dynerr_web.testing.benchruns.live.services.
   live_chunk_append`, while a poller asks its :class:`~...live.state.LiveMonitor` for the
   state every 0.5 s (the live page's poll). For each chunk: the time from its commit to the
   end of the first state that includes it (median, 95th percentile, max; target ≤ 1 s).
3. **Incremental vs full.** On that record: one second of new samples through
   :class:`analysis.incremental.RunningWelch` (``extend`` + ``estimate``) against
   :func:`analysis.spectral.evaluate_pair` of the whole record (best of 3 each), and the ratio.
4. **The hot path of a run streamed as NMEA.** A gyrocompass's NMEA log at 100 Hz (as the
   listener journals it) and its bench's reference CSV: the journal holds 5, then 15, then
   30 minutes of record (3 and 6 with ``--quick``); at each, 20 states each after 0.5 s more
   of both streams (the live page's poll): the median cost of a state
   (:meth:`~...live.state.LiveMonitor.state`: fetch, read of the new lines, pairing,
   estimate, sequential rule) and its ratio to the one at the first mark (it must stay
   flat: ≤ 1.5), against reading and pairing the whole journal
   (:func:`~...live.state.live_samples`, what every state cost before).
"""

from __future__ import annotations

import argparse
import os
import shutil
import socket
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

#: How much faster than real time the hour is sent over UDP (1 h at 60×: a minute).
SPEEDUP = 60.0
#: The live page's poll, s (static/js/liverun.js).
POLL_S = 0.5
SCRATCH = Path(tempfile.mkdtemp(prefix="dynerr-bench-live-"))
os.environ.update(
    {
        "DJANGO_SETTINGS_MODULE": "dynerr_web.settings",
        "DYNERR_ENV": "test",
        "DEBUG": "0",
        "DATABASE_URL": f"sqlite:///{SCRATCH / 'bench.sqlite3'}",
        "MEDIA_ROOT": str(SCRATCH / "media"),
        "CELERY_TASK_ALWAYS_EAGER": "0",
        "CELERY_BROKER_URL": "memory://",
    }
)


def _setup_django():
    import django

    django.setup()
    from django.core.management import call_command

    call_command("migrate", verbosity=0)


def _hdt(value: float) -> str:
    body = f"HEHDT,{value:.2f},T"
    check = 0
    for ch in body.encode():
        check ^= ch
    return f"${body}*{check:02X}"


def _tagged(sentence: str, source: str, c: float, n: int) -> bytes:
    from dynerr_web.testing.benchruns.live.listener import tag_checksum

    body = f"s:{source},c:{c:.3f},n:{n % 999 + 1}".encode()  # the line count, 1…999
    return b"\\" + body + b"*" + tag_checksum(body).encode() + b"\\" + sentence.encode()


def _send_udp(address, sentences, source, fs, t0) -> None:
    """Datagrams of 10 tagged sentences, paced SPEEDUP× faster than real time."""
    udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    began = time.perf_counter()
    for j, i in enumerate(range(0, len(sentences), 10)):
        lines = [
            _tagged(s, source, t0 + (i + k) / fs, i + k)
            for k, s in enumerate(sentences[i : i + 10])
        ]
        udp.sendto(b"UdPbC\x00" + b"\r\n".join(lines) + b"\r\n", address)
        time.sleep(max(0.0, began + (j + 1) * 10 / fs / SPEEDUP - time.perf_counter()))
    udp.close()


def _send_tcp(address, sentences, source, fs, t0) -> None:
    """One connection, 1000 tagged lines a write, as fast as it goes."""
    with socket.create_connection(address) as conn:
        for i in range(0, len(sentences), 1000):
            block = [
                _tagged(s, source, t0 + (i + k) / fs, i + k)
                for k, s in enumerate(sentences[i : i + 1000])
            ]
            conn.sendall(b"\r\n".join(block) + b"\r\n")


def _journal_counts(live, sentences, name: str) -> dict:
    """Lines of the run's journal, equal to those sent in order, and read back."""
    from analysis import readers
    from dynerr_web.testing.benchruns.live import services

    data = services.stream_bytes(live=live)
    journal = data.decode().splitlines()
    same = sum(1 for a, b in zip(journal, sentences, strict=False) if a.split(" ", 1)[1] == b)
    # the journal as the run's raw log holds it, read back by the NMEA reader
    p = SCRATCH / f"{name}.nmea"
    p.write_bytes(data)
    heading = readers.read_log(p).channels["heading"]
    return {
        "journal_lines": len(journal),
        "equal_in_order": same,
        "lost": len(sentences) - len(journal),
        "read_back_samples": int(heading.values.size),
        "read_back_duration_s": round(float(heading.duration_s), 2),
    }


def bench_lossless(minutes: float) -> dict:
    """Section 1."""
    import numpy as np

    from dynerr_web.core import roles
    from dynerr_web.testing.benchruns.live import services
    from dynerr_web.testing.benchruns.live.listener import Listener
    from tests.web import factories as F

    fs, t0 = 50.0, 1.7e9
    n = int(minutes * 60 * fs)
    t = np.arange(n) / fs
    sentences = [_hdt(v) for v in 180.0 + 20.0 * np.sin(2 * np.pi * t / 9.0)]
    user = F.make_user(role=roles.QA_OPERATOR)
    profile, bench = F.make_profile(axis="yaw"), F.make_bench(axis="yaw")
    runs = {
        src: services.live_run_start(
            device=F.make_device(kind="gyrocompass"),
            bench=bench,
            operator=user,
            profile=profile,
            source=src,
        )
        for src in ("UDP001", "TCP001")
    }
    listener = Listener(udp_port=0, tcp_port=0)
    worker = threading.Thread(target=listener.serve_forever, kwargs={"flush_s": 0.25})
    worker.start()
    started = time.perf_counter()
    try:
        tcp = threading.Thread(
            target=_send_tcp, args=(listener.tcp_address, sentences, "TCP001", fs, t0)
        )
        tcp.start()
        _send_udp(listener.udp_address, sentences, "UDP001", fs, t0)
        tcp.join()
        deadline = time.monotonic() + 30
        while listener.counts.received < 2 * n and time.monotonic() < deadline:
            time.sleep(0.05)
        sent_s = time.perf_counter() - started
    finally:
        listener.shutdown()
        worker.join(timeout=60)
    out = {"lines_sent_per_transport": n, "send_s": round(sent_s, 2), **listener.counts.to_dict()}
    for src, live in runs.items():
        out[src] = _journal_counts(live, sentences, src)
        live.refresh_from_db()
        out[src]["run_counts"] = {
            "lines_lost": live.lines_lost,
            "duplicates_dropped": live.duplicates_dropped,
            "lines_reordered": live.lines_reordered,
        }
    return out


def _csv(t, x, y) -> bytes:
    return "".join(f"{a:.2f},{b:.4f},{c:.4f}\n" for a, b, c in zip(t, x, y, strict=True)).encode()


def _prefilled_run(prefill_min: float, fs: float, extra_s: float):
    """A live run holding `prefill_min` minutes of a 100 Hz CSV, and the rest to stream."""
    import numpy as np

    from dynerr_web.core import roles
    from dynerr_web.testing.benchruns.live import services
    from tests.web import factories as F

    total = int((prefill_min * 60 + extra_s) * fs)
    t = np.arange(total) / fs
    rng = np.random.default_rng(1)
    x = 8.0 * np.sin(2 * np.pi * 0.1 * t) + 3.0 * np.sin(2 * np.pi * 0.23 * t)
    y = x + rng.normal(0.0, 0.1, total)
    program = F.make_program(duration_s=300.0)
    user = F.make_user(role=roles.QA_OPERATOR)
    live = services.live_run_start(
        device=F.make_device(), bench=program.bench, operator=user, program=program
    )
    services.live_chunk_append(live=live, seq=0, data=b"time_s,reference_deg,device_deg\n")
    pre = int(prefill_min * 60 * fs)
    seq = 0
    for a in range(0, pre, 30_000):
        seq += 1
        b = min(pre, a + 30_000)
        services.live_chunk_append(live=live, seq=seq, data=_csv(t[a:b], x[a:b], y[a:b]))
    return live, program, (t, x, y), pre, seq


def _stream_and_poll(live, data, start: int, seq: int, fs: float, stream_s: float):
    """Chunks of 0.1 s in real time while a poller asks for the state every POLL_S; returns
    (arrivals [(time, samples through)], states [(time, n, computed_in_s)], first state)."""
    from django.db import connection

    from dynerr_web.testing.benchruns.live import services
    from dynerr_web.testing.benchruns.live.state import LiveMonitor

    t, x, y = data
    mon = LiveMonitor(live)
    first = mon.state()  # the long record read and fed once
    arrivals: list[tuple[float, int]] = []
    states: list[tuple[float, int, float]] = []
    stop = threading.Event()

    def poll():
        while not stop.is_set():
            s = mon.state()
            states.append((time.perf_counter(), s.n, s.computed_in_s))
            stop.wait(POLL_S)
        connection.close()

    poller = threading.Thread(target=poll)
    poller.start()
    step = int(0.1 * fs)
    began = time.perf_counter()
    for k, a in enumerate(range(start, start + int(stream_s * fs), step)):
        seq += 1
        block = _csv(t[a : a + step], x[a : a + step], y[a : a + step])
        services.live_chunk_append(live=live, seq=seq, data=block)
        arrivals.append((time.perf_counter(), a + step))
        time.sleep(max(0.0, began + (k + 1) * 0.1 - time.perf_counter()))
    time.sleep(2 * POLL_S + 0.5)
    stop.set()
    poller.join()
    return arrivals, states, first, mon


def _best(fn, k: int = 3) -> float:
    out = []
    for _ in range(k):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return min(out)


def bench_latency(prefill_min: float, stream_s: float) -> dict:
    """Sections 2 and 3."""
    import copy

    import numpy as np

    from analysis.incremental import RunningWelch
    from analysis.spectral import evaluate_pair
    from dynerr_web.testing.benchruns.live import services
    from dynerr_web.testing.benchruns.live.state import live_samples

    fs = 100.0
    live, program, data, pre, seq = _prefilled_run(prefill_min, fs, stream_s + 5)
    arrivals, states, first, mon = _stream_and_poll(live, data, pre, seq, fs, stream_s)
    lat = []
    for when, n_through in arrivals:
        done = next((s_t for s_t, s_n, _c in states if s_t >= when and s_n >= n_through), None)
        if done is not None:
            lat.append(done - when)
    lat_a = np.array(lat)
    computed = [c for _t, _n, c in states]
    # 3: incremental vs full on the record as it stands
    samples = live_samples(live, {"log": services.stream_bytes(live=live)})
    n, second = len(samples.x), int(fs)
    rw = RunningWelch(float(samples.fs), 4096)
    rw.extend(samples.x[: n - second], samples.y[: n - second])

    def incremental():
        r = copy.deepcopy(rw)
        r.extend(samples.x[n - second :], samples.y[n - second :])
        r.estimate()

    band = (program.profile.band_lo_hz, program.profile.band_hi_hz)
    t_inc = _best(incremental)
    t_full = _best(lambda: evaluate_pair(samples, motion_band=band))
    t_read = _best(lambda: live_samples(live, {"log": services.stream_bytes(live=live)}))
    return {
        "record_samples": n,
        "first_state": {"estimate": first.estimate, "computed_in_s": round(first.computed_in_s, 3)},
        "estimate_while_streaming": mon.state().estimate,
        "chunks_streamed": len(arrivals),
        "chunks_seen": int(lat_a.size),
        "latency_s": {
            "median": round(float(np.median(lat_a)), 3),
            "p95": round(float(np.percentile(lat_a, 95)), 3),
            "max": round(float(lat_a.max()), 3),
        },
        "state_s": {"median": round(float(np.median(computed)), 3), "max": round(max(computed), 3)},
        "estimator_incremental_1s_s": round(t_inc, 5),
        "estimator_full_record_s": round(t_full, 4),
        "estimator_full_over_incremental": round(t_full / t_inc, 1),
        "state_incremental_s_median": round(float(np.median(computed)), 3),
        "state_full_read_and_evaluate_s": round(t_read + t_full, 3),
        "state_full_over_incremental": round((t_read + t_full) / float(np.median(computed)), 1),
    }


def _nmea_streams(minutes: float, fs: float):
    """Lines of a compass's NMEA log (ISO stamp, $HEHDT) and its bench's CSV, per sample."""
    import datetime as dt

    import numpy as np

    n = int(minutes * 60 * fs)
    t = np.arange(n) / fs
    rng = np.random.default_rng(4)
    x = 180.0 + 20.0 * np.sin(2 * np.pi * 0.1 * t) + 5.0 * np.sin(2 * np.pi * 0.23 * t)
    y = x + rng.normal(0.0, 0.2, n)
    t0 = dt.datetime(2025, 3, 1, 10, 0, tzinfo=dt.UTC).timestamp()
    stamps = [
        dt.datetime.fromtimestamp(t0 + v, tz=dt.UTC).strftime("%Y-%m-%dT%H:%M:%S.%fZ") for v in t
    ]
    dev = [f"{s} {_hdt(v % 360.0)}\r\n".encode() for s, v in zip(stamps, y, strict=True)]
    ref = [f"{s},{v % 360.0:.4f}\n".encode() for s, v in zip(stamps, x, strict=True)]
    return dev, ref


def bench_hot_path(marks_min: tuple[float, ...], fs: float = 100.0, states: int = 20) -> dict:
    """Section 4."""
    import numpy as np

    from dynerr_web.core import roles
    from dynerr_web.testing.benchruns.live import services
    from dynerr_web.testing.benchruns.live.models import LiveRun, Stream
    from dynerr_web.testing.benchruns.live.state import LiveMonitor, live_samples
    from tests.web import factories as F

    poll = int(POLL_S * fs)
    total = int(marks_min[-1] * 60 * fs) + (states + 1) * poll
    dev, ref = _nmea_streams(total / fs / 60 + 0.01, fs)
    user = F.make_user(role=roles.QA_OPERATOR)
    profile = F.make_profile(axis="yaw")
    program = F.make_program(profile=profile, duration_s=300.0)
    live = services.live_run_start(
        device=F.make_device(kind="gyrocompass"), bench=program.bench, operator=user,
        program=program,
        decision={"sigma_limit_deg": 2.0, "duration_s": 2 * 60 * marks_min[-1]},
    )  # fmt: skip
    seqs = {Stream.LOG: 0, Stream.BENCH_LOG: 0}

    def send(a: int, b: int) -> None:
        for stream, lines in ((Stream.LOG, dev), (Stream.BENCH_LOG, ref)):
            data = b"".join(lines[a:b])
            if stream == Stream.BENCH_LOG and a == 0:
                data = b"time,reference_deg\n" + data
            services.live_chunk_append(live=live, seq=seqs[stream], data=data, stream=stream)
            seqs[stream] += 1

    mon = LiveMonitor(LiveRun.objects.get(pk=live.pk))
    at = 0
    out: dict = {"fs_hz": fs, "poll_samples": poll, "marks": {}}
    for minutes in marks_min:
        upto = int(minutes * 60 * fs)
        for a in range(at, upto, 15_000):  # the record up to the mark, in big chunks
            send(a, min(upto, a + 15_000))
        at = upto
        mon.state()  # reads what the big chunks brought
        costs = []
        for _ in range(states):
            send(at, at + poll)
            at += poll
            t0 = time.perf_counter()
            st = mon.state()
            costs.append(time.perf_counter() - t0)
        logs = {s: services.stream_bytes(live=live, stream=s) for s in Stream.values}
        t_whole = _best(lambda logs=logs: live_samples(live, logs), k=2)
        out["marks"][f"{minutes:g} min"] = {
            "samples": st.n,
            "estimate": st.estimate,
            "state_median_s": round(float(np.median(costs)), 5),
            "state_max_s": round(float(np.max(costs)), 5),
            "whole_read_and_pair_s": round(t_whole, 4),
        }
    first = next(iter(out["marks"].values()))["state_median_s"]
    for mark in out["marks"].values():
        mark["ratio_to_first"] = round(mark["state_median_s"] / first, 2)
    out["flat"] = all(m["ratio_to_first"] <= 1.5 for m in out["marks"].values())
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--hot-path", action="store_true", help="section 4 only")
    args = ap.parse_args(argv)
    try:
        _setup_django()
        import json

        if args.hot_path:
            hot = bench_hot_path((3.0, 6.0) if args.quick else (5.0, 15.0, 30.0))
            print("4. NMEA hot path:", json.dumps(hot, indent=1))
            return 0 if hot["flat"] else 1

        lossless = bench_lossless(10.0 if args.quick else 60.0)
        print("1. lossless stream:", json.dumps(lossless, indent=1))
        latency = bench_latency(5.0 if args.quick else 30.0, 10.0 if args.quick else 30.0)
        print("2-3. latency and incremental:", json.dumps(latency, indent=1))
        hot = bench_hot_path((3.0, 6.0) if args.quick else (5.0, 15.0, 30.0))
        print("4. NMEA hot path:", json.dumps(hot, indent=1))
        lost = sum(lossless[s]["lost"] for s in ("UDP001", "TCP001"))
        counted = sum(sum(lossless[s]["run_counts"].values()) for s in ("UDP001", "TCP001"))
        # --quick (the CI smoke run) asserts no timing: only that nothing was lost
        ok = (
            lost == 0
            and counted == 0
            and (args.quick or (latency["latency_s"]["max"] <= 1.0 and hot["flat"]))
        )
        print(
            "PASS" if ok else "FAIL",
            f"lost={lost} counted={counted} max_latency={latency['latency_s']['max']} s",
            "state cost ratios "
            + ", ".join(f"{k}: {v['ratio_to_first']}" for k, v in hot["marks"].items()),
        )
        return 0 if ok else 1
    finally:
        shutil.rmtree(SCRATCH, ignore_errors=True)


if __name__ == "__main__":
    raise SystemExit(main())
