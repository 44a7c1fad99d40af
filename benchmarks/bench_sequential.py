"""Sequential decisions against devices whose true σ is known: false accepts and stop times.

Run: ``.venv/bin/python benchmarks/bench_sequential.py [--records N] [--quick] [--seed S]``

The simulation is not the decision's model: the device's error is a Gaussian process with a
closed-form variance (``benchmarks/bench_coverage.py``'s AR processes, the cases of
``benchmarks/bench_decision.py``), scaled to a true σ of ``f·σ_L``, added to a bench roll of 8
random-phase sines (``bench_decision.motion``). Cases, with the programme length ``T``:

* ``narrow``: a roll-like resonance (AR(2), 0.1 Hz, ζ = 0.05), T = 60 min (ν ≈ 200 at T);
* ``broad``: AR(1) of 0.3 s plus 20 % white, T = 5 min (ν ≈ 1 900);
* ``drift``: ``narrow`` with 30 % of the variance in a 120 s AR(1) drift, T = 60 min;
* ``narrow30``, ``drift30`` (not run by default): the same on 30 min, ν ≈ 100 at T — too few
  for any design to stop a device at 0.7 × σ_L by half the run (the fixed rule's own
  acceptance limit at ν ≈ 50 is about 0.75 σ_L).

Each record is decided by :class:`analysis.sequential.SequentialMonitor` (default design:
O'Brien–Fleming spending on ν, looks at 0.2, 0.3, 0.4, 0.5 T and T, no look below ν = 20,
guarded rule, σ_L = 0.5°), once with the last look at the level the spending left
(``spent``, the default) and once at the full 2.5 % (``full``, the fixed-length decision).
The looks' evaluations are made once per record on the unit error and scaled by ``f`` (σ̂,
its interval and the mean scale with the error, ν does not), as ``bench_decision.py`` does.
The fixed-length guarded rule on the same full records is the comparison. Printed per case,
binomial SE beside each share:

* ``FA@1.00``, ``FA@1.05``: share passed (sequential outcome: a look's pass, or the last
  look at T) with true σ 1.00 and 1.05 × σ_L (target ≤ 2.5 % + 1 SE); ``fixed`` the same
  of the fixed-length rule alone;
* ``FR@0.8``: false rejects at 0.8 × σ_L, sequential and fixed (target: sequential at most
  2 points above fixed);
* ``ΔFA@1.00 paired``: the sequential rule's excess over the fixed one at 1.00 × σ_L on the
  same records, McNemar SE ``√(b + c)/n`` (b records passed only by the sequential rule, c
  only by the fixed one) — the looks' own price, free of the record-to-record scatter;
* ``stop@f``: median stop time over T for f = 0.5, 0.7, 1.5, 2.0 (target ≤ 0.5 for
  f ≤ 0.7 and f ≥ 1.5), 1 for a record that ran to the end.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench_coverage import FS, Ar1, Ar2, Sum, White
from bench_decision import motion

from analysis.conformity import decide_values
from analysis.errors import RecordTooShortError
from analysis.sequential import SequentialMonitor, design_sequential
from analysis.spectral import evaluate

SIGMA_L = 0.5
FACTORS = (0.5, 0.7, 0.8, 1.0, 1.05, 1.5, 2.0)
_NARROW = Ar2(0.1, 0.05, 1.0)
_DRIFT = Sum(Ar2(0.1, 0.05, math.sqrt(0.7)), Ar1(120.0, math.sqrt(0.3)))
CASES = {
    "narrow": (_NARROW, 3600.0),
    "broad": (Sum(Ar1(0.3, math.sqrt(0.8)), White(math.sqrt(0.2))), 300.0),
    "drift": (_DRIFT, 3600.0),
    # not run by default: ν ≈ 100 at T, too few for the stop-time target at 0.7 × σ_L
    "narrow30": (_NARROW, 1800.0),
    "drift30": (_DRIFT, 1800.0),
}
DEFAULT_CASES = ("narrow", "broad", "drift")


def scaled(ev, f):
    """The evaluation had the error been ``f`` times larger (ν is scale-free)."""
    return dataclasses.replace(
        ev,
        sigma=ev.sigma * f,
        sigma_ci95=(ev.sigma_ci95[0] * f, ev.sigma_ci95[1] * f),
        mean=ev.mean * f,
        mean_u=ev.mean_u * f,
    )


def run_case(name, records, seed, spending="obrien-fleming", looks=None, finals=("spent",)):
    """``{final: (outcome, stop, fixed)}`` per factor, the designs on the same records."""
    proc, duration = CASES[name]
    n = int(duration * FS)
    rng = np.random.default_rng(seed)
    designs = {
        fa: design_sequential(
            duration, k=1.0, sigma_limit=SIGMA_L, spending=spending, looks=looks, final_alpha=fa
        )
        for fa in finals
    }
    looks_s = designs[finals[0]].looks_s
    res = {fa: ({f: [] for f in FACTORS}, {f: [] for f in FACTORS}) for fa in finals}
    fixed = {f: [] for f in FACTORS}
    for _ in range(records):
        e = proc.draw(n, rng)
        theta, _ = motion(n, rng)
        y = theta + SIGMA_L * e
        mons = {(fa, f): SequentialMonitor(FS, designs[fa]) for fa in finals for f in FACTORS}
        for t in looks_s:
            live = [key for key, mon in mons.items() if not mon.decided]
            if not live:
                break
            m = round(t * FS)
            try:
                ev = evaluate(theta[:m], y[:m], FS)
            except RecordTooShortError:
                continue
            for fa, f in live:
                mons[fa, f].look(t, scaled(ev, f))
        for (fa, f), mon in mons.items():
            r = mon.finish()
            res[fa][0][f].append(r.outcome == "pass")
            res[fa][1][f].append(r.stop_fraction)
        full = evaluate(theta, y, FS)
        for f in FACTORS:
            s = scaled(full, f)
            dec = decide_values(
                rule="guarded",
                k=1.0,
                sigma=s.sigma,
                dof=s.dof_sigma,
                sigma_ci=s.sigma_ci95,
                sigma_limit=SIGMA_L,
            )
            fixed[f].append(dec.verdict == "pass")
    return {fa: (out, stop, fixed) for fa, (out, stop) in res.items()}


def _share(v):
    n = len(v)
    p = sum(v) / n
    return p, math.sqrt(p * (1 - p) / n)


def _paired(seq, fixed):
    """The sequential rule's excess over the fixed one on the same records, with McNemar's
    SE ``√(b + c)/n`` (b: passed by the looks only, c: by the fixed rule only)."""
    b = sum(s and not f for s, f in zip(seq, fixed, strict=True))
    c = sum(f and not s for s, f in zip(seq, fixed, strict=True))
    n = len(seq)
    return f"{100 * (b - c) / n:+5.1f}±{100 * math.sqrt(b + c) / n:3.1f} ({b}/{c})"


def _fmt(p):
    return f"{100 * p[0]:5.1f}±{100 * p[1]:3.1f}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--records", type=int, default=200, help="records per case (default 200)")
    ap.add_argument("--quick", action="store_true", help="smoke run: 40 records per case")
    ap.add_argument("--seed", type=int, default=21021)
    ap.add_argument("--cases", default=",".join(DEFAULT_CASES), help=f"of {', '.join(CASES)}")
    ap.add_argument("--spending", default="obrien-fleming", choices=["obrien-fleming", "pocock"])
    ap.add_argument("--looks", type=int, default=None, help="equally spaced looks")
    ap.add_argument(
        "--look-fractions", help="looks as fractions of T, comma-separated (the last is T)"
    )
    ap.add_argument(
        "--finals", default="spent,full", help="last look's α: spent (default design), full"
    )
    args = ap.parse_args(argv)
    records = 40 if args.quick else args.records
    print(
        f"{records} records per case, fs = {FS:g} Hz, σ_L = {SIGMA_L}°, guarded; "
        f"{args.spending} spending; targets: FA ≤ 2.5 % (+1 SE), stop ≤ 0.50 T at "
        "f ≤ 0.7 and f ≥ 1.5, FR@0.8 ≤ fixed + 2 points"
    )
    head = (
        f"{'case':<7} {'T':>6} {'final α':<7} {'FA@1.00':>10} {'fixed':>10} {'FA@1.05':>10} "
        f"{'fixed':>10} {'FR@0.8':>10} {'fixed':>10} {'stop@0.5':>8} {'stop@0.7':>8} "
        f"{'stop@1.5':>8} {'stop@2.0':>8} {'ΔFA@1.00 paired':>16}"
    )
    print(head)
    print("-" * len(head))
    t0 = time.perf_counter()
    finals = tuple(args.finals.split(","))
    for i, name in enumerate(args.cases.split(",")):
        looks = args.looks
        if args.look_fractions:
            looks = [float(v) * CASES[name][1] for v in args.look_fractions.split(",")]
        res = run_case(
            name, records, args.seed + 100 * i, spending=args.spending, looks=looks, finals=finals
        )
        for fa, (out, stop, fixed) in res.items():
            fr = _share([not v for v in out[0.8]])
            fr_fixed = _share([not v for v in fixed[0.8]])
            stops = " ".join(f"{np.median(stop[f]):8.2f}" for f in (0.5, 0.7, 1.5, 2.0))
            print(
                f"{name:<7} {CASES[name][1] / 60:4.0f} m {fa:<7} {_fmt(_share(out[1.0])):>10} "
                f"{_fmt(_share(fixed[1.0])):>10} {_fmt(_share(out[1.05])):>10} "
                f"{_fmt(_share(fixed[1.05])):>10} {_fmt(fr):>10} {_fmt(fr_fixed):>10} {stops} "
                f"{_paired(out[1.0], fixed[1.0]):>16}",
                flush=True,
            )
    print(f"{time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
