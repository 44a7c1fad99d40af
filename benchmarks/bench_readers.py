"""Time and peak memory of :func:`analysis.readers.read_log` against a C tokeniser.

Run: ``.venv/bin/python benchmarks/bench_readers.py [--quick] [--sizes N ...] [--evaluate]``

For three files written here at 90 000, 900 000 and 3 600 000 lines —

- ``csv-comma``: a bench CSV ``t,x,y`` at 1 kHz, ``.`` decimals;
- ``csv-semicolon``: the same as a Russian Excel export, ``t;x;y`` with decimal commas;
- ``nmea``: an OpenRVDAS-style compass log, ISO-8601 logger prefix + ``$HEHDT`` at 10 Hz;

it prints the best wall time of ``read_log`` (of 3 runs; 2 above a million lines), its ratio
to ``pandas.read_csv`` of the same file (CSV: with the file's own ``sep`` and ``decimal``;
NMEA: ``read_csv(header=None, sep=",")``, a C tokeniser of the same bytes), and the peak
resident memory a read adds (``VmHWM`` of ``/proc/self/status`` reset through
``/proc/self/clear_refs``, each measurement in a fresh process warmed up on the file's first
50 lines, minus that process's RSS before the read) as a multiple of the file size.

``--evaluate`` also times ``python -m analysis evaluate`` of the 900 000-row CSV against
``pandas.read_csv`` plus the plain four-correlation Blackman–Tukey estimator written below
(:func:`_plain_bt`: R_xx, R_yy, R_xy, R_yx by FFT, a Parzen lag window, σ² as the area of
the error's spectral density — formula (2) then (1) of Gryazin & Belova 2025).

Targets on the lab machine (benchmarks, not timed tests): read_log ≤ 3× the C tokeniser
for CSV and NMEA; peak memory ≤ 8× the file size; the CLI evaluate ≤ 1× its baseline.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SIZES = (90_000, 900_000, 3_600_000)
KINDS = ("csv-comma", "csv-semicolon", "nmea")


# --- files -----------------------------------------------------------------------------------


def write_file(kind: str, n: int, folder: Path) -> Path:
    """Write `n` data lines of `kind` (deterministic content) and return the path."""
    path = folder / f"{kind}-{n}.{'nmea' if kind == 'nmea' else 'csv'}"
    if path.exists():
        return path
    rng = np.random.default_rng(n)
    if kind == "nmea":
        t = np.arange(n) * 0.1
        heading = (180.0 + 20.0 * np.sin(2 * np.pi * t / 9.0) + rng.normal(0, 0.05, n)) % 360
        base = np.datetime64("2014-08-01T00:00:00", "us")
        stamps = np.datetime_as_string(base + (t * 1e6).astype("timedelta64[us]"), unit="us")
        with path.open("w", encoding="ascii") as fh:
            for s, h in zip(stamps, heading, strict=True):
                body = f"HEHDT,{h:.2f},T"
                c = 0
                for b in body.encode():
                    c ^= b
                fh.write(f"{s}Z ${body}*{c:02X}\n")
        return path
    t = np.arange(n) / 1000.0
    x = 5.0 * np.sin(2 * np.pi * 0.1 * t) + 2.0 * np.sin(2 * np.pi * 0.23 * t + 1.0)
    y = x + rng.normal(0, 0.05, n)
    block = np.column_stack([t, x, y])
    if kind == "csv-comma":
        with path.open("w", encoding="ascii") as fh:
            fh.write("t,x,y\n")
            np.savetxt(fh, block, fmt=["%.3f", "%.6f", "%.6f"], delimiter=",")
    else:
        with path.open("w", encoding="cp1251") as fh:
            fh.write("t;x;y\n")
            lines = [f"{a:.3f};{b:.6f};{c:.6f}".replace(".", ",") for a, b, c in block]
            fh.write("\n".join(lines) + "\n")
    return path


# --- one measurement in a fresh process ------------------------------------------------------

_CHILD = r"""
import gc, json, resource, sys, time
sys.path.insert(0, {root!r})
import numpy as np, pandas as pd
from analysis.readers import read_log
what, path, kind, repeat = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
def run():
    if what == "read_log":
        return read_log(path)
    if kind == "nmea":
        return pd.read_csv(path, header=None, sep=",", engine="c")
    if kind == "csv-semicolon":
        return pd.read_csv(path, sep=";", decimal=",", engine="c")
    return pd.read_csv(path, engine="c")
def rss_kb(field):
    for line in open("/proc/self/status"):
        if line.startswith(field):
            return int(line.split()[1])
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
# warm up on the first 50 lines: lazy imports and first-call caches are not the read's memory
import os, tempfile
with open(path, "rb") as fh:
    head = b"".join(fh.readline() for _ in range(50))
fd, warm = tempfile.mkstemp(suffix=os.path.splitext(path)[1])
os.write(fd, head)
os.close(fd)
_p, path = path, warm
run()
path = _p
os.unlink(warm)
gc.collect()
try:  # reset the peak (VmHWM) to the current RSS, so import-time peaks do not hide ours
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")
except OSError:
    pass
base = rss_kb("VmRSS:")
best = float("inf")
for _ in range(repeat):
    gc.collect()
    t0 = time.perf_counter()
    out = run()
    best = min(best, time.perf_counter() - t0)
    del out
