"""Command line: ``python -m analysis evaluate | deterministic | profile | program | simulate |
validate | sequential`` and the type tests (``follow-up``, ``course-change``, ``settling``,
``static``, ``output``, ``swirl``, ``card-settling``, ``band-peak``: :mod:`analysis.cli_typetests`).

Every subcommand has ``--help``. Results go to stdout (a short table, or one JSON object with
``--json``); errors go to stderr as one line, with exit status 2 and nothing on stdout.
``validate`` exits with status 1 when a reference case fails.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path
from typing import Any

from analysis import __version__, cli_sequential
from analysis.cli_typetests import add_parsers as add_typetest_parsers
from analysis.errors import AnalysisError
from analysis.estimators import ESTIMATOR_ALIASES, ESTIMATORS, method_name
from analysis.options import AnalysisOptions

__all__ = ["build_parser", "main"]

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_ERROR = 2

#: ``--method`` accepts the canonical estimator names and their aliases (``bt``).
_METHODS = sorted((*ESTIMATORS, *ESTIMATOR_ALIASES))
_HEADER_RE = re.compile(
    r"^\s*#\s*(period_s|period|amplitude_deg|amplitude)\s*[:=]\s*([0-9.]+)", re.I
)


# --------------------------------------------------------------------------------------------
# entry point


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit status (0, or 2 on a bad file or option)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        out = args.func(args)
    except (AnalysisError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_ERROR
    text, status = out if isinstance(out, tuple) else (out, EXIT_OK)
    sys.stdout.write(text if text.endswith("\n") else text + "\n")
    return status


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser of all subcommands."""
    p = argparse.ArgumentParser(
        prog="python -m analysis",
        description="dynerr analysis: dynamic-mode error of navigation devices on a motion "
        "bench (spectral method of Gryazin & Belova 2025, and the deterministic method).",
    )
    p.add_argument("--version", action="version", version=f"dynerr analysis {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_evaluate(sub)
    _add_deterministic(sub)
    _add_profile(sub)
    _add_program(sub)
    _add_simulate(sub)
    add_typetest_parsers(sub)
    _add_validate(sub)
    cli_sequential.add_parser(sub)
    return p


def _add_evaluate(sub) -> None:
    e = sub.add_parser(
        "evaluate",
        help="σ of a device's error by the spectral method",
        description="Evaluate a bench run: reference x and device y → error ε = y − x, its "
        "correlation function (formula 2), PSD (formula 1, deg²/Hz), σ, mean, RMS, CI and "
        "the drift / motion / noise split.",
    )
    log_args(e)
    e.add_argument(
        "--compensate-latency",
        action="store_true",
        help="shift the device by the estimated latency before evaluating",
    )
    e.add_argument(
        "--max-gap",
        type=float,
        metavar="S",
        help="a time step longer than this is a hole, s (default: the larger of "
        "5 median steps and 0.25 s)",
    )
    e.add_argument(
        "--on-gap",
        choices=["refuse", "split"],
        default="refuse",
        help="a hole in time: refuse the log (default) or evaluate the longest part between holes",
    )
    e.add_argument("--window", help="BT lag window: parzen (default), tukey-hanning, bartlett")
    e.add_argument(
        "--max-lag",
        type=float,
        metavar="S",
        help="BT maximum lag, s (default a tenth of the record)",
    )
    e.add_argument(
        "--resolution",
        type=float,
        metavar="HZ",
        help="requested resolution, Hz (instead of --max-lag / --nperseg)",
    )
    e.add_argument("--nperseg", type=int, help="Welch segment length, samples")
    e.add_argument(
        "--band", type=float, nargs=2, metavar=("F1", "F2"), help="also report σ in this band, Hz"
    )
    e.add_argument(
        "--motion-band",
        type=float,
        nargs=2,
        metavar=("F1", "F2"),
        help="motion band, Hz (default: estimated from the reference's PSD)",
    )
    e.add_argument(
        "--detrend", choices=["constant", "linear"], help="linear: also remove a line from x and y"
    )
    e.add_argument("--arrays", action="store_true", help="with --json: include the curves")
    e.add_argument("--json", action="store_true", help="print one JSON object")
    _budget_args(e)
    _decision_args(e)
    e.set_defaults(func=_cmd_evaluate)


def log_args(p) -> None:
    """The logs and how they are read and aligned (:func:`analysis.prepare.load_pair`), and the
    PSD estimator: the options ``evaluate`` and ``sequential`` share (:func:`load_log_pair`)."""
    p.add_argument(
        "log", help="device log (CSV or NMEA); alone: a CSV with time, reference and device columns"
    )
    p.add_argument("--bench", metavar="FILE", help="bench/reference log on its own clock")
    p.add_argument(
        "--heading", action="store_true", help="headings: wrap the error into (−180°, 180°]"
    )
    p.add_argument("--quantity", help="channel to compare: heading, roll, pitch, course")
    p.add_argument("--unit", help="unit of CSV columns without one (deg, rad, …)")
    p.add_argument(
        "--fs", type=float, help="resample to this rate, Hz (or the rate of a CSV without time)"
    )
    p.add_argument(
        "--rezero",
        action="store_true",
        help="two logs with relative time: take both to start at their first "
        "samples (default: their times are one clock)",
    )
    p.add_argument(
        "--method",
        choices=_METHODS,
        default="bt",
        help="bt = Blackman–Tukey (lag window, default), welch = segment averaging",
    )


def load_log_pair(args, **kwargs):
    """The aligned pair of :func:`log_args`' logs (:func:`analysis.prepare.load_pair`);
    `kwargs` are further options of ``load_pair``."""
    from analysis.prepare import load_pair

    return load_pair(
        args.log,
        args.bench,
        quantity=args.quantity,
        heading=True if args.heading else None,
        unit=args.unit,
        fs=args.fs,
        rezero=args.rezero,
        **kwargs,
    )


def _add_deterministic(sub) -> None:
    d = sub.add_parser(
        "deterministic",
        help="RMS error table of harmonic runs (one sine per log)",
        description="Deterministic method: each LOG is one harmonic run (CSV with time, "
        "reference, device). The period comes from --period, or the file name (…_T5s…, "
        "…period=5…), or a header line '# period_s: 5'; the amplitude likewise (…_A10…, "
        "'# amplitude_deg: 10') or from the fitted bench sine.",
    )
    d.add_argument("logs", nargs="+", metavar="LOG")
    d.add_argument(
        "--period",
        type=float,
        nargs="+",
        metavar="S",
        help="bench period, s: one for all logs or one per log",
    )
    d.add_argument(
        "--amplitude",
        type=float,
        nargs="+",
        metavar="DEG",
        help="nominal amplitude, deg: one for all logs or one per log",
    )
    d.add_argument("--heading", action="store_true", help="headings: wrap the error")
    d.add_argument("--json", action="store_true", help="print one JSON object")
    d.set_defaults(func=_cmd_deterministic)


def _add_profile(sub) -> None:
    pr = sub.add_parser(
        "profile",
        help="a sea-state profile (motion PSD) from a record, a sea state or a table",
        description="Build a sea-state profile, print its summary and optionally write it "
        "as a CSV table f_hz,G_deg2_per_hz (readable back with --table).",
    )
    _profile_args(pr)
    pr.add_argument("--out", metavar="CSV", help="write the profile table here")
    pr.add_argument("--json", action="store_true", help="print one JSON object")
    pr.set_defaults(func=_cmd_profile)


def _add_program(sub) -> None:
    pg = sub.add_parser(
        "program",
        help="a polyharmonic bench program from a profile",
        description="Synthesise a bench program A_i = √(2 G(f_i) Δf_i) with pseudo-random "
        "phases from --seed, within the bench limits; write its time table as CSV.",
    )
    _profile_args(pg)
    _program_args(pg)
    pg.add_argument("--fs", type=float, default=10.0, help="time-table rate, Hz (default 10)")
    pg.add_argument("--out", metavar="CSV", help="write the time table t_s,angle_deg,rate_dps")
    pg.add_argument("--components-out", metavar="CSV", help="write the component table")
    pg.add_argument("--json", action="store_true", help="print one JSON object")
    pg.set_defaults(func=_cmd_program)


def _add_validate(sub) -> None:
    v = sub.add_parser(
        "validate",
        help="run the published reference cases (software validation, ISO/IEC 17025 §7.11)",
        description="Run the reference cases (analytic σ, band σ, the deterministic table, real "
        "logs with pinned results, the budget's Monte Carlo, a coverage check) on this machine "
        "and report each expected and obtained value with its tolerance. Exit status 1 when a "
        "case fails; a case that cannot run here (the real logs are absent) is skipped and the "
        "report is 'incomplete', not 'pass'. The case format: docs/validation/reference-cases.md.",
    )
    v.add_argument("--cases", metavar="DIR", help="folder of case files (default: the published)")
    v.add_argument(
        "--quick", action="store_true", help="fewer Monte Carlo runs and records (seconds)"
    )
    v.add_argument(
        "--case", action="append", default=[], metavar="ID", help="run only this case (repeat)"
    )
    v.add_argument(
        "--real-data",
        metavar="DIR",
        help="folder of the real logs (default $DYNERR_REAL_DATA or ../shared/data/real)",
    )
    v.add_argument("--out", metavar="FILE", help="also write the JSON report to FILE")
    v.add_argument("--json", action="store_true", help="print the JSON report")
    v.set_defaults(func=_cmd_validate)


def _cmd_validate(args) -> tuple[str, int]:
    from analysis.validation import CASES_DIR, format_table, run_pack

    report = run_pack(
        Path(args.cases) if args.cases else CASES_DIR,
        quick=args.quick,
        real_data=Path(args.real_data) if args.real_data else None,
        only=tuple(args.case),
    )
    data = json.dumps(report.to_dict(), indent=2, ensure_ascii=False)
    if args.out:
        Path(args.out).write_text(data + "\n", encoding="utf-8")
    text = data if args.json else format_table(report)
    return text, EXIT_FAILED if report.status == "fail" else EXIT_OK


def _add_simulate(sub) -> None:
    sm = sub.add_parser(
        "simulate",
        help="simulate a device on the bench and write its logs",
        description="Simulate an inclinometer or a magnetic compass on a bench program (from a "
        "profile) or on one sine (--harmonic A T); write CSV or NMEA logs; print the analytic "
        "σ of its error.",
    )
    sm.add_argument("--device", choices=["inclinometer", "compass"], required=True)
    sm.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="device parameter, e.g. noise_deg=0.05 (repeat)",
    )
    sm.add_argument(
        "--harmonic",
        type=float,
        nargs=2,
        metavar=("A", "T"),
        help="one sine of amplitude A deg and period T s instead of a program",
    )
    _profile_args(sm, required=False)
    _program_args(sm, seed_required=False)
    sm.add_argument("--fs", type=float, default=10.0, help="log rate, Hz (default 10)")
    sm.add_argument("--device-seed", type=int, default=1, help="seed of noise and drift")
    sm.add_argument(
        "--base-heading", type=float, help="compass: heading the motion is added to (default 359°)"
    )
    sm.add_argument(
        "--format",
        choices=["csv", "nmea"],
        default="csv",
        help="csv: one file with time, reference, device; nmea: device NMEA log "
        "plus a bench CSV (--bench-out)",
    )
    sm.add_argument("--out", metavar="FILE", required=True, help="log to write")
    sm.add_argument("--bench-out", metavar="CSV", help="bench log for --format nmea")
    sm.add_argument("--json", action="store_true", help="print one JSON object")
    sm.set_defaults(func=_cmd_simulate)


