"""``python -m analysis sequential``: replay a finished log as if it were live.

The log is read and aligned as ``evaluate`` does, then fed to
:class:`analysis.sequential.SequentialMonitor` look by look; the output says when and why the
run would have stopped (or that the fixed-length rule decided at the end), and every look.
"""

from __future__ import annotations

import json

from analysis.errors import AnalysisError
from analysis.estimators import method_name

__all__ = ["add_parser", "command"]


def add_parser(sub) -> None:
    """Register the ``sequential`` subcommand on an argparse subparsers object."""
    from analysis.cli import log_args  # not at the top: analysis.cli imports this module

    s = sub.add_parser(
        "sequential",
        help="replay a log as if live: when a sequential decision on σ would have stopped",
        description="Sequential decision on k·σ (and |mean|) against a tolerance: looks fixed "
        "before the run, O'Brien–Fleming (or Pocock) α-spending on the error's effective "
        "degrees of freedom ν (Lan & DeMets 1983; Jennison & Turnbull 2000); undecided at "
        "the end, the fixed-length rule decides.",
    )
    log_args(s)  # the logs, their alignment and the estimator, as ``evaluate`` reads them
    s.add_argument("--limit", type=float, required=True, metavar="L", help="limit on k·σ, deg")
    s.add_argument("--k", type=float, default=1.0, help="the limit applies to k·σ (default 1)")
    s.add_argument("--mean-limit", type=float, metavar="DEG", help="limit on |mean|, deg")
    s.add_argument(
        "--rule",
        choices=["guarded", "non_binary"],
        default="guarded",
        help="rule of the final look (default guarded, α = 2.5 %%)",
    )
    s.add_argument("--spending", choices=["obrien-fleming", "pocock"], default="obrien-fleming")
    s.add_argument(
        "--looks",
        type=int,
        metavar="N",
        help="equally spaced looks (default: 0.2, 0.3, 0.4, 0.5 of the run and its end)",
    )
    s.add_argument("--look-times", metavar="S,S,…", help="look times, s (the last look is the end)")
    s.add_argument("--min-duration", type=float, metavar="S", help="no look before, s")
    s.add_argument("--min-dof", type=float, metavar="NU", help="no look below this ν")
    s.add_argument(
        "--duration", type=float, metavar="S", help="planned run, s (default the log's length)"
    )
    s.add_argument("--planned-dof", type=float, metavar="NU", help="ν expected at the end")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.set_defaults(func=command)


def command(args) -> str:
    from analysis.cli import load_log_pair
    from analysis.sequential import MIN_DOF, decide_sequentially

    looks = args.looks
    if args.look_times:
        try:
            looks = [float(v) for v in args.look_times.split(",") if v.strip()]
        except ValueError as err:
            raise AnalysisError(f"--look-times: expected seconds, got {args.look_times!r}") from err
    pair = load_log_pair(args)
    r = decide_sequentially(
        pair.x,
        pair.y,
        pair.fs,
        k=args.k,
        sigma_limit=args.limit,
        mean_limit=args.mean_limit,
        rule=args.rule,
        looks=looks,
        min_duration_s=args.min_duration,
        min_dof=MIN_DOF if args.min_dof is None else args.min_dof,
        spending=args.spending,
        planned_dof=args.planned_dof,
        duration_s=args.duration,
        evaluate_options={"method": method_name(args.method), "heading": bool(pair.heading)},
    )
    d = r.to_dict()
    if args.json:
        return json.dumps(d, ensure_ascii=False, allow_nan=False, indent=2)
    return table(d)


def table(d: dict) -> str:
    """The plain-text report of a :meth:`SequentialDecision.to_dict`."""
    des = d["design"]
    lines = [
        f"sequential decision: {des['name']} ({des['reference']})",
        f"design        α = {100 * des['alpha']:g} % per side, {des['n_looks']} looks, "
        f"none before {des['min_duration_s']:.0f} s or ν < {des['min_dof']:g}; "
        f"planned {des['duration_s']:.0f} s; final look: fixed-length {des['rule']} rule",
        f"tolerance     k·σ ≤ {des['sigma_limit']:g}° (k = {des['k']:g})"
        + ("" if des["mean_limit"] is None else f", |mean| ≤ {des['mean_limit']:g}°"),
        f"{'t, s':>8} {'state':<10} {'k·σ̂, °':>9} {'ν':>7} {'α′':>9} {'pass ≤':>8} "
        f"{'fail ≥':>8} {'P(>L)':>9}",
    ]
    for h in d["history"]:
        sigma = "" if h["sigma"] is None else f"{des['k'] * h['sigma']:9.4g}"
        lines.append(
            f"{h['t_s']:8.1f} {h['state']:<10} {sigma:>9} {_g(h['dof']):>7} "
            f"{_g(h['nominal_alpha']):>9} {_g(h['lower_bound']):>8} {_g(h['upper_bound']):>8} "
            f"{_g(h['p_exceeds']):>9}"
        )
    if d["verdict"] == "continue":
        when = f"ran to the end ({d['duration_s']:.0f} s)"
    else:
        when = f"stopped at {d['stop_s']:.1f} s ({100 * d['stop_fraction']:.0f} % of the run)"
    lines += [
        f"verdict       {d['outcome']}: {when}",
        f"why           {d['text']}",
        f"α spent       {_g(d['alpha_spent']['pass'])} per side, by the looks up to the decision",
    ]
    return "\n".join(lines)


def _g(v):
    return "—" if v is None else f"{v:.3g}"
