"""Type-test subcommands of ``python -m analysis`` (issue 23): one per test.

``follow-up``, ``course-change``, ``settling``, ``static``, ``output``, ``swirl``,
``card-settling`` and ``band-peak``. Each reads its log(s), runs the pure function of
:mod:`analysis.typetests` and prints a short table, or one JSON object with ``--json``
(never NaN or infinity). Pair tests read a CSV with time, reference and device columns, or a
device log with ``--bench`` (aligned as ``evaluate`` aligns them,
:func:`analysis.prepare.load_pair`); single-record tests read the device column (CSV) or the
heading (NMEA). Nothing here imports numpy before a command runs.
"""

from __future__ import annotations

import argparse
from typing import Any

from analysis import __version__

__all__ = ["add_parsers"]

RULE_CHOICES = ("simple", "guarded", "non_binary")


def add_parsers(sub) -> None:
    """Add the type-test subcommands to an argparse subparsers object."""
    f = _pair_parser(
        sub,
        "follow-up",
        "follow-up error on turntable plateaus",
        "Follow-up error (ISO 22090-1 5.3.4, MSC.116(73)): the device's error on "
        "each plateau of constant rate, less its static offset at rest.",
    )
    _number(
        f,
        "--rate",
        "DEG/S",
        "plateau rate to evaluate, °/s (repeat)",
        action="append",
        required=True,
    )
    _number(
        f,
        "--tolerance",
        None,
        "plateau: |rate| within this fraction of --rate (default 0.05)",
        default=0.05,
    )
    f.set_defaults(func=_cmd_follow_up)

    c = _pair_parser(
        sub,
        "course-change",
        "transient of a rapid 180° course change",
        "Rapid course change (ISO 22090-1 5.3.3 ±4.5°; A.821(19) 4.2.3 ±3° for "
        "high-speed craft): the largest error from the turn's start on.",
    )
    c.set_defaults(func=_cmd_course_change)

    s = sub.add_parser(
        "settling",
        help="gyro settling time and settle point",
        description="Settling (ISO 22090-1 3.10–3.12; A.821(19) 4.1): three "
        "readings 30 min apart within 0.7°; settle point = mean of 10 readings "
        "20 min apart; error ≤ 0.75°·sec φ, RMS < 0.25°·sec φ.",
    )
    _single_args(s)
    _number(s, "--latitude", "DEG", required=True)
    _number(
        s, "--true-heading", "DEG", "true heading of the lubber line (for the settle point error)"
    )
    _number(s, "--u-true", "DEG", "standard uncertainty of the true heading, deg", default=0.0)
    _number(
        s,
        "--reading-window",
        "S",
        "a reading is the mean over this window (default: one sample)",
        default=0.0,
    )
    _common_args(s)
    s.set_defaults(func=_cmd_settling)

    st = _pair_parser(
        sub,
        "static",
        "static error on N headings and deviation fit A–E",
        "Static error (MSC.116(73) ±1.0°; ISO 22090-2 ±1.0° (95 %) on ≥ 4 "
        "equidistant headings; magnetic class A ±0.5°, B ±1.5°) and the fit "
        "δ(ψ) = A + B sin ψ + C cos ψ + D sin 2ψ + E cos 2ψ.",
    )
    _number(st, "--min-hold", "S", default=10.0)
    _number(st, "--settle", "S", "left out at the start of each hold, s", default=5.0)
    st.set_defaults(func=_cmd_static)

    o = sub.add_parser(
        "output",
        help="NMEA output: step, rate, jitter, alerts",
        description="Output checks of a device's NMEA log: quantisation step, "
        "sentence rate and jitter, transmission + resolution error (< 0.2°, "
        "MSC.116(73)), and the 'Power fail'/'System fault' alerts after a power "
        "cut (ISO/DIS 22090-1:2025 Annex A, a draft).",
    )
    o.add_argument("log", help="device NMEA log")
    o.add_argument("--sentence", help="heading sentence kind (HDT, THS…)")
    _number(o, "--power-cut", "S", "when the bench cut the power, s on the log's time base")
    _number(o, "--alert-window", "S", default=30.0)
    _common_args(o)
    o.set_defaults(func=_cmd_output)

    w = _pair_parser(
        sub,
        "swirl",
        "swirl error of a magnetic compass (6°/s over 180°)",
        "Swirl (ISO 25862 4.5.4, numbering of the 2006 DIS): the card's deflection "
        "from the meridian once the bowl has turned 180° at 6°/s, within (108/H)°.",
    )
    _number(w, "--field", "UT", "horizontal field H at the compass, µT", required=True)
    _number(w, "--rate", "DEG/S", default=6.0)
    w.set_defaults(func=_cmd_swirl)

    cs = sub.add_parser(
        "card-settling",
        help="card return after a 90° deflection",
        description="Card settling (ISO 22090-2:2014 5.6): the card deflected "
        "90°, held, released; time to return finally within 1°; mean of the "
        "records (one per side).",
    )
    cs.add_argument("logs", nargs="+", metavar="LOG", help="one card record per side")
    _number(cs, "--fs", None, "rate of a log without time, Hz")
    _number(cs, "--band", "DEG", default=1.0)
    _number(cs, "--limit", "S", "the limit, s (the ISO 22090-2 preset holds no number)")
    _common_args(cs)
    cs.set_defaults(func=_cmd_card_settling)

    b = _pair_parser(
        sub,
        "band-peak",
        "peak amplitude of the dynamic error per band",
        "Dynamic error in the standards' words (MSC.116(73); ISO 22090-1 5.3.2): "
        "peak amplitude ≤ 1.5°, and ≤ 0.5° above 0.033 Hz, beside 2σ.",
    )
    _number(b, "--split", "HZ", default=0.033)
    _number(b, "--latitude", "DEG")
    b.set_defaults(func=_cmd_band_peak)

    g = sub.add_parser(
        "simulate-typetest",
        help="write the records of a simulated type test",
        description="Write every record of a complete type test of a simulated "
        "gyro-compass or magnetic compass (CSV tables, an NMEA output log) into "
        "a folder, deterministic given --seed; print the commands that test them.",
    )
    g.add_argument("--kind", choices=["gyro", "compass"], required=True)
    g.add_argument("--out", required=True, metavar="DIR")
    g.add_argument("--seed", type=int, default=1)
    g.add_argument("--json", action="store_true", help="print one JSON object")
    g.set_defaults(func=_cmd_simulate_typetest)