def _profile_args(p, *, required=True):
    g = p.add_argument_group("profile source (one of)")
    src = g.add_mutually_exclusive_group(required=required)
    src.add_argument("--record", metavar="LOG", help="sea-trial record of the angle")
    src.add_argument("--model", choices=["jonswap", "pm"], help="parametric sea state")
    src.add_argument("--table", metavar="CSV", help="table f_hz,G_deg2_per_hz")
    src.add_argument(
        "--paper", action="store_true", help="the demo 100-tonne vessel of the paper's trials"
    )
    g.add_argument("--axis", choices=["roll", "pitch", "yaw"], default="roll")
    g.add_argument("--band", type=float, nargs=2, metavar=("F1", "F2"), help="band, Hz")
    g.add_argument("--name", help="profile name")
    g.add_argument("--channel", help="--record: channel (roll, pitch, heading, reference…)")
    g.add_argument("--record-fs", type=float, help="--record: rate of a log without time, Hz")
    g.add_argument("--hs", type=float, metavar="M", help="--model: significant wave height, m")
    g.add_argument("--tp", type=float, metavar="S", help="--model: peak period, s")
    g.add_argument("--gamma", type=float, default=3.3, help="--model jonswap: peak factor")
    g.add_argument(
        "--roll-period",
        type=float,
        metavar="S",
        help="--model: natural period of the hull's response, s",
    )
    g.add_argument("--damping", type=float, help="--model: damping ratio of that response")
    g.add_argument(
        "--slope-coefficient",
        type=float,
        default=1.0,
        help="--model: effective wave-slope coefficient",
    )


