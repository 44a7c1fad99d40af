"""From bytes to result: a bench run through the API, and a 100 MB NMEA upload through gunicorn.

Run: ``.venv/bin/python benchmarks/bench_upload.py [--quick] [--skip-gunicorn] [--nmea-mb 100]``

Everything happens in a scratch folder (a SQLite database migrated there, its own media
folder), removed at the end; nothing touches the configured database.

1. **API to result.** The 900 000-row bench CSV of ``bench_readers.py`` (``t,x,y`` at 1 kHz,
   23 MB; 90 000 rows with ``--quick``) is posted to ``POST /api/v1/bench-runs/`` with a token
   (Django's test client, in process) and the worker's task is then run in process
   (:func:`dynerr_web.testing.benchruns.tasks` ``analyse_run``, what a Celery worker calls). It
   prints the time to accept (the request: spool, hash, read and align, store the raw file and its
   parsed record), the worker's time (load the parsed record, evaluate, store the result), the
   total, and the total as a ratio to ``pandas.read_csv`` of the same file (best of 3). A first
   request warms the process up (a server imports its URLconf once, not per upload). Target on the
   lab machine: ≤ 15×.
2. **100 MB NMEA through gunicorn.** gunicorn is started with ``deploy/gunicorn.conf.py`` on a
   free loopback port (one worker, the scratch database, tasks not run in the request), and a
   bench run is posted whose bench log is a ~100 MB NMEA file (``$HEHDT`` at 20 Hz after an
   ISO-8601 prefix, about 28 hours) and whose device log is a 4 Hz CSV of the same hours. The
   body is streamed from disk. It prints the time to ``201 Created`` against the configured
   gunicorn timeout and stops gunicorn (by its PID) whatever happens; a 10 MB file with
   ``--quick``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

SCRATCH = Path(tempfile.mkdtemp(prefix="dynerr-bench-upload-"))
ENV = {
    "DJANGO_SETTINGS_MODULE": "dynerr_web.settings",
    "DYNERR_ENV": "test",
    "DEBUG": "0",
    "DATABASE_URL": f"sqlite:///{SCRATCH / 'bench.sqlite3'}",
    "MEDIA_ROOT": str(SCRATCH / "media"),
    "CELERY_TASK_ALWAYS_EAGER": "0",  # the request only accepts; the worker is run below
    "CELERY_BROKER_URL": "memory://",
}
os.environ.update(ENV)


def _setup_django():
    import django

    django.setup()
    from django.core.management import call_command

    call_command("migrate", verbosity=0)


# --- files -----------------------------------------------------------------------------------


def write_nmea_pair(folder: Path, megabytes: float) -> tuple[Path, Path]:
    """A ~`megabytes` MB bench log ($HEHDT at 20 Hz after an ISO prefix) and a 4 Hz device
    CSV (ISO timestamps, heading) of the same span; deterministic content."""
    import numpy as np

    line_bytes = len("2014-08-01T00:00:00.000000Z $HEHDT,180.00,T*00\n")
    n = int(megabytes * 1e6 / line_bytes)
    fs = 20.0
    t = np.arange(n) / fs
    heading = 180.0 + 20.0 * np.sin(2 * np.pi * t / 9.0) + 5.0 * np.sin(2 * np.pi * t / 31.0)
    base = np.datetime64("2014-08-01T00:00:00", "us")
    stamps = np.datetime_as_string(base + (t * 1e6).astype("timedelta64[us]"), unit="us")
    checksums: dict[str, str] = {}
    bench = folder / "bench-hdt.nmea"
    with bench.open("w", encoding="ascii") as fh:
        for s, h in zip(stamps, np.round(heading, 2), strict=True):
            body = f"HEHDT,{h:06.2f},T"
            c = checksums.get(body)
            if c is None:
                x = 0
                for b in body.encode():
                    x ^= b
                c = checksums[body] = f"{x:02X}"
            fh.write(f"{s}Z ${body}*{c}\n")
    rng = np.random.default_rng(5)
    k = np.arange(0, n, int(fs) // 4)  # the device at 4 Hz, on the bench's instants
    dev = heading[k] + 0.3 + rng.normal(0.0, 0.2, k.size)
    device = folder / "device-4hz.csv"
    with device.open("w", encoding="ascii") as fh:
        fh.write("timestamp,heading\n")
        for s, h in zip(stamps[k], dev, strict=True):
            fh.write(f"{s}Z,{h:.3f}\n")
    return bench, device


# --- 1. API to result ------------------------------------------------------------------------


def bench_api(rows: int, folder: Path) -> dict:
    import pandas as pd
    from bench_readers import write_file
    from django.test import Client
    from rest_framework.authtoken.models import Token

    from dynerr_web.core import roles
    from dynerr_web.testing.benchruns.models import BenchRun
    from dynerr_web.testing.benchruns.tasks import analyse_run
    from tests.web import factories as F

    path = write_file("csv-comma", rows, folder)
    best_csv = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        pd.read_csv(path)
        best_csv = min(best_csv, time.perf_counter() - t0)

    program = F.make_program(duration_s=300)
    device = F.make_device()
    user = F.make_user(role=roles.QA_OPERATOR)
    token = Token.objects.create(user=user).key
    client = Client(HTTP_AUTHORIZATION=f"Token {token}")
    # a running server has imported its URLconf and views (seconds, once per process): a
    # first request does that here, outside the timing
    client.get("/api/v1/bench-runs/")
    with path.open("rb") as fh:
        t0 = time.perf_counter()
        resp = client.post(
            "/api/v1/bench-runs/",
            {
                "device": device.serial,
                "bench": program.bench.code,
                "program": program.code,
                "method": "spectral",
                "log": fh,
            },
        )
        t_accept = time.perf_counter() - t0
    if resp.status_code != 201:
        raise SystemExit(f"upload refused: {resp.status_code} {resp.content[:500]!r}")
    run_id = resp.json()["id"]
    t0 = time.perf_counter()
    analyse_run(run_id)
    t_worker = time.perf_counter() - t0
    detail = client.get(f"/api/v1/bench-runs/{run_id}/").json()
    run = BenchRun.objects.get(pk=run_id)
    if detail["status"] != "done":
        raise SystemExit(f"run {run_id} is {detail['status']}: {run.error}")
    raw = run.raw_files.get()
    return {
        "rows": rows,
        "mb": path.stat().st_size / 1e6,
        "read_csv_s": best_csv,
        "accept_s": t_accept,
        "worker_s": t_worker,
        "total_s": t_accept + t_worker,
        "ratio": (t_accept + t_worker) / best_csv,
        "sigma_deg": detail["result"]["sigma_deg"],
        "parsed_cache": "parsed" in raw.summary,
    }


# --- 2. 100 MB NMEA through gunicorn ---------------------------------------------------------


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _multipart(fields: dict, files: dict) -> tuple[str, list, int]:
    """A multipart body as parts (bytes, or a path streamed from disk) and its length."""
    boundary = uuid.uuid4().hex
    parts: list = []
    for name, value in fields.items():
        parts.append(
            f'--{boundary}\r\nContent-Disposition: form-data; name="{name}"\r\n\r\n'
            f"{value}\r\n".encode()
        )
    for name, path in files.items():
        parts.append(
            f'--{boundary}\r\nContent-Disposition: form-data; name="{name}"; '
            f'filename="{path.name}"\r\nContent-Type: text/plain\r\n\r\n'.encode()
        )
        parts.append(path)
        parts.append(b"\r\n")
    parts.append(f"--{boundary}--\r\n".encode())
    size = sum(p.stat().st_size if isinstance(p, Path) else len(p) for p in parts)
    return boundary, parts, size


def _post_streaming(
    port: int, url: str, token: str, fields: dict, files: dict, timeout: float
) -> tuple[int, bytes]:
    import http.client

    boundary, parts, size = _multipart(fields, files)
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    conn.putrequest("POST", url)
    conn.putheader("Authorization", f"Token {token}")
    conn.putheader("Content-Type", f"multipart/form-data; boundary={boundary}")
    conn.putheader("Content-Length", str(size))
    conn.endheaders()
    for p in parts:
        if isinstance(p, Path):
            with p.open("rb") as fh:
                while chunk := fh.read(1 << 20):
                    conn.send(chunk)
        else:
            conn.send(p)
    resp = conn.getresponse()
    body = resp.read()
    conn.close()
    return resp.status, body


def _children_peak_mb(pid: int) -> float | None:
    """Peak resident memory (VmHWM) of the gunicorn worker(s) under master `pid`, MB."""
    try:
        kids = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
        peaks = []
        for kid in kids:
            for line in Path(f"/proc/{kid}/status").read_text().splitlines():
                if line.startswith("VmHWM:"):
                    peaks.append(int(line.split()[1]) / 1024.0)
        return max(peaks) if peaks else None
    except OSError:
        return None


def bench_gunicorn(megabytes: float, folder: Path) -> dict:
    from rest_framework.authtoken.models import Token

    from dynerr_web.core import roles
    from tests.web import factories as F

    bench_log, device_log = write_nmea_pair(folder, megabytes)
    profile = F.make_profile(axis="yaw")
    bench = F.make_bench(axis="yaw")
    device = F.make_device(kind="gyrocompass")
    user = F.make_user(role=roles.QA_OPERATOR)
    token = Token.objects.create(user=user).key

    port = _free_port()
    conf = ROOT / "deploy" / "gunicorn.conf.py"
    timeout_s = 300
    env = dict(
        os.environ,
        **ENV,
        GUNICORN_BIND=f"127.0.0.1:{port}",
        GUNICORN_WORKERS="1",
        GUNICORN_THREADS="2",
        GUNICORN_TIMEOUT=str(timeout_s),
    )
    log = (folder / "gunicorn.log").open("wb")
    proc = subprocess.Popen(
        [
            str(Path(sys.executable).with_name("gunicorn")),
            "-c",
            str(conf),
            "dynerr_web.wsgi:application",
        ],
        cwd=ROOT,
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                if proc.poll() is not None or time.monotonic() > deadline:
                    raise SystemExit(
                        "gunicorn did not start; see its log:\n"
                        + (folder / "gunicorn.log").read_text()[-2000:]
                    ) from None
                time.sleep(0.3)
        t0 = time.perf_counter()
        status, body = _post_streaming(
            port,
            "/api/v1/bench-runs/",
            token,
            {
                "device": device.serial,
                "bench": bench.code,
                "profile": profile.pk,
                "method": "spectral",
            },
            {"log": device_log, "bench_log": bench_log},
            timeout=timeout_s + 30,
        )
        elapsed = time.perf_counter() - t0
        peak_mb = _children_peak_mb(proc.pid)
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.close()
    out = {
        "mb": bench_log.stat().st_size / 1e6,
        "status": status,
        "accept_s": elapsed,
        "timeout_s": timeout_s,
        "worker_peak_mb": peak_mb,
    }
    if status != 201:
        out["body"] = body[:500].decode(errors="replace")
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--quick", action="store_true", help="90 000 CSV rows and a 10 MB NMEA file (CI smoke run)"
    )
    p.add_argument("--rows", type=int, help="CSV rows (default 900 000)")
    p.add_argument("--nmea-mb", type=float, help="size of the NMEA bench log, MB (default 100)")
    p.add_argument("--skip-gunicorn", action="store_true", help="only the API to result part")
    p.add_argument("--json", action="store_true", help="print the numbers as JSON")
    args = p.parse_args(argv)
    rows = args.rows or (90_000 if args.quick else 900_000)
    mb = args.nmea_mb or (10.0 if args.quick else 100.0)
    try:
        _setup_django()
        folder = SCRATCH / "files"
        folder.mkdir()
        api = bench_api(rows, folder)
        print(
            f"API {api['rows']} rows ({api['mb']:.1f} MB): accepted in {api['accept_s']:.2f} s,"
            f" worker {api['worker_s']:.2f} s, total {api['total_s']:.2f} s; read_csv "
            f"{api['read_csv_s']:.3f} s; ratio {api['ratio']:.1f}× (target ≤ 15×); "
            f"σ {api['sigma_deg']:.5g}°; parsed cache kept: {api['parsed_cache']}",
            flush=True,
        )
        out = {"api": api}
        if not args.skip_gunicorn:
            g = bench_gunicorn(mb, folder)
            peak = g["worker_peak_mb"]
            print(
                f"gunicorn {g['mb']:.0f} MB NMEA bench log: HTTP {g['status']} in "
                f"{g['accept_s']:.1f} s (timeout {g['timeout_s']} s), worker peak RSS "
                + (f"{peak:.0f} MB" if peak is not None else "unknown")
                + (f": {g['body']}" if "body" in g else ""),
                flush=True,
            )
            out["gunicorn"] = g
            if g["status"] != 201:
                return 1
        if args.json:
            print(json.dumps(out))
    finally:
        shutil.rmtree(SCRATCH, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
