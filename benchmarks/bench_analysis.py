"""Time and memory of :func:`analysis.spectral.evaluate` on long records.

Run: ``.venv/bin/python benchmarks/bench_analysis.py [N ...] [--quick]`` (``--quick``: a
tenth of each size, one repetition — the smoke run CI makes; it times nothing it asserts).

For records of 90 000, 900 000 and 3 600 000 samples (1.5 min, 15 min and 1 h at 1 kHz) it
prints the wall time of ``evaluate`` (Blackman–Tukey, the default, and Welch), its ratio to
one ``numpy.fft.rfft`` of the padded length ``next_fast_len(2N)`` (wall clock, and "× cpu":
the same ratio in process CPU time, steadier on a loaded machine), its ratio to a
``scipy.signal.welch``/``csd``-based computation of the same quantities (σ, mean, bands, H,
coherence), and the peak memory traced by :mod:`tracemalloc` during one ``evaluate``.

Target: within 4× the bare FFT of twice its length at 900 000 and 3 600 000 samples, with
everything ``evaluate`` states (σ and its ν, the bands and theirs, the mean's interval, the
non-Gaussian check); time per sample about constant across sizes (no O(N²) step).
"""

from __future__ import annotations

import argparse
import gc
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import scipy.fft
from scipy import signal

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from analysis.spectral import evaluate

FS = 1000.0
SIZES = (90_000, 900_000, 3_600_000)


def _record(n, seed=0):
    """Bench roll (12 sines, 0.05–0.5 Hz) and a device: 2nd-order lag plus noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FS
    x = np.zeros(n)
    for f, a, p in zip(
        np.linspace(0.05, 0.5, 12),
        rng.uniform(1, 4, 12),
        rng.uniform(0, 2 * np.pi, 12),
        strict=True,
    ):
        x += a * np.sin(2 * np.pi * f * t + p)
    wn = 2 * np.pi * 5.0
    b, a = signal.bilinear([wn**2], [1, 2 * 0.7 * wn, wn**2], FS)
    y = signal.lfilter(b, a, x) + 0.02 * rng.standard_normal(n)
    return x, y


def _best(fn, repeat, clock=time.perf_counter):
    best = float("inf")
    for _ in range(repeat):
        gc.collect()
        t0 = clock()
        fn()
        best = min(best, clock() - t0)
    return best


def _scipy_same_quantities(x, y, nperseg):
    """σ, mean, band split and H/coherence the plain scipy way (Welch/csd)."""
    kw = {"fs": FS, "nperseg": nperseg, "nfft": scipy.fft.next_fast_len(nperseg, real=True)}
    e = y - x
    f, gee = signal.welch(e, **kw)
    _, gxx = signal.welch(x, **kw)
    _, gyy = signal.welch(y, **kw)
    _, gxy = signal.csd(x, y, **kw)
    h = gxy / gxx
    coh = np.abs(gxy) ** 2 / (gxx * gyy)
    df = f[1] - f[0]
    sigma = np.sqrt(gee.sum() * df)
    bands = [gee[(f >= a) & (f < b)].sum() * df for a, b in ((0, 0.04), (0.04, 0.6), (0.6, 500))]
    return sigma, e.mean(), np.std(e), bands, h, coh


def _bench_size(n, quick=False):
    x, y = _record(n)
    nfft = scipy.fft.next_fast_len(2 * n, real=True)
    t_fft = _best(lambda: np.fft.rfft(x, nfft), 1 if quick else 5)
    c_fft = _best(lambda: np.fft.rfft(x, nfft), 1 if quick else 5, time.process_time)
    repeat = 1 if quick else 3 if n <= 1_000_000 else 2
    rows = []
    for method in ("blackman-tukey", "welch"):
        ev = evaluate(x, y, FS, method=method)
        t_ev = _best(lambda method=method: evaluate(x, y, FS, method=method), repeat)
        # CPU time as well: on a shared machine the wall clock also counts the other jobs
        c_ev = _best(
            lambda method=method: evaluate(x, y, FS, method=method), repeat, time.process_time
        )
        # the scipy reference at the same resolution (Hann ENBW = 1.5·fs/nperseg)
        nperseg = ev.nperseg or round(1.5 * FS / ev.resolution_hz)
        t_sp = _best(lambda nperseg=nperseg: _scipy_same_quantities(x, y, nperseg), repeat)
        gc.collect()
        tracemalloc.start()
        evaluate(x, y, FS, method=method)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        rows.append(
            f"{n:>9} {method:<14} {t_ev:>10.3f} {t_fft:>10.4f} {t_ev / t_fft:>7.2f} "
            f"{c_ev / c_fft:>7.2f} "
            f"{t_sp:>8.3f} {t_ev / t_sp:>8.2f} {1e6 * t_ev / n:>9.3f} {peak / 2**20:>9.1f}"
        )
    return rows


def main(sizes=SIZES, quick=False):
    print(f"numpy {np.__version__}, scipy {scipy.__version__}, fs = {FS:g} Hz")
    head = (
        f"{'N':>9} {'method':<14} {'evaluate s':>10} {'rfft(2N) s':>10} {'× rfft':>7} "
        f"{'× cpu':>7} "
        f"{'scipy s':>8} {'× scipy':>8} {'µs/sample':>9} {'peak MiB':>9}"
    )
    print(head)
    print("-" * len(head))
    for n in sizes:
        for row in _bench_size(n, quick):
            print(row, flush=True)
    print("input arrays (x, y: 16 bytes/sample) are not in 'peak MiB'")


def _cli(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("sizes", nargs="*", type=int, help=f"samples (default {SIZES})")
    ap.add_argument(
        "--quick", action="store_true", help="a tenth of each size, one repetition (smoke run)"
    )
    args = ap.parse_args(argv)
    sizes = tuple(args.sizes) or SIZES
    if args.quick:
        sizes = tuple(max(n // 10, 1000) for n in sizes)
    main(sizes, quick=args.quick)


if __name__ == "__main__":
    _cli()