def _program_args(p, *, seed_required=True):
    g = p.add_argument_group("bench program")
    g.add_argument("--seed", type=int, required=seed_required, help="seed of the phases")
    g.add_argument("--components", type=int, help="about how many components")
    g.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="program period, s (default 900; simulate --harmonic: 10 periods, at least 60 s)",
    )
    g.add_argument("--max-angle", type=float, metavar="DEG")
    g.add_argument("--max-rate", type=float, metavar="DEG/S")
    g.add_argument("--max-accel", type=float, metavar="DEG/S2")
    g.add_argument("--f-min", type=float, metavar="HZ")
    g.add_argument("--f-max", type=float, metavar="HZ")
    g.add_argument(
        "--on-exceed",
        choices=["error", "scale"],
        default="error",
        help="beyond a limit: fail (default) or scale the amplitudes down",
    )


# --------------------------------------------------------------------------------------------
# evaluate


def _evaluate_options(args) -> AnalysisOptions:
    """The analysis options ``evaluate``'s flags state, checked as the web app checks a run's
    (:meth:`AnalysisOptions.from_params <analysis.options.AnalysisOptions.from_params>`).

    Raises
    ------
    OptionError
        The refusal the web app gives the same options (its code, option and values).
    """
    flags = {
        "estimator": method_name(args.method),
        "max_lag_s": args.max_lag,
        "resolution_hz": args.resolution,
        "nperseg": args.nperseg,
        "band": args.band,
        "detrend": args.detrend,
        "window": args.window,
        "compensate_latency": args.compensate_latency,
        "max_gap_s": args.max_gap,
        "on_gap": args.on_gap,
    }
    return AnalysisOptions.from_params({k: v for k, v in flags.items() if v is not None})


