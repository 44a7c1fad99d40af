"""Sequential decision on σ (issue 21, item 1): boundaries, guards, equality with the fixed rule
at full length, live == offline, degenerate records, and a coarse Monte Carlo that can fail."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.stats
from scipy import signal

from analysis.cli import main
from analysis.conformity import decide
from analysis.errors import AnalysisError
from analysis.profiles import profile_parametric
from analysis.program import BenchLimits, synthesize_program
from analysis.sequential import (
    SequentialMonitor,
    boundary_levels,
    decide_sequentially,
    design_sequential,
    spend,
)
from analysis.spectral import evaluate

FS = 10.0


def _roll(n, rng):
    t = np.arange(n) / FS
    f = np.linspace(0.06, 0.2, 6)
    ph = rng.uniform(0, 2 * np.pi, f.size)
    return 1.5 * np.sin(2 * np.pi * np.outer(t, f) + ph).sum(axis=1)


def _ar1_white(n, rng, sigma):
    """AR(1) of 0.3 s (80 % of the variance) plus white (20 %): process σ exactly `sigma`."""
    phi = math.exp(-1.0 / (FS * 0.3))
    s1 = sigma * math.sqrt(0.8)
    w = s1 * math.sqrt(1 - phi * phi) * rng.standard_normal(n)
    w[0] = s1 * rng.standard_normal()
    return signal.lfilter([1.0], [1.0, -phi], w) + sigma * math.sqrt(0.2) * rng.standard_normal(n)


def _strict_json(d):
    def refuse(token):
        raise ValueError(f"non-finite {token} in JSON")

    return json.loads(json.dumps(d, allow_nan=False), parse_constant=refuse)


# ---- the spending and the boundary -----------------------------------------------------------


def test_spending_functions_are_lan_demets_closed_forms():
    z = scipy.stats.norm.ppf(1 - 0.025 / 2)
    for tau in (0.1, 0.3, 0.5, 0.8):
        assert spend(tau, 0.025) == pytest.approx(2 * scipy.stats.norm.sf(z / math.sqrt(tau)))
        assert spend(tau, 0.025, "pocock") == pytest.approx(
            0.025 * math.log(1 + (math.e - 1) * tau)
        )
    for kind in ("obrien-fleming", "pocock"):
        assert spend(0.0, 0.025, kind) == 0.0
        assert spend(1.0, 0.025, kind) == pytest.approx(0.025, rel=1e-12)


def test_boundary_spends_what_it_says_on_a_brownian_motion():
    """Independent truth: 400 000 Brownian paths observed at unequal information (ν/2 of a
    record whose ν grows unevenly), stopped at the boundary's nominal levels; the share that
    crosses by each look is the cumulative spending α(τ_k), within 3 binomial SE."""
    info = np.array([10.0, 14.0, 30.0, 31.0, 55.0])
    tau = np.array([0.2, 0.3, 0.5, 0.6, 0.9])
    for kind in ("obrien-fleming", "pocock"):
        levels = np.array(boundary_levels(info, tau, alpha=0.025, spending=kind))
        c = scipy.stats.norm.isf(np.where(levels > 0, levels, 1e-300))
        rng = np.random.default_rng(7)
        n = 400_000
        b = np.cumsum(
            np.sqrt(np.diff(info, prepend=0.0))[:, None] * rng.standard_normal((info.size, n)),
            axis=0,
        )
        z = b / np.sqrt(info)[:, None]
        crossed = np.cumsum(z >= c[:, None], axis=0) > 0
        for k in range(info.size):
            target = spend(tau[k], 0.025, kind)
            got = crossed[k].mean()
            se = math.sqrt(target * (1 - target) / n)
            assert abs(got - target) <= 3 * se + 1e-6, (kind, k, got, target)


def test_a_look_without_new_information_spends_nothing():
    levels = boundary_levels([20.0, 20.0, 40.0], [0.3, 0.5, 0.8])
    assert levels[0] > 0 and levels[1] == 0.0 and levels[2] > levels[0]


# ---- the decision ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def record():
    rng = np.random.default_rng(11)
    n = int(600 * FS)
    x = _roll(n, rng)
    return x, rng, n


def test_full_length_is_the_fixed_rule(record):
    x, rng, n = record
    y = x + _ar1_white(n, rng, 0.5) + 0.01
    fixed = decide(
        rule="guarded", k=1, evaluation=evaluate(x, y, FS), sigma_limit=0.5, mean_limit=0.1
    )
    one = decide_sequentially(x, y, FS, k=1, sigma_limit=0.5, mean_limit=0.1, looks=1)
    assert one.verdict == "continue" and one.stop_s is None and one.looks == (600.0,)
    assert one.final.to_dict() == fixed.to_dict()
    assert one.outcome == fixed.verdict
    # with looks: a device exactly at the limit is not stopped; the last look is the same
    # rule on the same record, at the level the spending left (below 2.5 %)...
    seq = decide_sequentially(x, y, FS, k=1, sigma_limit=0.5, mean_limit=0.1)
    last = seq.history[-1]
    assert seq.verdict == "continue" and last.state == "final" and last.t_s == 600.0
    assert seq.fixed_verdict == fixed.verdict
    assert 0.015 < last.nominal_alpha < 0.025 and seq.alpha_spent["pass"] == 0.025
    got, want = seq.final.criterion("sigma"), fixed.criterion("sigma")
    assert got.p_exceeds == want.p_exceeds and got.interval == want.interval
    assert got.acceptance_limit < want.acceptance_limit
    # ... or, asked for, at the full α: then it is the fixed-length decision itself
    full = decide_sequentially(x, y, FS, k=1, sigma_limit=0.5, mean_limit=0.1, final_alpha="full")
    assert full.verdict == "continue" and full.final.to_dict() == fixed.to_dict()


def test_it_never_stops_before_the_minimum_duration_nor_below_min_dof(record):
    x, rng, n = record
    y = x + _ar1_white(n, rng, 0.1)  # far below the limit: certain at the first look
    free = decide_sequentially(x, y, FS, k=1, sigma_limit=0.5, min_duration_s=0, looks=10)
    assert free.verdict == "pass" and free.stop_s == 60.0
    late = decide_sequentially(x, y, FS, k=1, sigma_limit=0.5, min_duration_s=250, looks=10)
    assert late.verdict == "pass" and late.stop_s == 300.0
    assert all(h.state == "too early" for h in late.history[:-1])
    greedy = decide_sequentially(x, y, FS, k=1, sigma_limit=0.5, min_dof=1e9, looks=10)
    assert greedy.verdict == "continue" and greedy.final.verdict == "pass"
    assert {h.reason for h in greedy.history[:-1]} == {"before_min_duration", "below_min_dof"}


def test_the_motion_check_of_a_program_sets_the_earliest_look(record):
    x, rng, n = record
    prof = profile_parametric(hs_m=2.0, tp_s=8.0, roll_period_s=10.0, damping=0.1)
    prog = synthesize_program(
        prof, limits=BenchLimits(), seed=1, duration_s=300.0, on_exceed="scale"
    )
    d = design_sequential(600.0, k=1, sigma_limit=0.5, program=prog, min_duration_s=0)
    lo, hi = prof.band
    lo = prog.f_hz[0] / 2 if lo <= 0 else lo
    assert d.min_duration_s == pytest.approx(max(300.0, 8 / (hi - lo)))
    y = x + _ar1_white(n, rng, 0.1)
    r = decide_sequentially(x, y, FS, k=1, sigma_limit=0.5, program=prog, min_duration_s=0)
    assert r.verdict == "pass" and r.stop_s >= d.min_duration_s


def test_a_device_far_above_the_limit_fails_early(record):
    x, rng, n = record
    y = x + _ar1_white(n, rng, 1.0)
    r = decide_sequentially(x, y, FS, k=2, sigma_limit=1.0)
    assert r.verdict == "fail" and r.stop_s <= 300.0
    st = r.history[-1]
    assert st.reason == "sigma_above_bound" and 2 * st.sigma >= st.upper_bound


def test_live_chunks_give_exactly_the_offline_answer(record):
    x, rng, n = record
    y = x + _ar1_white(n, rng, 0.47) + 0.02
    kw = {"k": 1, "sigma_limit": 0.5, "mean_limit": 0.1, "looks": [90, 150, 240, 333, 480]}
    offline = decide_sequentially(x, y, FS, **kw)
    design = design_sequential(n / FS, **kw)
    mon = SequentialMonitor(FS, design)
    i = 0
    while i < n:
        step = int(rng.integers(1, 700))
        mon.update(x[i : i + step], y[i : i + step])
        i += step
    live = mon.finish()
    assert live.to_dict() == offline.to_dict()
    assert json.dumps(live.to_dict(), allow_nan=False)


def test_the_state_at_any_time_for_a_live_page(record):
    x, rng, n = record
    y = x + _ar1_white(n, rng, 0.1)
    r = decide_sequentially(x, y, FS, k=1, sigma_limit=0.5, looks=10)
    assert r.state_at(10.0).state == "waiting" and r.state_at(10.0).next_look_s == 60.0
    between = r.state_at(75.0)
    assert between.state == "too early" and between.t_s == 75.0 and between.next_look_s == 120.0
    assert r.state_at(500.0).state == "pass" and r.state_at(500.0).t_s == r.stop_s
    mon = SequentialMonitor(FS, design_sequential(600.0, k=1, sigma_limit=0.5))
    assert mon.update(x[:100], y[:100]).state == "waiting"


def test_to_dict_is_json_safe_and_states_the_design(record):
    x, rng, n = record
    y = x + _ar1_white(n, rng, 0.2)
    d = _strict_json(decide_sequentially(x, y, FS, k=1, sigma_limit=0.5).to_dict())
    assert d["design"]["name"] == "O'Brien–Fleming α-spending on ν_eff"
    assert "Lan & DeMets" in d["design"]["reference"]
    assert d["design"]["looks_s"] == [120.0, 180.0, 240.0, 300.0, 600.0]
    assert d["design"]["n_looks"] == 5 and d["design"]["min_dof"] == 20.0
    assert len(d["design_fingerprint"]) == 64
    assert 0 < d["alpha_spent"]["pass"] < 0.025  # stopped early: what the looks spent


# ---- degenerate inputs -------------------------------------------------------------------------


def test_a_constant_error_is_a_clear_result(record):
    x, _, _ = record
    r = decide_sequentially(x, x + 0.05, FS, k=1, sigma_limit=0.5, mean_limit=0.1)
    assert r.verdict == "pass" and r.reason == "error_constant" and r.stop_s == 120.0
    r = decide_sequentially(x, x + 0.3, FS, k=1, sigma_limit=0.5, mean_limit=0.1)
    assert r.verdict == "fail" and r.reason == "error_constant"
    r = decide_sequentially(x, x.copy(), FS, k=1, sigma_limit=0.5, looks=1)
    assert r.verdict == "pass" and r.stop_s == 600.0
    _strict_json(r.to_dict())


def test_bad_inputs_are_refused_with_a_reason(record):
    x, _, _ = record
    with pytest.raises(AnalysisError, match="differ in length"):
        decide_sequentially(x, x[:-1], FS, k=1, sigma_limit=0.5)
    with pytest.raises(AnalysisError, match="no samples"):
        decide_sequentially([], [], FS, k=1, sigma_limit=0.5)
    with pytest.raises(AnalysisError, match="simple rule"):
        decide_sequentially(x, x + 0.1, FS, k=1, sigma_limit=0.5, rule="simple")
    with pytest.raises(AnalysisError, match="sigma_limit"):
        decide_sequentially(x, x + 0.1, FS, k=1, sigma_limit=0.0)


# ---- a Monte Carlo that can fail ---------------------------------------------------------------


def _monte_carlo(records, seed, factors, duration_s=300.0):
    """Pass share and stop fractions of devices with a known process σ = f·σ_L (σ_L = 0.5°);
    the looks' evaluations are made once per record and scaled (σ̂ scales with the error)."""
    import dataclasses

    n = int(duration_s * FS)
    rng = np.random.default_rng(seed)
    design = design_sequential(duration_s, k=1, sigma_limit=0.5)
    passed = dict.fromkeys(factors, 0)
    stops: dict[float, list[float]] = {f: [] for f in factors}
    for _ in range(records):
        x = _roll(n, rng)
        e = _ar1_white(n, rng, 0.5)
        mons = {f: SequentialMonitor(FS, design) for f in factors}
        for t in design.looks_s:
            m = round(t * FS)
            ev = evaluate(x[:m], x[:m] + e[:m], FS)
            for f in factors:
                s = dataclasses.replace(
                    ev,
                    sigma=ev.sigma * f,
                    sigma_ci95=(ev.sigma_ci95[0] * f, ev.sigma_ci95[1] * f),
                    mean=ev.mean * f,
                    mean_u=ev.mean_u * f,
                )
                mons[f].look(t, s)
        for f in factors:
            r = mons[f].finish()
            passed[f] += r.outcome == "pass"
            stops[f].append(r.stop_fraction)
    return passed, stops


