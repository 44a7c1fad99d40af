"""Band shares and ``interval_unreliable`` against processes whose band variances are analytic.

Run: ``.venv/bin/python benchmarks/bench_bands.py [--records N] [--quick] [--seed S]``

The truth is the simulated error *process*, never the code's own estimate: each error is a sum
of AR(1), AR(2), white noise and deterministic lines (``benchmarks/bench_coverage.py``'s
processes) whose one-sided spectral density in Hz is closed-form,

* AR(p): ``G(f) = (2σ_e²/fs) / |1 − Σ_k a_k e^{−jkω}|²``, ``ω = 2πf/fs``;
* white noise of variance s²: ``G = 2s²/fs``; a line of amplitude A: ``A²/2`` at its frequency,

so the true variance of a band ``[f1, f2]`` (the edges :func:`analysis.spectral.evaluate`
chose for that record) is ``∫_{f1}^{f2} G df`` (a 400 001-point trapezoid over [0, fs/2], the
AR(2) peak resolved to < 1e-6 of its area). Printed per case:

1. **Drift share** (item 8): the mean reported ``bands["drift"].fraction`` beside the true share
   ``∫₀^{f1} G / ∫₀^{fs/2} G`` at the record's edge ``f1`` (targets: a pure 0.125 Hz roll
   error ≤ 5 % drift; a drifting compass within 2 points of the truth).
2. **Band coverage** (item 8): for every band holding ≥ 5 % of the true variance, the share of
   records whose ``BandShare.ci95`` holds the true band σ, with its binomial SE (target ≥ 93 %);
   ``unres`` the share of records with ``drift_band_unresolved`` (the drift band counted as
   one Fourier cell, ν = 2) and ``cover|rest`` the drift band's coverage on the others: for a
   drift slower than the record those are the records where it stayed nearly constant and
   went into the mean error, which no record tells from an offset without a drift.
3. **interval_unreliable** (item 9): on the 15 s- and 120 s-drift cases, the share of records
   flagged among those whose σ interval misses the process σ and among those that cover
   (targets ≥ 80 % and ≤ 10 %).

Cases (fs = 10 Hz; the bench motion is eight random-phase sines in 0.06–0.2 Hz, not in ε):
``narrow`` (AR(2) f₀ = 0.1 Hz, ζ = 0.05), ``roll`` (the same at the roll frequency 0.125 Hz:
all of it motion), ``broad`` (AR(1) 0.3 s + white), ``drift`` (narrow + AR(1) 15 s, 26 % of the
variance), ``slow-drift`` (narrow + AR(1) 120 s), ``compass`` (a heading across north: the
0.2 s lag on two yaw lines at 0.08 and 0.15 Hz, an AR(1) drift of 20 s and white noise; the
drift is ~11 % of the variance).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench_coverage import CASES as COVERAGE_CASES
from bench_coverage import FS, Ar1, Ar2, Sum, White, motion

from analysis.spectral import evaluate

#: A band is scored when it holds at least this share of the true variance.
MIN_SHARE = 0.05
_GRID = np.linspace(0.0, FS / 2.0, 400_001)


class Lines:
    """Deterministic sines ``Σ A_i sin(2π f_i t + φ_i)``, random phases; variance ``Σ A_i²/2``."""

    def __init__(self, freqs, amps):
        self.freqs = np.asarray(freqs, dtype=float)
        self.amps = np.asarray(amps, dtype=float)
        self.var = float(np.sum(self.amps**2) / 2.0)

    def draw(self, n, rng):
        t = np.arange(n) / FS
        ph = rng.uniform(0, 2 * np.pi, self.freqs.size)
        return np.sum(
            self.amps[:, None] * np.sin(2 * np.pi * self.freqs[:, None] * t + ph[:, None]), axis=0
        )


def density(proc, f):
    """One-sided PSD (deg²/Hz) of a process of ``bench_coverage``'s kinds, analytic."""
    z = np.exp(-2j * np.pi * np.asarray(f) / FS)
    if isinstance(proc, Ar2):
        return 2.0 * proc.se**2 / FS / np.abs(1 - proc.a1 * z - proc.a2 * z**2) ** 2
    if isinstance(proc, Ar1):
        return 2.0 * proc.sw**2 / FS / np.abs(1 - proc.phi * z) ** 2
    if isinstance(proc, White):
        return np.full(np.shape(f), 2.0 * proc.var / FS)
    if isinstance(proc, Sum):
        return sum(density(p, f) for p in proc.parts if not isinstance(p, Lines))
    raise TypeError(type(proc))


def _lines(proc):
    parts = proc.parts if isinstance(proc, Sum) else (proc,)
    return [p for p in parts if isinstance(p, Lines)]


class Truth:
    """True band variances of a process: the running integral of its analytic density."""

    def __init__(self, proc):
        g = density(proc, _GRID)
        self.cum = np.concatenate(([0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) * np.diff(_GRID))))
        self.lines = _lines(proc)
        self.var = proc.var

    def band(self, f1, f2):
        v = float(np.interp(f2, _GRID, self.cum) - np.interp(f1, _GRID, self.cum))
        for ln in self.lines:
            inside = (ln.freqs >= f1) & (ln.freqs < f2)
            v += float(np.sum(ln.amps[inside] ** 2) / 2.0)
        return v


# The 0.2 s lag of a compass on a yaw of 8° at 0.08 Hz and 4° at 0.15 Hz: the error of a line
# A·sin(2πft) is A·[sin(2πf(t − d)) − sin(2πft)], of amplitude 2A·|sin(πfd)|.
_YAW = ((0.08, 8.0), (0.15, 4.0))
_DELAY = 0.2
COMPASS = Sum(
    Lines([f for f, _ in _YAW], [2 * a * abs(math.sin(math.pi * f * _DELAY)) for f, a in _YAW]),
    Ar1(20.0, 0.27),
    White(0.05),
)