def _cmd_evaluate(args) -> str:
    from analysis.spectral import check_options, evaluate_pair

    options = _evaluate_options(args)  # before the logs are read: a bad flag costs no parse
    pair = load_log_pair(
        args,
        compensate_latency=bool(options.compensate_latency),
        max_gap_s=options.max_gap_s,
        on_gap=options.on_gap,
    )
    check_options(len(pair.t), pair.fs, options)  # what the record cannot take, as the web
    ev = evaluate_pair(
        pair,
        motion_band=None if args.motion_band is None else tuple(args.motion_band),
        **options.engine_kwargs(),
    )
    d = ev.to_dict(arrays=args.arrays)
    budget = _budget(args, pair, ev)
    if budget is not None:
        d["budget"] = budget.to_dict()
    decision = _decision(args, ev, budget)
    if decision is not None:
        d["decision"] = decision.to_dict()
    if args.json:
        return _dumps(d)
    table = _evaluation_table(d)
    if budget is not None:
        table += "\n" + _budget_table(d["budget"])
    return table if decision is None else table + "\n" + _decision_table(decision)


def _decision_args(p):
    g = p.add_argument_group("statement of conformity (ILAC-G8:09/2019; JCGM 106:2012)")
    g.add_argument("--limit", type=float, metavar="L", help="limit L on k·σ, deg")
    g.add_argument("--k", type=float, default=1.0, help="the limit applies to k·σ (default 1)")
    g.add_argument(
        "--rule",
        choices=["simple", "guarded", "non_binary"],
        default="guarded",
        help="decision rule (default guarded: specific false-accept risk ≤ 2.5 %%)",
    )
    g.add_argument("--mean-limit", type=float, metavar="DEG", help="limit on |mean|, deg")


def _decision(args, ev, budget):
    if args.limit is None:
        if args.mean_limit is not None:
            raise AnalysisError("--mean-limit needs --limit (the limit on k·σ)")
        return None
    from analysis.conformity import decide

    return decide(
        rule=args.rule,
        k=args.k,
        evaluation=ev,
        sigma_limit=args.limit,
        mean_limit=args.mean_limit,
        budget=budget,
    )


def _decision_table(dec) -> str:
    lines = [
        f"statement of conformity ({dec.rule.replace('_', '-')} rule, ILAC-G8:09/2019 §4.2; "
        "risk: JCGM 106:2012 §9.5)",
        f"{'criterion':<11} {'measured':>10} {'limit':>9} {'accept ≤':>9} {'verdict':<17} "
        f"{'P(true > limit)':>15}  basis",
    ]
    for c in dec.criteria:
        name = "k·σ" if c.name == "sigma" else "|mean|" if c.name == "mean" else c.name
        p = "—" if c.p_exceeds is None else f"{100 * c.p_exceeds:.3g} %"
        lines.append(
            f"{name:<11} {c.quantity:>9.4g}° {c.limit:>8.4g}° {c.acceptance_limit:>8.4g}° "
            f"{c.verdict:<17} {p:>15}  {c.basis}"
        )
    risk = "—" if dec.risk_false_accept is None else f"{100 * dec.risk_false_accept:.3g} %"
    lines.append(f"verdict       {dec.verdict}; false-accept risk (summed) {risk}")
    return "\n".join(lines)


