"""Guarded acceptance against devices whose true σ (and mean) is known: is the stated risk true?

Run: ``.venv/bin/python benchmarks/bench_decision.py [--records N] [--quick] [--seed S]``

The simulation is not the budget's model: the device's error is a Gaussian process with a
closed-form variance (``benchmarks/bench_coverage.py``'s AR processes, scaled to a true σ of
``f·σ_L``), added to a bench roll of 8 random-phase sines; "bench errors" make the reference
read ``x = (1 + κ)·θ(t + δ) + r`` with κ, δ rectangular and ``r`` white of variance
rectangular on ``[0, u²]`` (the limits the budget is told). Each record is evaluated
(:func:`analysis.spectral.evaluate`), budgeted (:func:`analysis.uncertainty.uncertainty_budget`
with the stated limits, or none) and decided by :func:`analysis.conformity.decide_values` under
the guarded rule (ILAC-G8 §4.2.2, α = 2.5 %) with ``σ_L = 0.5°`` (L = 1° on 2σ).

Printed per case (binomial standard error beside each share):

* ``pass@1.00/1.05/1.10``: share of devices passed whose true σ is 1.00, 1.05, 1.10 × σ_L
  (target ≤ 2.5 % + 1 SE);
* ``FR@0.8``: false-reject rate at 0.8 × σ_L (the power the record length gives);
* ``stated`` / ``meas``: over a population with true σ uniform on [0.6, 1.2] × σ_L, the mean
  stated risk of the accepted devices and the share of them whose true σ exceeds σ_L
  (target: within a factor 2; ``—`` when fewer than 3 accepted devices are false);
* ``logU`` (no bench errors): the same over a log-uniform population on [0.25, 2] × σ_L
  (``POP_DRAWS`` devices per record, σ̂ scaled), the prior the χ² posterior implies; the
  uniform [0.6, 1.2] population has an edge inside the acceptance region, which the posterior
  does not know, so its accepted devices sit nearer the limit than the stated risk assumes;
* mean (no bench errors): ``μcov`` the coverage of the mean's 95 % interval (target 95 ± 2 %
  for white, narrow and 15 s drift), ``μpass@1.1`` the share passed with true |μ| = 1.1 × L_μ
  (L_μ = 0.1°, true σ = 0.8·σ_L; target ≤ 2.5 %), ``μFR@0.8`` the false rejects at 0.8 × L_μ.
  The ``white`` case (unit white noise) is there for the mean's coverage.

``--paired`` decides each record with bench errors four ways (the budget, no budget, the
budget less its reference row, and the same device error with no bench errors): the rows'
own effect on the pass share at the limit, without the record-to-record scatter between cells.

``--coverage`` prints the coverage of the budget's 95 % interval of σ (binomial SE) instead:

* ``noise``: a reference with white reading noise ``s`` (0.04°) against a device of process σ
  0.05° (white or narrow-band); the reference's calibration states ``s`` as an estimate with
  ν_s degrees of freedom (a static run): the stated value is drawn ``s·√(χ²_ν_s/ν_s)``, not
  the true one, and ``ReferenceData(ref_noise_deg=stated, ref_noise_dof=ν_s)`` is budgeted
  (target ≥ 93 %); the row ``unknown`` budgets the same runs as an unknown noise of the same
  size (rectangular ``[0, u²]``);
* ``quant``: a device whose readings are rounded to its resolution q, white noise σ_n below
  q/√12 (quantisation dominates); the truth is σ of the error as read,
  ``√(σ_n² + q²/12)``, budgeted with ``ReferenceData(resolution_deg=q)`` (target 95 ± 2 %).
  The truth is exact when θ mod q is uniform over the motion's ensemble: then
  ``(θ + n) mod q`` is uniform and independent of n, so the quantisation error is uniform on
  ``±q/2`` and independent of n. ``ensemble`` checks it by 2·10⁶ independent draws of
  ``(θ, n)`` (θ the roll at a random instant of a random-phase program), not on one long
  record: the roll's eight lines are multiples of 0.02 Hz, so it repeats every 50 s and a
  2-hour record holds the same 500 motion states as 50 s do (it is one more draw of the
  program's phases, off by up to 1.3 %). That repeat is also why the interval missed: the
  error as read is a function of θ, so a 15-minute record holds one period of it, not 18
  (the ``motion_repeats`` finding, ``rep`` its share of the records). ``aperiodic`` rows
  jitter the eight frequencies by ±0.01 Hz per record: the motion does not repeat.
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

from bench_coverage import FS, Ar1, Ar2, Sum, White

from analysis.conformity import decide_values
from analysis.spectral import evaluate
from analysis.uncertainty import ReferenceData, motion_statistics, uncertainty_budget

SIGMA_L = 0.5
MEAN_L = 0.1
FACTORS = (0.8, 1.0, 1.05, 1.1)
#: Devices drawn per record from the log-uniform population (no bench errors only).
POP_DRAWS = 20
#: Unit-variance error processes.
PROCESSES = {
    "white": White(1.0),
    "narrow": Ar2(0.1, 0.05, 1.0),
    "broad": Sum(Ar1(0.3, math.sqrt(0.8)), White(math.sqrt(0.2))),
    "narrow+15s": Sum(Ar2(0.1, 0.05, math.sqrt(0.7)), Ar1(15.0, math.sqrt(0.3))),
    "narrow+120s": Sum(Ar2(0.1, 0.05, math.sqrt(0.7)), Ar1(120.0, math.sqrt(0.3))),
}
BENCH = ReferenceData(ref_uncertainty_deg=0.1, scale_error=0.01, timing_s=0.02)
_F = np.linspace(0.06, 0.2, 8)


def motion(n, rng, delta=0.0):
    """Bench roll θ(t + δ): 8 random-phase sines in 0.06–0.2 Hz, 1.5° each."""
    t = np.arange(n) / FS
    ph = rng.uniform(0, 2 * np.pi, _F.size)
    theta = 1.5 * np.sin(2 * np.pi * np.outer(t, _F) + ph).sum(axis=1)
    shifted = 1.5 * np.sin(2 * np.pi * np.outer(t + delta, _F) + ph).sum(axis=1)
    return theta, shifted


def _share(k, n):
    p = k / n if n else math.nan
    return p, math.sqrt(p * (1 - p) / n) if n else math.nan


def _decide(ev, scale, budget, mean_shift=0.0, mean_limit=None):
    return decide_values(
        rule="guarded",
        k=1.0,
        sigma=ev.sigma * scale,
        dof=ev.dof_sigma,
        sigma_ci=(ev.sigma_ci95[0] * scale, ev.sigma_ci95[1] * scale),
        sigma_limit=SIGMA_L,
        budget=budget,
        mean=ev.mean * scale + mean_shift,
        mean_u=ev.mean_u * scale,
        mean_dof=ev.mean_dof,
        mean_limit=mean_limit,
    )


def run_case(name, duration_s, method, bench, records, seed):
    proc = PROCESSES[name]
    n = int(duration_s * FS)
    rng = np.random.default_rng(seed)
    passed = dict.fromkeys(FACTORS, 0)
    acc_risk, acc_false, acc_n = 0.0, 0, 0
    log_risk, log_false, log_n = 0.0, 0, 0
    mcov = mpass = mfr = 0
    for _ in range(records):
        e = proc.draw(n, rng)
        f_pop = rng.uniform(0.6, 1.2)
        if not bench:
            theta, _ = motion(n, rng)
            ev = evaluate(theta, theta + SIGMA_L * e, FS, method=method)
            for f in FACTORS:
                passed[f] += _decide(ev, f, None).verdict == "pass"
            d = _decide(ev, f_pop, None)
            # σ̂ scales with the error: POP_DRAWS more devices of the log-uniform population
            # (the prior the χ² posterior implies, p(σ) ∝ 1/σ) from the same record
            for f in np.exp(rng.uniform(math.log(0.25), math.log(2.0), POP_DRAWS)):
                dl = _decide(ev, f, None)
                if dl.verdict == "pass":
                    log_n += 1
                    log_risk += dl.risk_false_accept
                    log_false += f > 1.0
            # the mean: true μ, σ = 0.8·σ_L (ē of the record scales with σ)
            s = 0.8
            lo, hi = ev.mean_ci95
            mcov += lo * s <= 0.0 <= hi * s
            mpass += _decide(ev, s, None, 1.1 * MEAN_L, MEAN_L).criterion("mean").accepted
            mfr += not _decide(ev, s, None, 0.8 * MEAN_L, MEAN_L).criterion("mean").accepted
        else:
            kappa = rng.uniform(-BENCH.scale_error, BENCH.scale_error)
            delta = rng.uniform(-BENCH.timing_s, BENCH.timing_s)
            sr = BENCH.u_ref_deg * math.sqrt(rng.uniform())
            theta, shifted = motion(n, rng, delta)
            x = (1 + kappa) * shifted + sr * rng.standard_normal(n)
            for f in (*FACTORS, f_pop):
                y = theta + f * SIGMA_L * e
                ev = evaluate(x, y, FS, method=method)
                b = uncertainty_budget(ev, reference=BENCH, motion=motion_statistics(x, y, FS))
                d = _decide(ev, 1.0, b)
                if f in passed and f != f_pop:
                    passed[f] += d.verdict == "pass"
        if d.verdict == "pass":
            acc_n += 1
            acc_risk += d.risk_false_accept
            acc_false += f_pop > 1.0
    out = {
        "case": name,
        "T": f"{duration_s / 60:.0f} min",
        "method": "bt" if method == "blackman-tukey" else "welch",
        "bench": "yes" if bench else "no",
        "pass": {f: _share(passed[f], records) for f in FACTORS},
        "stated": acc_risk / acc_n if acc_n else math.nan,
        "meas": acc_false / acc_n if acc_n else math.nan,
        "acc_false": acc_false,
        "log": (log_risk / log_n if log_n else math.nan, log_false, log_n),
    }
    if not bench:
        out["mcov"] = _share(mcov, records)
        out["mpass"] = _share(mpass, records)
        out["mfr"] = _share(mfr, records)
    return out


def noise_coverage(device, duration_s, records, seed, s=0.04, nu_s=50.0, sigma=0.05):
    """Coverage of the budget interval with a stated (and an unknown) reference noise."""
    proc = PROCESSES[device]
    n = int(duration_s * FS)
    rng = np.random.default_rng(seed)
    hit_stated = hit_unknown = 0
    for _ in range(records):
        theta, _ = motion(n, rng)
        x = theta + s * rng.standard_normal(n)
        y = theta + sigma * proc.draw(n, rng)
        ev = evaluate(x, y, FS)
        stated = s * math.sqrt(rng.chisquare(nu_s) / nu_s)
        ref = ReferenceData(ref_noise_deg=stated, ref_noise_dof=nu_s)
        b = uncertainty_budget(ev, reference=ref)
        hit_stated += b.interval[0] <= sigma <= b.interval[1]
        b = uncertainty_budget(ev, reference=ReferenceData(ref_uncertainty_deg=s))
        hit_unknown += b.interval[0] <= sigma <= b.interval[1]
    return _share(hit_stated, records), _share(hit_unknown, records)


def quant_truth(noise, q, seed, draws=2_000_000):
    """σ of the error as read over the motion's ensemble: the check of ``√(σ_n² + q²/12)``.

    Independent draws of the roll at one instant (eight lines of 1.5° with random phases:
    the program's phases are what differs between records) and of the device's noise.
    """
    rng = np.random.default_rng(seed)
    theta = np.zeros(draws)
    for _ in _F:
        theta += 1.5 * np.sin(rng.uniform(0, 2 * np.pi, draws))
    y = q * np.round((theta + noise * rng.standard_normal(draws)) / q)
    return float(np.sqrt(np.mean(np.square(y - theta))))


def aperiodic_motion(n, rng):
    """The roll with each line moved by up to ±0.01 Hz: it does not repeat within a record."""
    t = np.arange(n) / FS
    f = _F + rng.uniform(-0.01, 0.01, _F.size)
    ph = rng.uniform(0, 2 * np.pi, _F.size)
    return 1.5 * np.sin(2 * np.pi * np.outer(t, f) + ph).sum(axis=1)


def quant_coverage(noise, q, duration_s, records, seed, periodic=True):
    """Coverage of the budget interval of σ-as-read for a quantised device, and the share of
    records with the ``motion_repeats`` finding."""
    truth = math.sqrt(noise**2 + q * q / 12.0)
    n = int(duration_s * FS)
    rng = np.random.default_rng(seed)
    hits = flagged = 0
    for _ in range(records):
        theta = motion(n, rng)[0] if periodic else aperiodic_motion(n, rng)
        y = q * np.round((theta + noise * rng.standard_normal(n)) / q)
        ev = evaluate(theta, y, FS)
        b = uncertainty_budget(ev, reference=ReferenceData(resolution_deg=q))
        hits += b.interval[0] <= truth <= b.interval[1]
        flagged += any(d["code"] == "motion_repeats" for d in ev.finding_details)
    return truth, _share(hits, records), flagged / records


def main_coverage(records, durations, seed):
    print(f"{records} records per case; coverage of the budget's 95 % interval of σ")
    print(f"{'case':<26} {'T':>6} {'stated s':>10} {'unknown':>10}")
    for i, device in enumerate(("white", "narrow")):
        for j, dur in enumerate(durations):
            st, un = noise_coverage(device, dur, records, seed + 10 * i + j)
            label = f"noise s=0.04 on {device} 0.05"
            print(f"{label:<26} {dur / 60:4.0f} m {_fmt(st):>10} {_fmt(un):>10}", flush=True)
    print(f"{'case':<34} {'T':>6} {'truth':>8} {'ensemble':>8} {'cover':>10} {'rep':>5}")
    for i, (noise, q) in enumerate(((0.02, 0.1), (0.01, 0.1), (0.025, 0.1))):
        check = quant_truth(noise, q, seed + 500 + i)
        for periodic in (True, False):
            for j, dur in enumerate(durations):
                truth, cov, rep = quant_coverage(
                    noise, q, dur, records, seed + 100 * i + j + 50 * (not periodic), periodic
                )
                label = f"quant q={q} σ_n={noise}" + ("" if periodic else " aperiodic")
                print(
                    f"{label:<34} {dur / 60:4.0f} m {truth:8.5f} {check:8.5f} "
                    f"{_fmt(cov):>10} {100 * rep:4.0f}%",
                    flush=True,
                )


def paired_bench(case, duration_s, records, seed, method="blackman-tukey"):
    """On each record with bench errors and a device exactly at the limit: passed with the
    budget, without it, with the budget less its reference row, and with no bench errors at
    all (the same device error against the exact motion) — the rows' own effect on the risk,
    free of the record-to-record scatter that separates two cells."""
    proc = PROCESSES[case]
    n = int(duration_s * FS)
    rng = np.random.default_rng(seed)
    keys = ("budget", "none", "no reference row", "no bench errors")
    passed = dict.fromkeys(keys, 0)
    for _ in range(records):
        e = proc.draw(n, rng)
        kappa = rng.uniform(-BENCH.scale_error, BENCH.scale_error)
        delta = rng.uniform(-BENCH.timing_s, BENCH.timing_s)
        sr = BENCH.u_ref_deg * math.sqrt(rng.uniform())
        theta, shifted = motion(n, rng, delta)
        x = (1 + kappa) * shifted + sr * rng.standard_normal(n)
        y = theta + SIGMA_L * e
        ev = evaluate(x, y, FS, method=method)
        b = uncertainty_budget(ev, reference=BENCH, motion=motion_statistics(x, y, FS))
        rows = b.to_dict()
        rows["rows"] = [r for r in rows["rows"] if r["key"] != "reference"]
        passed["budget"] += _decide(ev, 1.0, b).verdict == "pass"
        passed["none"] += _decide(ev, 1.0, None).verdict == "pass"
        passed["no reference row"] += _decide(ev, 1.0, rows).verdict == "pass"
        exact = evaluate(theta, y, FS, method=method)
        passed["no bench errors"] += _decide(exact, 1.0, None).verdict == "pass"
    return {k: _share(v, records) for k, v in passed.items()}


def main_paired(records, durations, cases, seed):
    print(f"{records} records per case, bench errors, device at 1.00 × σ_L: share passed")
    print(f"{'case':<12} {'T':>6} {'budget':>10} {'none':>10} {'no ref row':>10} {'no bench':>10}")
    for i, name in enumerate(cases):
        for j, dur in enumerate(durations):
            r = paired_bench(name, dur, records, seed + 10 * i + j)
            cells = " ".join(f"{_fmt(v):>10}" for v in r.values())
            print(f"{name:<12} {dur / 60:4.0f} m {cells}", flush=True)


def _fmt(p):
    return f"{100 * p[0]:5.1f}±{100 * p[1]:3.1f}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--records", type=int, default=200, help="records per case (default 200)")
    ap.add_argument("--quick", action="store_true", help="smoke run: 2 cases, 5 min, BT")
    ap.add_argument("--seed", type=int, default=18018)
    ap.add_argument("--cases", default=",".join(PROCESSES))  # white: for the mean
    ap.add_argument("--durations", default="120,300,900", help="seconds, comma-separated")
    ap.add_argument("--methods", default="blackman-tukey,welch")
    ap.add_argument("--bench", default="no,yes", help="bench errors: no, yes or both")
    ap.add_argument(
        "--coverage", action="store_true", help="reference-noise and quantisation coverage"
    )
    ap.add_argument(
        "--paired",
        action="store_true",
        help="bench errors: the budget, no budget and no reference row on the same records",
    )
    args = ap.parse_args(argv)
    if args.paired:
        durations = [float(v) for v in args.durations.split(",")]
        cases = ["narrow"] if args.quick else args.cases.split(",")
        main_paired(40 if args.quick else args.records, durations, cases, args.seed)
        return
    if args.coverage:
        durations = [float(v) for v in args.durations.split(",")]
        main_coverage(40 if args.quick else args.records, durations, args.seed)
        return
    if args.quick:
        records, cases, durations = 40, ["narrow", "narrow+120s"], [300.0]
        methods, benches = ["blackman-tukey"], [False, True]
    else:
        records, cases = args.records, args.cases.split(",")
        durations = [float(v) for v in args.durations.split(",")]
        methods = args.methods.split(",")
        benches = [v == "yes" for v in args.bench.split(",")]
    print(
        f"{records} records per case, fs = {FS:g} Hz, guarded rule, σ_L = {SIGMA_L}°, "
        f"L_μ = {MEAN_L}°; target pass ≤ 2.5 % (+1 SE) at ≥ 1.00 σ_L"
    )
    head = (
        f"{'case':<12} {'T':>6} {'meth':<5} {'bench':<5} {'pass@1.00':>10} {'pass@1.05':>10} "
        f"{'pass@1.10':>10} {'FR@0.8':>10} {'stated':>7} {'meas':>7} "
        f"{'μcov':>10} {'μpass@1.1':>10} {'μFR@0.8':>10}"
    )
    print(head)
    print("-" * len(head))
    t0 = time.perf_counter()
    for i, name in enumerate(cases):
        for j, dur in enumerate(durations):
            for m, method in enumerate(methods):
                for b in benches:
                    seed = args.seed + 1000 * i + 100 * j + 10 * m + b
                    r = run_case(name, dur, method, b, records, seed)
                    fr = (1 - r["pass"][0.8][0], r["pass"][0.8][1])
                    ok = r["acc_false"] >= 3
                    stated = f"{100 * r['stated']:6.2f}%" if ok else f"{'—':>7}"
                    meas = f"{100 * r['meas']:6.2f}%" if ok else f"{'—':>7}"
                    mean = (
                        f"{_fmt(r['mcov']):>10} {_fmt(r['mpass']):>10} {_fmt(r['mfr']):>10}"
                        if "mcov" in r
                        else ""
                    )
                    lr, lf, ln = r["log"]
                    if ln:
                        mean += f"  logU: {100 * lr:5.2f}% vs {100 * lf / ln:5.2f}% ({lf}/{ln})"
                    print(
                        f"{r['case']:<12} {r['T']:>6} {r['method']:<5} {r['bench']:<5} "
                        f"{_fmt(r['pass'][1.0]):>10} {_fmt(r['pass'][1.05]):>10} "
                        f"{_fmt(r['pass'][1.1]):>10} {_fmt(fr):>10} {stated} {meas} {mean}",
                        flush=True,
                    )
    print(f"{time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