CASES = {
    "narrow": COVERAGE_CASES["narrow"],
    "roll": Ar2(0.125, 0.05, 0.3),
    "broad": COVERAGE_CASES["broad"],
    "drift": COVERAGE_CASES["drift"],
    "slow-drift": COVERAGE_CASES["slow-drift"],
    "compass": COMPASS,
}
#: Where ``interval_unreliable`` is scored (item 9).
FLAG_CASES = ("drift", "slow-drift")


def compass_record(n, rng):
    """A heading pair across north whose error is exactly ``COMPASS`` (wrapped headings)."""
    t = np.arange(n) / FS
    ph = rng.uniform(0, 2 * np.pi, len(_YAW))

    def heading(tt):
        waves = (a * np.sin(2 * np.pi * f * tt + p) for (f, a), p in zip(_YAW, ph, strict=True))
        return 355.0 + sum(waves)

    _, drift, white = COMPASS.parts
    x = np.mod(heading(t), 360.0)
    y = np.mod(heading(t - _DELAY) + drift.draw(n, rng) + white.draw(n, rng), 360.0)
    return x, y


def run_case(name, duration_s, method, records, seed):
    proc = CASES[name]
    truth = Truth(proc)
    n = int(duration_s * FS)
    rng = np.random.default_rng(seed)
    s_true = math.sqrt(proc.var)
    drift_read, drift_true = [], []
    cover = {"drift": [0, 0], "motion": [0, 0], "noise": [0, 0]}
    flag = {"miss": [0, 0], "cover": [0, 0]}
    rest = [0, 0]
    unresolved = 0
    for _ in range(records):
        if name == "compass":
            x, y = compass_record(n, rng)
            ev = evaluate(x, y, FS, method=method, heading=True)
        else:
            x = motion(n, rng)
            ev = evaluate(x, x + proc.draw(n, rng), FS, method=method)
        drift_read.append(ev.bands["drift"].fraction)
        drift_true.append(truth.band(0.0, ev.bands["drift"].f2) / truth.var)
        wide = any(d["code"] == "drift_band_unresolved" for d in ev.finding_details)
        unresolved += wide
        for key, b in ev.bands.items():
            v = truth.band(b.f1, b.f2)
            if v / truth.var >= MIN_SHARE:
                hit = b.ci95[0] <= math.sqrt(v) <= b.ci95[1]
                cover[key][0] += hit
                cover[key][1] += 1
                if key == "drift" and not wide:
                    rest[0] += hit
                    rest[1] += 1
        lo, hi = ev.sigma_ci95
        fired = any(d["code"] == "interval_unreliable" for d in ev.finding_details)
        k = "cover" if lo <= s_true <= hi else "miss"
        flag[k][0] += fired
        flag[k][1] += 1
    return {
        "drift_read": float(np.mean(drift_read)),
        "drift_true": float(np.mean(drift_true)),
        "drift_err_max": float(np.max(np.abs(np.subtract(drift_read, drift_true)))),
        "cover": cover,
        "flag": flag,
        "unresolved": unresolved / records,
        "rest": rest,
    }


def _p(hit_n):
    hit, n = hit_n
    if n == 0:
        return "     —       "
    p = hit / n
    return f"{100 * p:5.1f} ± {100 * math.sqrt(p * (1 - p) / n):4.1f}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--records", type=int, default=400, help="records per case (default 400)")
    ap.add_argument("--quick", action="store_true", help="smoke run: 60 records, 5 min only")
    ap.add_argument("--seed", type=int, default=20261)
    ap.add_argument("--cases", default=",".join(CASES), help="comma-separated case names")
    args = ap.parse_args(argv)
    records = 60 if args.quick else args.records
    durations = (300.0,) if args.quick else (300.0, 900.0)
    head = (
        f"{'case':<11} {'T':>6} {'method':<6} {'drift %':>7} {'true %':>6} {'max|Δ|':>6}  "
        f"{'cover drift %':>13} {'cover motion %':>14} {'cover noise %':>13}  "
        f"{'flag|miss %':>12} {'flag|cover %':>12}  {'unres':>5} {'cover|rest %':>13}"
    )
    print(
        f"{records} records per case, fs = {FS:g} Hz; band coverage scored where the band holds "
        f"≥ {100 * MIN_SHARE:g} % of the true variance (target ≥ 93 %); interval_unreliable "
        "target ≥ 80 % of misses, ≤ 10 % of covers"
    )
    print(head)
    print("-" * len(head))
    t0 = time.perf_counter()
    for i, name in enumerate(args.cases.split(",")):
        for j, dur in enumerate(durations):
            for k, method in enumerate(("blackman-tukey", "welch")):
                r = run_case(name, dur, method, records, args.seed + 100 * i + 10 * j + k)
                c, fl = r["cover"], r["flag"]
                flags = (
                    f"{_p(fl['miss']):>12} {_p(fl['cover']):>12}"
                    if name in FLAG_CASES
                    else f"{'':>12} {'':>12}"
                )
                flags += f"  {100 * r['unresolved']:4.0f}% {_p(r['rest']):>13}"
                if name in FLAG_CASES:
                    flags += f" (misses {fl['miss'][1]})"
                print(
                    f"{name:<11} {dur / 60:>4.0f} m {'bt' if method[0] == 'b' else 'welch':<6} "
                    f"{100 * r['drift_read']:>7.1f} {100 * r['drift_true']:>6.1f} "
                    f"{100 * r['drift_err_max']:>6.1f}  {_p(c['drift']):>13} "
                    f"{_p(c['motion']):>14} {_p(c['noise']):>13}  {flags}",
                    flush=True,
                )
    print(f"{time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