def _budget_args(p):
    g = p.add_argument_group(
        "uncertainty budget (GUM; the bench reference's calibration certificate)"
    )
    g.add_argument(
        "--budget",
        action="store_true",
        help="print the uncertainty budget of σ (and add it to --json as 'budget'); "
        "implied by any option below",
    )
    g.add_argument(
        "--ref-u",
        type=float,
        metavar="DEG",
        help="uncertainty of a reference reading, deg (expanded with --ref-k)",
    )
    g.add_argument(
        "--ref-k",
        type=float,
        default=1.0,
        metavar="K",
        help="coverage factor of --ref-u (default 1: a standard uncertainty)",
    )
    g.add_argument(
        "--ref-scale",
        type=float,
        metavar="REL",
        help="reference scale error limit, relative (0.002 = 0.2 %%), rectangular",
    )
    g.add_argument(
        "--timing-u",
        type=float,
        metavar="S",
        help="synchronisation (time-stamping) error limit, s, rectangular",
    )
    g.add_argument(
        "--device-resolution",
        type=float,
        metavar="DEG",
        help="device resolution (quantisation step), deg",
    )
    g.add_argument(
        "--coverage",
        type=float,
        default=0.95,
        metavar="P",
        help="coverage probability of U (default 0.95)",
    )


def _budget(args, pair, ev):
    given = (args.ref_u, args.ref_scale, args.timing_u, args.device_resolution)
    if not args.budget and all(v is None for v in given):
        return None
    from analysis.uncertainty import ReferenceData, motion_statistics, uncertainty_budget

    ref = ReferenceData(
        ref_uncertainty_deg=args.ref_u or 0.0,
        ref_k=args.ref_k,
        scale_error=args.ref_scale or 0.0,
        timing_s=args.timing_u or 0.0,
        resolution_deg=args.device_resolution or 0.0,
        source="command line",
    )
    motion = motion_statistics(pair.x, pair.y, pair.fs, heading=bool(pair.heading))
    return uncertainty_budget(ev, reference=ref, motion=motion, coverage=args.coverage)


def _budget_table(b: dict) -> str:
    lines = [
        "uncertainty budget of σ (GUM, JCGM 100; EA-4/02)",
        f"  {'contribution':<58} type {'distribution':<21} {'u(x_i)':<10} {'c_i':<10} "
        f"{'u_i(σ), °':<10} ν_i",
    ]
    for r in b["rows"]:
        dof = "∞" if r["dof"] is None else f"{r['dof']:.3g}"
        unit = {"deg": "°", "deg²": "deg²", "s": "s", "1": ""}.get(r["unit"], r["unit"])
        lines.append(
            f"  {r['name']:<58} {r['source']:<4} {r['distribution']:<21} "
            f"{r['u_x']:<10.4g} {r['c']:<10.4g} {r['u_sigma_deg']:<10.4g} {dof}"
            + (f"   (u(x) in {unit})" if unit not in ("", "°") else "")
        )
    dof_eff = "∞" if b["dof_eff"] is None else f"{b['dof_eff']:.3g}"
    lines += [
        f"  u_c = {b['u_c_deg']:.4g}°, ν_eff = {dof_eff}, k = {b['k']:.3g} "
        f"({b['k_method']}), U = {b['U_deg']:.4g}° for p = {100 * b['coverage']:g} %",
        f"  interval of σ {b['interval_deg'][0]:.4g}–{b['interval_deg'][1]:.4g}° "
        f"(mean shift {b['shift_deg']:+.3g}°, σ not corrected)",
    ]
    lines += [f"  - {f['text']}" for f in b["findings"]]
    return "\n".join(lines)


