"""The deterministic method (one sine at a time) against analytic transfer functions."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import signal

from analysis.deterministic import (
    deterministic_table,
    fit_sine,
    harmonic_cell_from_name,
    harmonic_run,
)
from analysis.errors import AnalysisError, RecordTooShortError

FS = 20.0
TAU = 0.12  # s, first-order lag of the model device


def _first_order_run(amplitude, period, *, n_periods=6, noise=0.0, offset=0.0, seed=0):
    """Bench sine and the exact steady-state output of H(jω) = 1/(1 + jωτ), per component."""
    t = np.arange(int(n_periods * period * FS)) / FS
    w = 2 * np.pi / period
    h = 1 / (1 + 1j * w * TAU)
    x = amplitude * np.sin(w * t + 0.4)
    y = amplitude * abs(h) * np.sin(w * t + 0.4 + np.angle(h)) + offset
    y += noise * np.random.default_rng(seed).standard_normal(t.size)
    return t, x, y, h


def test_fit_sine_recovers_amplitude_phase_and_offset_exactly():
    # Truth: the generating parameters of a noise-free sine on a non-integer number of periods.
    t = np.linspace(3.0, 40.3, 997)
    v = 1.5 + 2.5 * np.sin(2 * np.pi * t / 7.0 - 1.1)
    fit = fit_sine(t, v, period_s=7.0)
    assert fit.amplitude == pytest.approx(2.5, abs=1e-10)
    assert fit.phase_deg == pytest.approx(math.degrees(-1.1), abs=1e-8)
    assert fit.offset == pytest.approx(1.5, abs=1e-10)
    assert fit.residual_rms < 1e-10
    np.testing.assert_allclose(fit(t), v, atol=1e-9)


def test_fit_sine_with_noise_is_within_its_standard_error():
    # Truth: least squares on N samples of white noise σ: amplitude s.e. ≈ σ·√(2/N).
    rng = np.random.default_rng(1)
    t = np.arange(4000) / FS
    v = 5.0 * np.sin(2 * np.pi * t / 5.0) + 0.2 * rng.standard_normal(t.size)
    fit = fit_sine(t, v, period_s=5.0)
    assert abs(fit.amplitude - 5.0) < 4 * 0.2 * math.sqrt(2 / t.size)
    assert fit.residual_rms == pytest.approx(0.2, rel=0.05)


@pytest.mark.parametrize("period", [3.0, 5.0, 7.0, 10.0])
def test_harmonic_run_of_a_first_order_lag_matches_its_transfer_function(period):
    # Truth: H = 1/(1 + jωτ): gain |H|, lag −arg H, RMS error A·|H − 1|/√2.
    amp = 5.0
    t, x, y, h = _first_order_run(amp, period)
    run = harmonic_run(t, x, y, period_s=period, amplitude_deg=amp)
    assert run.gain == pytest.approx(abs(h), rel=1e-9)
    assert run.phase_lag_deg == pytest.approx(-math.degrees(np.angle(h)), abs=1e-7)
    assert run.lag_s == pytest.approx(-np.angle(h) / (2 * np.pi) * period, abs=1e-9)
    assert run.rms_error_deg == pytest.approx(amp * abs(h - 1) / math.sqrt(2), rel=1e-6)
    assert run.error_fundamental_deg == pytest.approx(amp * abs(h - 1), rel=1e-9)
    assert run.n_periods == 6


def test_harmonic_run_of_a_discrete_filter_matches_freqz():
    # Truth: scipy.signal.freqz of a 2nd-order low-pass at the bench frequency; lfilter output
    # after its transient, with a 0.05° white noise that adds 0.05² to the RMS².
    wn = 2 * np.pi * 1.0
    b, a = signal.bilinear([wn**2], [1, 2 * 0.5 * wn, wn**2], FS)
    period, amp = 3.0, 10.0
    t = np.arange(int(40 * period * FS)) / FS
    x = amp * np.sin(2 * np.pi * t / period)
    y = signal.lfilter(b, a, x) + 0.05 * np.random.default_rng(2).standard_normal(t.size)
    keep = t >= 10 * period
    run = harmonic_run(t[keep], x[keep], y[keep], period_s=period)
    _, h = signal.freqz(b, a, worN=[1 / period], fs=FS)
    h = h[0]
    assert run.gain == pytest.approx(abs(h), rel=1e-3)
    assert run.phase_lag_deg == pytest.approx(-math.degrees(np.angle(h)), abs=0.05)
    rms = math.sqrt(amp**2 * abs(h - 1) ** 2 / 2 + 0.05**2)
    assert run.rms_error_deg == pytest.approx(rms, rel=0.01)
    assert run.amplitude_deg == pytest.approx(amp, rel=1e-3)  # fitted when not given


def test_rms_includes_the_mean_error():
    # Truth: RMS² = offset² + A²|H − 1|²/2 over whole periods.
    t, x, y, h = _first_order_run(2.0, 5.0, offset=0.1)
    run = harmonic_run(t, x, y, period_s=5.0)
    assert run.mean_error_deg == pytest.approx(0.1, abs=1e-9)
    assert run.rms_error_deg == pytest.approx(
        math.sqrt(0.1**2 + 4.0 * abs(h - 1) ** 2 / 2), rel=1e-6
    )


def test_only_whole_periods_are_used():
    # 6.5 periods of record: the statistics use 6 (6·T·fs samples).
    t, x, y, _ = _first_order_run(2.0, 5.0, n_periods=6.5)
    run = harmonic_run(t, x, y, period_s=5.0)
    assert run.n_periods == 6
    assert run.n == int(6 * 5.0 * FS)


def test_heading_runs_wrap_the_error():
    # Truth: the same run shifted to oscillate about north gives the same RMS error.
    t, x, y, h = _first_order_run(5.0, 7.0)
    plain = harmonic_run(t, x, y, period_s=7.0)
    hx, hy = np.mod(x + 360.0, 360.0), np.mod(y + 360.0, 360.0)
    head = harmonic_run(t, hx, hy, period_s=7.0, heading=True)
    assert head.rms_error_deg == pytest.approx(plain.rms_error_deg, rel=1e-9)
    assert head.gain == pytest.approx(abs(h), rel=1e-9)


def test_the_table_of_a_known_device_has_the_analytic_cells_and_worst_cell():
    # Truth: RMS = A·|H(2π/T) − 1|/√2 for every cell; the worst is the largest of those.
    amps, periods = (2.0, 5.0, 10.0), (3.0, 5.0, 7.0, 10.0)
    runs = []
    truth = {}
    for a in amps:
        for p in periods:
            t, x, y, h = _first_order_run(a, p)
            runs.append(harmonic_run(t, x, y, period_s=p, amplitude_deg=a, source=f"A{a}_T{p}"))
            truth[(a, p)] = a * abs(h - 1) / math.sqrt(2)
    table = deterministic_table(runs)
    assert table.amplitudes_deg == amps
    assert table.periods_s == periods
    for i, a in enumerate(amps):
        for j, p in enumerate(periods):
            assert table.rms_deg[i][j] == pytest.approx(truth[(a, p)], rel=1e-6)
    worst = max(truth, key=truth.get)
    assert table.worst[:2] == worst
    assert table.worst[2] == pytest.approx(truth[worst], rel=1e-6)
    d = json.loads(json.dumps(table.to_dict()))
    assert d["worst"]["amplitude_deg"] == 10.0 and d["worst"]["period_s"] == 3.0
    assert len(d["runs"]) == 12


def test_the_table_snaps_runs_to_a_grid_and_leaves_missing_cells_empty():
    t, x, y, _ = _first_order_run(4.9, 5.0)  # a bench that reached 4.9° of the asked 5°
    run = harmonic_run(t, x, y, period_s=5.0)
    table = deterministic_table([run], amplitudes=(2, 5, 10), periods=(3, 5, 7, 10))
    assert table.rms_deg[1][1] == pytest.approx(run.rms_error_deg)
    assert table.rms_deg[0] == (None, None, None, None)
    with pytest.raises(AnalysisError, match="not within 10 % of the grid"):
        deterministic_table([run], amplitudes=(2, 10), periods=(5,))


def test_the_table_refuses_two_runs_in_one_cell():
    t, x, y, _ = _first_order_run(5.0, 5.0)
    run = harmonic_run(t, x, y, period_s=5.0, amplitude_deg=5.0, source="a.csv")
    with pytest.raises(AnalysisError, match="two runs in the cell"):
        deterministic_table([run, run])
    with pytest.raises(AnalysisError, match="no harmonic runs"):
        deterministic_table([])


def test_it_raises_record_too_short_below_one_period():
    t, x, y, _ = _first_order_run(5.0, 10.0, n_periods=0.8)
    with pytest.raises(RecordTooShortError, match="shorter than one period of 10 s"):
        harmonic_run(t, x, y, period_s=10.0)


def test_it_rejects_unsorted_time():
    t, x, y, _ = _first_order_run(5.0, 5.0)
    t = t.copy()
    t[10] = t[9]
    with pytest.raises(AnalysisError, match=r"time must increase: t\[10\]"):
        harmonic_run(t, x, y, period_s=5.0)


# --- the harmonic file-name grammar (one definition for the CLI and the web upload) ---------


@pytest.mark.parametrize(
    ("name", "cell"),
    [
        ("amp2.5_per10s", (2.5, 10.0)),  # no extension: ".5_per10s" is not one
        ("amp2.5_per10s.csv", (2.5, 10.0)),
        ("ampl5_T7", (5.0, 7.0)),
        ("run_T7_A5.nmea", (5.0, 7.0)),  # period first
        ("A5_T7.csv", (5.0, 7.0)),
        ("A5T7.csv", (5.0, 7.0)),  # back to back
        ("run_a2.5_t10s.nmea", (2.5, 10.0)),
        ("ampl10-period3.txt", (10.0, 3.0)),
        ("A2p5_T10.log", (2.5, 10.0)),  # p as the decimal mark
        ("A2,5_T10.log", (2.5, 10.0)),
        ("incl_A10deg_T3.5s.csv", (10.0, 3.5)),
        ("logs/data_T5.csv", (None, 5.0)),  # "data" is a word, not the amplitude keyword
        ("bench_run.csv", (None, None)),
    ],
)
def test_harmonic_cell_from_name_reads_both_orders_and_every_keyword(name, cell):
    # Truth: the amplitude and period written in the name by hand.
    assert harmonic_cell_from_name(name) == cell