peak = rss_kb("VmHWM:")
print(json.dumps({{"s": best, "rss_mb": (peak - base) / 1024.0}}))
"""


def measure(what: str, path: Path, kind: str, repeat: int) -> dict:
    code = _CHILD.format(root=str(ROOT))
    out = subprocess.run(
        [sys.executable, "-c", code, what, str(path), kind, str(repeat)],
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


# --- evaluate against read_csv + a plain Blackman–Tukey --------------------------------------


def _plain_bt(x: np.ndarray, y: np.ndarray, fs: float, max_lag: int) -> float:
    """σ of ε = y − x from the four correlations R_xx, R_yy, R_xy, R_yx (formula 2).

    R_ε(τ) = R_yy − R_xy − R_yx + R_xx, each the biased estimate by one FFT; a Parzen lag
    window of `max_lag` samples; the one-sided PSD G(f) = 2 Δt Σ w(τ) R_ε(τ) e^{-i2πfτ}
    (formula 1) and σ² = ∫ G df. Returns σ in the unit of x and y.
    """
    n = x.size
    x = x - x.mean()
    y = y - y.mean()
    nfft = 1 << int(np.ceil(np.log2(2 * n)))
    fx, fy = np.fft.rfft(x, nfft), np.fft.rfft(y, nfft)
    r_xx = np.fft.irfft(fx * fx.conj(), nfft)[: max_lag + 1] / n
    r_yy = np.fft.irfft(fy * fy.conj(), nfft)[: max_lag + 1] / n
    r_xy = np.fft.irfft(fx.conj() * fy, nfft)[: max_lag + 1] / n
    r_yx = np.fft.irfft(fy.conj() * fx, nfft)[: max_lag + 1] / n
    r_e = r_yy - r_xy - r_yx + r_xx
    u = np.arange(max_lag + 1) / max_lag
    w = np.where(u <= 0.5, 1 - 6 * u**2 + 6 * u**3, 2 * (1 - u) ** 3)
    two_sided = np.concatenate([r_e * w, (r_e * w)[:0:-1]])
    g = 2.0 / fs * np.fft.rfft(two_sided).real
    df = fs / two_sided.size
    return float(np.sqrt(max(np.sum(g) * df - g[0] * df / 2, 0.0)))


def bench_evaluate(path: Path, repeat: int = 3) -> dict:
    """Best wall time of `repeat` alternating runs of the CLI and of the baseline, each a
    fresh process (imports included): on a shared machine a single pair is mostly noise."""
    code = (
        "import sys, time; t0 = time.perf_counter(); import numpy as np, pandas as pd; "
        f"sys.path.insert(0, {str(ROOT / 'benchmarks')!r}); from bench_readers import _plain_bt; "
        f"d = pd.read_csv({str(path)!r}); x = d['x'].to_numpy(); y = d['y'].to_numpy(); "
        "s = _plain_bt(x, y, 1000.0, x.size // 10); print(s, time.perf_counter() - t0)"
    )
    cli = [sys.executable, "-m", "analysis", "evaluate", str(path), "--json"]
    base = [sys.executable, "-c", code]
    t_cli = t_base = float("inf")
    for _ in range(repeat):
        for cmd, which in ((cli, "cli"), (base, "base")):
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True, cwd=ROOT)
            dt = time.perf_counter() - t0
            if which == "cli":
                t_cli = min(t_cli, dt)
            else:
                t_base = min(t_base, dt)
    return {"cli_s": t_cli, "baseline_s": t_base, "ratio": t_cli / t_base}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="90 000 lines only (CI smoke run)")
    p.add_argument("--sizes", type=int, nargs="+", help="line counts (default 90k 900k 3.6M)")
    p.add_argument("--kinds", nargs="+", choices=KINDS, default=list(KINDS))
    p.add_argument(
        "--evaluate",
        action="store_true",
        help="also time `python -m analysis evaluate` of the 900 000-row CSV",
    )
    p.add_argument("--dir", help="folder for the generated files (default: a temporary one)")
    args = p.parse_args(argv)
    sizes = (90_000,) if args.quick else tuple(args.sizes or SIZES)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(args.dir or tmp)
        folder.mkdir(parents=True, exist_ok=True)
        print(
            f"{'file':<14} {'lines':>9} {'MB':>7} {'read_log s':>10} {'C tok s':>8} "
            f"{'ratio':>6} {'peak MB':>8} {'×size':>6}"
        )
        for kind in args.kinds:
            for n in sizes:
                path = write_file(kind, n, folder)
                mb = path.stat().st_size / 1e6
                repeat = 3 if n <= 1_000_000 else 2
                ours = measure("read_log", path, kind, repeat)
                ref = measure("pandas", path, kind, repeat)
                print(
                    f"{kind:<14} {n:>9} {mb:>7.1f} {ours['s']:>10.3f} {ref['s']:>8.3f} "
                    f"{ours['s'] / ref['s']:>6.2f} {ours['rss_mb']:>8.0f} "
                    f"{ours['rss_mb'] / mb:>6.1f}",
                    flush=True,
                )
        if args.evaluate:
            path = write_file("csv-comma", 900_000, folder)
            r = bench_evaluate(path)
            print(
                f"evaluate 900k CSV (best of 3): CLI {r['cli_s']:.2f} s, read_csv + plain BT "
                f"{r['baseline_s']:.2f} s, ratio {r['ratio']:.2f}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