def _evaluation_table(d: dict) -> str:
    src = ", ".join(dict.fromkeys(d["sources"])) or "?"
    lines = [
        f"dynerr analysis {d['analysis_version']} — spectral method "
        "(Gryazin & Belova 2025, formulas 1–2)",
        f"record        {src}: n = {d['n']}, fs = {d['fs_hz']:g} Hz, "
        f"{d['duration_s']:.1f} s{', heading' if d['heading'] else ''}",
        f"method        {d['method']} ({d['window']}"
        + (f", max lag {d['max_lag_s']:.4g} s" if d["max_lag_s"] else "")
        + (f", {d['nperseg']} samples per segment" if d["nperseg"] else "")
        + f"), resolution {d['resolution_hz']:.3g} Hz, dof {_g(d['dof'])}",
        f"mean error    {d['mean_deg']:.4g}°",
        f"σ spectral    {d['sigma_deg']:.4g}°   95 % CI {_g(d['sigma_ci95_deg'][0])}–"
        f"{_g(d['sigma_ci95_deg'][1])}° (ν = {_g(d['dof_sigma'])})",
        f"σ time        {d['sigma_time_deg']:.4g}°",
        f"RMS           {d['rms_deg']:.4g}°",
    ]
    if d["latency"] is not None:
        lat = d["latency"]
        state = "compensated" if lat["compensated"] else "not compensated"
        lines.append(f"latency       {_g(lat['latency_s'])} s ({state})")
    lines.append("band          range, Hz          σ, deg   share")
    rows = [(name, d["bands"][name]) for name in ("drift", "motion", "noise")]
    if d["band"] is not None:
        rows.append(("asked", d["band"]))
    for name, b in rows:
        rng = f"{b['f1_hz']:.3g}–{b['f2_hz']:.3g}"
        share = f"{100 * b['fraction']:5.1f} %"
        lines.append(f"  {name:<11} {rng:<18} {b['sigma_deg']:<8.4g} {share}")
    lines.append("findings")
    lines += [f"  - {s}" for s in d["findings"]]
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# deterministic


def _cmd_deterministic(args) -> str:
    from analysis.deterministic import (
        deterministic_table,
        harmonic_cell_from_name,
        harmonic_run,
    )
    from analysis.prepare import load_pair

    periods = _per_file(args.period, args.logs, "--period")
    amps = _per_file(args.amplitude, args.logs, "--amplitude")
    runs = []
    for path, period, amp in zip(args.logs, periods, amps, strict=True):
        head = _header_values(path)
        # The name with its extension: Path.stem would cut "amp2.5_per10s" at its decimals.
        named_amp, named_period = harmonic_cell_from_name(Path(path).name)
        if period is None:
            period = head.get("period") or named_period
        if period is None:
            raise AnalysisError(
                f"{Path(path).name}: no bench period (expected --period, a file name like "
                "…_T5s… or a header line '# period_s: 5')"
            )
        if amp is None:
            amp = head.get("amplitude") or named_amp
        # harmonic_run asks for one whole period itself; a 3 s run may be short
        pair = load_pair(path, heading=True if args.heading else None, min_overlap_s=0.0)
        runs.append(
            harmonic_run(
                pair.t,
                pair.x,
                pair.y,
                period_s=period,
                amplitude_deg=amp,
                heading=pair.heading,
                source=Path(path).name,
            )
        )
    table = deterministic_table(runs)
    d = {"analysis_version": __version__, "method": "deterministic", **table.to_dict()}
    if args.json:
        return _dumps(d)
    header = "amplitude  " + "".join(
        f"{'T = ' + format(p, 'g') + ' s':>12}" for p in d["periods_s"]
    )
    lines = ["RMS error, deg (deterministic method: one sine per run)", header]
    for a, row in zip(d["amplitudes_deg"], d["rms_deg"], strict=True):
        cells = "".join(f"{'—' if v is None else format(v, '.3g'):>12}" for v in row)
        lines.append(f"±{a:<9g}" + cells)
    w = d["worst"]
    lines.append(f"worst: ±{w['amplitude_deg']:g}°, T = {w['period_s']:g} s: {w['rms_deg']:.3g}°")
    lines.append("runs")
    for r in d["runs"]:
        lines.append(
            f"  {r['source']}: T = {r['period_s']:g} s, A = {r['amplitude_x_deg']:.3g}°, "
            f"gain {r['gain']:.4f}, lag {r['phase_lag_deg']:.3g}° ({r['lag_s']:.3g} s), "
            f"RMS {r['rms_error_deg']:.3g}°"
        )
    return "\n".join(lines)


def _per_file(values, logs, flag):
    if values is None:
        return [None] * len(logs)
    if len(values) == 1:
        return values * len(logs)
    if len(values) != len(logs):
        raise AnalysisError(
            f"{flag} has {len(values)} values for {len(logs)} logs (expected one, or one per log)"
        )
    return values


def _header_values(path) -> dict:
    out = {}
    with open(path, encoding="utf-8", errors="replace") as fh:
        for _, line in zip(range(50), fh, strict=False):
            m = _HEADER_RE.match(line)
            if m:
                key = "period" if m.group(1).lower().startswith("period") else "amplitude"
                out[key] = float(m.group(2))
    return out


# --------------------------------------------------------------------------------------------
# profile, program, simulate