def _common_args(p) -> None:
    p.add_argument("--preset", help="limits preset (see docs/architecture/typetests.md)")
    p.add_argument(
        "--rule",
        choices=RULE_CHOICES,
        default="simple",
        help="ILAC-G8 decision rule (default simple)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _number(p, flag: str, metavar: str | None, help_: str | None = None, **kwargs) -> None:
    """A numeric option (``type=float``): its flag, the unit it is read in, its words."""
    p.add_argument(flag, type=float, metavar=metavar, help=help_, **kwargs)


def _single_args(p) -> None:
    p.add_argument("log", help="CSV with time and device columns, or an NMEA log")
    _number(p, "--fs", None, "rate of a log without time, Hz")


def _pair_parser(sub, name, help_, description) -> argparse.ArgumentParser:
    p = sub.add_parser(name, help=help_, description=description)
    p.add_argument("log", help="device log; alone: a CSV with time, reference, device columns")
    p.add_argument("--bench", metavar="FILE", help="bench/reference log on its own clock")
    _number(p, "--fs", None, "uniform rate of the aligned pair, Hz")
    _number(p, "--resolution-ref", "DEG", "reference reading step, deg (enters U)", default=0.0)
    _number(p, "--resolution-dev", "DEG", "device reading step, deg (enters U)", default=0.0)
    _common_args(p)
    return p


# --------------------------------------------------------------------------------------------


def _pair(args):
    from analysis.prepare import load_pair

    return load_pair(args.log, args.bench, heading=True, fs=args.fs)


def _pair_options(args) -> dict:
    """The options every pair test takes: its preset and decision rule, and the reading
    steps that enter its U (``--resolution-ref``, ``--resolution-dev``)."""
    return {
        "preset": args.preset,
        "rule": args.rule,
        "resolution_ref_deg": args.resolution_ref,
        "resolution_dev_deg": args.resolution_dev,
    }


def _pair_test(args, test, pair=None, **kwargs):
    """`test` run on the aligned pair (read from ``args`` unless given) with its own
    `kwargs` and :func:`_pair_options`."""
    pair = _pair(args) if pair is None else pair
    return test(pair.x, pair.y, pair.fs, **kwargs, **_pair_options(args))


def _report(args, kind: str, r, head: list[str], checks) -> str:
    """:func:`_emit` of one result: its `head` lines, then its checks."""
    return _emit(args, kind, [r], [*head, *_checks(checks)])


def _single(path, fs):
    """The device heading of one log on a uniform grid (linear resampling of the unwrapped
    heading when the log's steps differ by more than 1 %)."""
    import numpy as np

    from analysis.errors import AnalysisError
    from analysis.readers import read_log

    rec = read_log(path, fs=fs)
    ch = rec.channels.get("device") or rec.channels.get("heading")
    if ch is None:
        if len(rec.channels) != 1:
            raise AnalysisError(
                f"{path}: no device or heading channel (found {', '.join(rec.channels)})"
            )
        ch = next(iter(rec.channels.values()))
    dt = np.diff(ch.t)
    step = float(np.median(dt))
    if np.max(np.abs(dt - step)) <= 0.01 * step:
        return ch.values, 1.0 / step
    grid = np.arange(ch.t[0], ch.t[-1] + 1e-9, step)
    return np.mod(np.interp(grid, ch.t, np.unwrap(ch.values, period=360.0)), 360.0), 1 / step


def _emit(args, kind: str, results: list, lines: list[str]) -> str:
    from analysis.cli import _dumps

    if args.json:
        body: Any = [r.to_dict() for r in results] if len(results) != 1 else results[0].to_dict()
        return _dumps({"analysis_version": __version__, "test": kind, "result": body})
    return "\n".join(lines)


def _checks(checks) -> list[str]:
    out = []
    for c in checks:
        lim = "—" if c.limit is None else f"{c.limit:.4g}"
        u = "" if not c.U else f" ± {c.U:.2g}"
        val = "—" if c.value != c.value else f"{c.value:.4g}"
        out.append(
            f"  {c.name:<24} {val}{u} {c.unit} (limit {lim}) {c.verdict}"
            + (f" [{c.source}]" if c.source else "")
        )
    return out


def _cmd_follow_up(args) -> str:
    from analysis.typetests import follow_up

    pair = _pair(args)
    results, lines = [], []
    for rate in args.rate:
        r = _pair_test(args, follow_up, pair, rate_dps=rate, tolerance=args.tolerance)
        results.append(r)
        lines.append(
            f"rate {rate:g}°/s: plateau {r.plateau_s:.1f} s at "
            f"{r.plateau_rate_dps:.4g}°/s, follow-up error {r.follow_up_error_deg:.4g}°"
            f" (lag {r.lag_s:.4g} s, offset {r.offset_deg:.4g}°) — {r.verdict}"
        )
        lines += _checks([r.check])
    return _emit(args, "follow_up", results, lines)


def _cmd_course_change(args) -> str:
    from analysis.typetests import course_change

    r = _pair_test(args, course_change)
    head = (
        f"turn {r.turn_deg:.1f}° at up to {r.peak_rate_dps:.3g}°/s "
        f"({r.turn_start_s:.1f}–{r.turn_end_s:.1f} s): transient {r.transient_error_deg:.4g}°"
        f" at {r.transient_at_s:.1f} s, residual {r.residual_deg:.3g}° — {r.verdict}"
    )
    return _report(args, "course_change", r, [head], r.checks)


def _cmd_settling(args) -> str:
    from analysis.typetests import settling

    h, fs = _single(args.log, args.fs)
    r = settling(
        h,
        fs,
        latitude_deg=args.latitude,
        true_heading_deg=args.true_heading,
        u_true_deg=args.u_true,
        preset=args.preset,
        rule=args.rule,
        reading_window_s=args.reading_window,
    )
    if r.settled and r.settling_time_s is not None:
        head = f"settled after {r.settling_time_s / 3600:.3f} h (band {r.band_deg:.3g}°)"
        if r.settle_point_deg is not None:
            head += f"; settle point {r.settle_point_deg:.3f}°, RMS {r.rms_deg:.3g}°"
    else:
        head = "not settled within the record"
    return _report(args, "settling", r, [f"{head} — {r.verdict}"], r.checks)


def _cmd_static(args) -> str:
    from analysis.typetests import static_error

    r = _pair_test(args, static_error, min_hold_s=args.min_hold, settle_s=args.settle)
    lines = [
        f"{len(r.headings_deg)} headings ({'equidistant' if r.equidistant else 'uneven'})"
        f": max |δ| {r.static_error_deg:.4g}°, 95 % {r.static_error_95_deg:.4g}° — "
        f"{r.verdict}"
    ]
    lines += [
        f"  ψ {p:7.2f}°  δ {d:+.4f}°" for p, d in zip(r.headings_deg, r.errors_deg, strict=True)
    ]
    if r.fit is not None:
        lines.append(
            "  fit "
            + ", ".join(f"{k} {v:+.4f}°" for k, v in r.fit.coefficients_deg.items())
            + f" (residual RMS {r.fit.residual_rms_deg:.3g}°)"
        )
    return _report(args, "static", r, lines, r.checks)


def _cmd_output(args) -> str:
    from analysis.typetests import output_check, read_output_log

    log = read_output_log(args.log, sentence=args.sentence)
    r = output_check(
        log,
        power_cut_s=args.power_cut,
        alert_window_s=args.alert_window,
        preset=args.preset,
        rule=args.rule,
    )
    step = "—" if r.step_deg is None else f"{r.step_deg:.4g}°"
    head = [
        f"{r.n} sentences, {r.mean_rate_hz:.4g} Hz ({r.readings_per_second:g}/s), jitter "
        f"{r.jitter_s * 1000:.3g} ms, longest gap {r.max_interval_s:.3g} s",
        f"step {step} ({r.decimals} decimals), transmission error "
        f"{r.transmission_error_deg:.3g}° ({r.transmission_basis}); "
        f"{len(r.alerts)} alert sentences — {r.verdict}",
    ]
    return _report(args, "output", r, head, r.checks)


def _cmd_swirl(args) -> str:
    from analysis.typetests import swirl

    r = _pair_test(args, swirl, field_ut=args.field, rate_dps=args.rate)
    head = (
        f"bowl turned {r.turn_deg:.1f}° at {r.rate_dps:.3g}°/s: swirl {r.swirl_error_deg:.4g}"
        f"° (max {r.max_deflection_deg:.4g}°), H = {r.field_ut:g} µT — {r.verdict}"
    )
    return _report(args, "swirl", r, [head], [r.check])


def _cmd_card_settling(args) -> str:
    from analysis.typetests import card_settling

    recs, rates = zip(*(_single(p, args.fs) for p in args.logs), strict=True)
    fs = rates[0]
    r = card_settling(
        list(recs), fs, band_deg=args.band, limit_s=args.limit, preset=args.preset, rule=args.rule
    )
    head = (
        f"card settling {r.settling_time_s:.3g} s (each: "
        f"{', '.join(f'{t:.3g}' for t in r.times_s)} s) — {r.verdict}"
    )
    return _report(args, "card_settling", r, [head], [r.check])


def _cmd_band_peak(args) -> str:
    from analysis.typetests import band_peak_amplitude
    from analysis.typetests._common import heading_error

    pair = _pair(args)
    r = band_peak_amplitude(
        heading_error(pair.x, pair.y),
        pair.fs,
        split_hz=args.split,
        latitude_deg=args.latitude,
        **_pair_options(args),
    )
    head = (
        f"peak {r.peak_deg:.4g}° (2σ {r.two_sigma_deg:.4g}°); above {r.split_hz:g} Hz: "
        f"peak {r.band_peak_deg:.4g}°, envelope {r.band_envelope_peak_deg:.4g}°, Rice "
        f"{r.band_rice_peak_deg:.4g}°, 2σ {r.band_two_sigma_deg:.4g}° — {r.verdict}"
    )
    return _report(args, "band_peak", r, [head], r.checks)


def _cmd_simulate_typetest(args) -> str:
    from analysis.cli import _dumps
    from analysis.simulate_typetests import type_test_records, write_type_test

    written = write_type_test(args.kind, args.out, seed=args.seed)
    dev = type_test_records(args.kind, seed=args.seed)["device"]
    names = {p.stem: str(p) for p in written}
    if args.kind == "gyro":
        cmds = [
            f"follow-up {names['ramps']} --rate 10 --rate 20",
            f"course-change {names['course_change']}",
            f"settling {names['settling']} --latitude {dev['latitude_deg']:g} "
            f"--true-heading {dev['true_heading_deg']:g}",
            f"static {names['static']}",
            f"output {names['output']} --power-cut {dev['power_cut_s']:g} --preset a821-hsc",
        ]
    else:
        cmds = [
            f"follow-up {names['ramps']} --rate 20 --preset iso22090-2",
            f"static {names['static']} --preset iso25862-b",
            f"swirl {names['swirl']} --field {dev['field_ut']:g}",
            f"card-settling {names['card_left']} {names['card_right']} --limit 60",
        ]
    cmds = [f"python -m analysis {c}" for c in cmds]
    if args.json:
        return _dumps(
            {
                "analysis_version": __version__,
                "kind": args.kind,
                "seed": args.seed,
                "device": dev,
                "written": list(names.values()),
                "commands": cmds,
            }
        )
    return "\n".join([f"written   {w}" for w in names.values()] + [f"test      {c}" for c in cmds])