def test_monte_carlo_false_accepts_at_the_limit_are_bounded():
    """100 broad-band records of 5 min: at 1.00 × the limit at most 2.5 % + 2.5 SE pass; at
    0.5 × and 2 × the limit the run stops by half its length (median)."""
    records = 100
    passed, stops = _monte_carlo(records, 2101, (0.5, 1.0, 2.0))
    se = math.sqrt(0.025 * 0.975 / records)
    assert passed[1.0] / records <= 0.025 + 2.5 * se
    assert np.median(stops[0.5]) <= 0.5 and np.median(stops[2.0]) <= 0.5
    assert passed[0.5] == records and passed[2.0] == 0


@pytest.mark.slow
def test_monte_carlo_near_the_limit_longer():
    """400 records at 1.00 and 1.05 × the limit: pass share ≤ 2.5 % + 2 SE."""
    records = 400
    passed, _ = _monte_carlo(records, 2102, (1.0, 1.05))
    se = math.sqrt(0.025 * 0.975 / records)
    assert passed[1.0] / records <= 0.025 + 2 * se
    assert passed[1.05] / records <= 0.025 + 2 * se


# ---- the command line --------------------------------------------------------------------------


def test_cli_replays_a_log_and_says_when_and_why(tmp_path, capsys, record):
    x, rng, n = record
    y = x + _ar1_white(n, rng, 0.15)
    path = tmp_path / "run.csv"
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("time_s,reference_deg,device_deg\n")
        for row in zip(np.arange(n) / FS, x, y, strict=True):
            fh.write("{:.4f},{:.6f},{:.6f}\n".format(*row))
    assert main(["sequential", str(path), "--limit", "0.5"]) == 0
    out = capsys.readouterr().out
    assert "stopped at 120.0 s" in out and "O'Brien–Fleming" in out
    assert main(["sequential", str(path), "--limit", "0.5", "--json", "--looks", "4"]) == 0
    d = _strict_json(json.loads(capsys.readouterr().out))
    assert d["verdict"] == "pass" and d["design"]["n_looks"] == 4
    assert main(["sequential", str(path), "--limit", "-1"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and "sigma_limit must be a positive number" in err