def _profile(args):
    from analysis import profiles

    band = None if args.band is None else tuple(args.band)
    if args.paper:
        prof = profiles.paper_vessel_profile(args.axis)
    elif args.model:
        missing = [
            f
            for f, v in (
                ("--hs", args.hs),
                ("--tp", args.tp),
                ("--roll-period", args.roll_period),
                ("--damping", args.damping),
            )
            if v is None
        ]
        if missing:
            raise AnalysisError(f"--model {args.model} needs {', '.join(missing)}")
        prof = profiles.profile_parametric(
            model=args.model,
            hs_m=args.hs,
            tp_s=args.tp,
            gamma=args.gamma,
            roll_period_s=args.roll_period,
            damping=args.damping,
            axis=args.axis,
            band=band,
            slope_coefficient=args.slope_coefficient,
            name=args.name,
        )
    elif args.table:
        prof = profiles.read_profile_csv(args.table, axis=args.axis, band=band, name=args.name)
    else:
        from analysis.readers import read_log

        rec = read_log(args.record, fs=args.record_fs)
        ch = _record_channel(rec, args.channel)
        prof = profiles.profile_from_record(
            ch.values,
            ch.fs,
            axis=args.axis,
            band=band,
            name=args.name or f"{Path(args.record).name} {ch.name}",
        )
    return prof


def _record_channel(rec, name):
    if name is not None:
        if name not in rec.channels:
            raise AnalysisError(
                f"{rec.source}: no channel {name!r} (found {', '.join(rec.channels)})"
            )
        return rec.channels[name]
    for key in ("reference", "roll", "pitch", "heading"):
        if key in rec.channels:
            return rec.channels[key]
    if len(rec.channels) == 1:
        return next(iter(rec.channels.values()))
    raise AnalysisError(
        f"{rec.source}: several channels ({', '.join(rec.channels)}); pick one with --channel"
    )


def _profile_summary(prof) -> dict:
    return {
        "name": prof.name,
        "axis": prof.axis,
        "band_hz": [float(v) for v in prof.band],
        "variance_deg2": float(prof.variance),
        "sigma_deg": float(prof.sigma),
        "peak_hz": float(prof.peak_hz),
        "peak_period_s": float(1 / prof.peak_hz) if prof.peak_hz > 0 else None,
        "n_points": int(prof.f.size),
        "source": prof.source,
    }


def _write_profile_csv(prof, path):
    with open(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(f"# dynerr sea-state profile: {prof.name}\n")
        fh.write(f"# axis: {prof.axis}\n# band_hz: {prof.band[0]:g} {prof.band[1]:g}\n")
        fh.write(f"# sigma_deg: {prof.sigma:.6g}\n")
        fh.write("f_hz,G_deg2_per_hz\n")
        for f, g in zip(prof.f, prof.G, strict=True):
            fh.write(f"{f:.9g},{g:.9g}\n")


def _cmd_profile(args) -> str:
    prof = _profile(args)
    if args.out:
        _write_profile_csv(prof, args.out)
    s = _profile_summary(prof)
    if args.out:
        s["written"] = str(args.out)
    if args.json:
        return _dumps({"analysis_version": __version__, "profile": s})
    lines = [
        f"profile   {s['name']} ({s['axis']}, {s['source']})",
        f"band      {s['band_hz'][0]:.4g}–{s['band_hz'][1]:.4g} Hz, {s['n_points']} points",
        f"σ         {s['sigma_deg']:.4g}° (variance {s['variance_deg2']:.4g} deg²)",
        f"peak      {s['peak_hz']:.4g} Hz (period {_g(s['peak_period_s'])} s)",
    ]
    if args.out:
        lines.append(f"written   {args.out}")
    return "\n".join(lines)


def _program(args, prof):
    from analysis.program import BenchLimits, synthesize_program

    limits = BenchLimits(
        max_angle_deg=args.max_angle,
        max_rate_dps=args.max_rate,
        max_accel_dps2=args.max_accel,
        f_min_hz=args.f_min,
        f_max_hz=args.f_max,
    )
    return synthesize_program(
        prof,
        limits=limits,
        seed=args.seed,
        n_components=args.components,
        duration_s=args.duration or 900.0,
        on_exceed=args.on_exceed,
    )


def _program_summary(prog) -> dict:
    return {
        "program_id": prog.program_id,
        "axis": prog.axis,
        "profile": prog.profile.name,
        "seed": int(prog.seed),
        "n_components": int(prog.n_components),
        "f_range_hz": [float(prog.f_hz[0]), float(prog.f_hz[-1])],
        "duration_s": float(prog.duration_s),
        "sigma_deg": float(prog.sigma),
        "target_sigma_deg": float(math.sqrt(prog.target_variance)),
        "scale": float(prog.scale),
        "peaks": {k: float(v) for k, v in prog.peaks.items()},
        "notes": list(prog.notes),
    }


def _cmd_program(args) -> str:
    prog = _program(args, _profile(args))
    if args.out:
        prog.to_csv(args.fs, path=args.out)
    if args.components_out:
        Path(args.components_out).write_text(prog.components_csv(), encoding="utf-8")
    s = _program_summary(prog)
    if args.json:
        return _dumps({"analysis_version": __version__, "program": s})
    pk = {k: s["peaks"].get(k, float("nan")) for k in ("angle_deg", "rate_dps", "accel_dps2")}
    lines = [
        f"program   {s['program_id']} ({s['axis']}, profile {s['profile']}, seed {s['seed']})",
        f"motion    {s['n_components']} components {s['f_range_hz'][0]:.4g}–"
        f"{s['f_range_hz'][1]:.4g} Hz, period {s['duration_s']:g} s",
        f"σ         {s['sigma_deg']:.4g}° (target {s['target_sigma_deg']:.4g}°, "
        f"scale {s['scale']:.4g})",
        f"peaks     angle {pk['angle_deg']:.4g}°, rate {pk['rate_dps']:.4g}°/s, "
        f"accel {pk['accel_dps2']:.4g}°/s²",
    ]
    lines += [f"note      {n}" for n in s["notes"]]
    if args.out:
        lines.append(f"written   {args.out} (time table at {args.fs:g} Hz)")
    return "\n".join(lines)


def _cmd_simulate(args) -> str:
    from analysis import simulate

    device = simulate.make_device(args.device, **dict(_param(p) for p in args.param))
    if args.harmonic is not None:
        amp, period = args.harmonic
        duration = args.duration or max(10 * period, 60.0)
        run = simulate.simulate_harmonic(
            device,
            amplitude_deg=amp,
            period_s=period,
            fs=args.fs,
            duration_s=duration,
            seed=args.device_seed,
            base_heading_deg=args.base_heading,
        )
    else:
        if not (args.record or args.model or args.table or args.paper):
            raise AnalysisError(
                "simulate needs --harmonic A T or a profile source "
                "(--paper, --model, --table or --record)"
            )
        if args.seed is None:
            raise AnalysisError("simulate on a program needs --seed")
        prog = _program(args, _profile(args))
        run = simulate.simulate_run(
            prog, device, fs=args.fs, seed=args.device_seed, base_heading_deg=args.base_heading
        )
    written = [str(args.out)]
    if args.format == "csv":
        simulate.write_csv(run, args.out)
    else:
        if not args.bench_out:
            raise AnalysisError("--format nmea writes the device log; give --bench-out CSV too")
        simulate.write_pair(run, args.bench_out, args.out)
        written.insert(0, str(args.bench_out))
    s: dict[str, Any] = {
        "device": run.device,
        "source": run.source,
        "n": int(run.t.size),
        "fs_hz": float(run.fs),
        "duration_s": float(run.duration_s),
        "heading": bool(run.heading),
        "sigma_analytic_deg": float(run.sigma_analytic),
        "mean_analytic_deg": float(run.mean_analytic),
        "rms_analytic_deg": float(run.rms_analytic),
        "parts_deg2": {k: float(v) for k, v in run.parts.items()},
        "written": written,
    }
    if args.json:
        return _dumps({"analysis_version": __version__, "simulation": s})
    parts = ", ".join(f"{k} {v:.3g}" for k, v in s["parts_deg2"].items())
    return "\n".join(
        [
            f"simulated {args.device} on {s['source']}: n = {s['n']}, fs = {s['fs_hz']:g} Hz, "
            f"{s['duration_s']:.1f} s",
            f"σ analytic    {s['sigma_analytic_deg']:.4g}°",
            f"mean analytic {s['mean_analytic_deg']:.4g}°",
            f"RMS analytic  {s['rms_analytic_deg']:.4g}°",
            f"parts, deg²   {parts}",
            f"written       {', '.join(written)}",
        ]
    )


def _param(text):
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise AnalysisError(f"--param {text!r}: expected NAME=VALUE")
    try:
        return name, float(value)
    except ValueError:
        return name, value


# --------------------------------------------------------------------------------------------


def _g(v):
    return "—" if v is None else f"{v:.3g}"


def _dumps(d) -> str:
    return json.dumps(d, ensure_ascii=False, allow_nan=False, indent=2, default=_json_default)


def _json_default(o):
    import numpy as np  # not at the top: ``--help`` and parsing errors do not need numpy

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON-serialisable: {type(o).__name__}")
