"""Bench programs: synthesis against the profile, bench limits, CSV output, motion checks."""

import io
import itertools
import json

import numpy as np
import pytest
from scipy import signal

from analysis.errors import AnalysisError, BenchLimitError, RecordTooShortError
from analysis.profiles import paper_vessel_profile, profile_from_table
from analysis.program import BenchLimits, BenchProgram, check_motion, synthesize_program

FS = 10.0


@pytest.fixture(scope="module")
def roll():
    return paper_vessel_profile("roll")


@pytest.fixture(scope="module")
def program(roll):
    return synthesize_program(roll, limits=BenchLimits(), seed=7)


def _dense_peaks(prog):
    """Largest |angle|, |rate|, |accel| over one period, summing the components directly.

    The grid step 0.025 s is 1/67 of the shortest period (0.6 Hz): a sampled peak is low by
    at most (2π·0.6·0.025)²/8 = 0.11 % of a component's amplitude.
    """
    t = np.arange(0, prog.duration_s, 0.025)
    w = 2 * np.pi * prog.f_hz
    ph = np.outer(t, w) + prog.phase_rad
    c, s = np.cos(ph), np.sin(ph)
    a = prog.amplitude_deg
    return (np.abs(c @ a).max(), np.abs(s @ (a * w)).max(), np.abs(c @ (a * w * w)).max())


@pytest.fixture(scope="module")
def dense(program):
    return _dense_peaks(program)


# -- spectrum and variance ------------------------------------------------------------------
def test_program_variance_equals_the_profile_area(roll, program):
    # Σ A_i²/2 against an independent trapezoid of the profile's G over its grid (= its band)
    area = np.trapezoid(roll.G, roll.f)
    assert program.variance == pytest.approx(area, rel=0.01)
    assert program.variance == pytest.approx(roll.variance, rel=1e-12)  # cells tile the band
    # the motion itself: its sample variance over one period (Parseval)
    t = np.arange(0, program.duration_s, 1 / FS)
    assert np.var(program.motion(t)) == pytest.approx(area, rel=0.01)


def test_program_periodogram_matches_the_target_psd(roll, program):
    t = np.arange(0, program.duration_s, 1 / FS)
    f, p = signal.periodogram(program.motion(t), fs=FS, window="boxcar")
    # one whole period: each component on its own bin, P = A²/2 / Δf with Δf = 1/T
    g = roll.density(f)
    inner = (f > roll.band[0] + 0.005) & (f < roll.band[1] - 0.005) & (g > 0.01 * g.max())
    np.testing.assert_allclose(p[inner], g[inner], rtol=0.01)
    # no power outside the band
    outside = (f < roll.band[0]) | (f > roll.band[1])
    assert p[outside].max() < 1e-20 * g.max()


def test_program_welch_spectrum_matches_the_profile(roll, program):
    t = np.arange(0, 2 * program.duration_s, 1 / FS)
    f, p = signal.welch(program.motion(t), fs=FS, nperseg=2048)
    df = f[1] - f[0]
    # the area of Welch's estimate is the variance (Hann leakage stays inside 0..fs/2)
    assert p.sum() * df == pytest.approx(roll.variance, rel=0.01)
    # band areas in third-octave bands holding >= 10 % of the variance: a Hann window on a
    # random-phase line spectrum scatters by ~10 % per band (cross terms of neighbouring
    # components that the average over segments of a periodic motion does not remove)
    edges = roll.band[0] * 2 ** (np.arange(0, 12) / 3)
    checked = 0
    for a, b in itertools.pairwise(edges):
        target = roll.band_variance(a, b)
        if target < 0.1 * roll.variance:
            continue
        achieved = p[(f >= a) & (f < b)].sum() * df
        assert achieved == pytest.approx(target, rel=0.25), (a, b)
        checked += 1
    assert checked >= 2


def test_frequencies_are_equally_spaced_multiples_of_one_over_t(program):
    k = program.f_hz * program.duration_s
    np.testing.assert_allclose(k, np.round(k), atol=1e-9)
    np.testing.assert_allclose(np.diff(program.f_hz), 1 / program.duration_s, rtol=1e-9)
    assert program.f_hz[0] >= program.profile.band[0]
    assert program.f_hz[-1] <= program.profile.band[1]
    # interior cells all 1/T wide; the cells tile the band
    np.testing.assert_allclose(program.df_hz[1:-1], 1 / program.duration_s, rtol=1e-9)
    assert program.df_hz.sum() == pytest.approx(np.diff(program.profile.band)[0], rel=1e-12)


def test_fewer_components_keep_the_variance(roll):
    prog = synthesize_program(roll, limits=BenchLimits(), seed=1, n_components=60)
    assert 55 <= prog.n_components <= 65
    assert prog.variance == pytest.approx(roll.variance, rel=1e-12)
    spacing = np.diff(prog.f_hz)
    np.testing.assert_allclose(spacing, spacing[0], rtol=1e-9)
    assert spacing[0] * prog.duration_s == pytest.approx(round(spacing[0] * prog.duration_s))


def test_amplitudes_follow_a_of_g_and_df():
    # flat G = 2 deg²/Hz over 0.1..0.2 Hz, T = 100 s: A_i = √(2·2·0.01) = 0.2 deg inside
    p = profile_from_table([0.1, 0.2], [2.0, 2.0], axis="roll")
    prog = synthesize_program(p, limits=BenchLimits(), seed=3, duration_s=100)
    np.testing.assert_allclose(prog.amplitude_deg[1:-1], 0.2, rtol=1e-12)
    np.testing.assert_allclose(prog.amplitude_deg**2 / 2, 2.0 * prog.df_hz, rtol=1e-12)


# -- limits -------------------------------------------------------------------------------------
def test_reported_peaks_bound_the_motion_tightly(program, dense):
    angle, rate, accel = dense
    for key, sampled in (("angle_deg", angle), ("rate_dps", rate), ("accel_dps2", accel)):
        assert program.peaks[key] >= sampled
        assert program.peaks[key] <= sampled * 1.005
    assert program.peaks["angle_sum"] >= angle  # Σ A_i bounds |x|


@pytest.mark.parametrize(
    ("limit", "unit"),
    [("max_angle_deg", "deg"), ("max_rate_dps", "deg/s"), ("max_accel_dps2", "deg/s²")],
)
def test_a_limit_violation_names_the_limit_and_the_numbers(roll, dense, limit, unit):
    peak = dense[["max_angle_deg", "max_rate_dps", "max_accel_dps2"].index(limit)]
    allowed = round(peak / 2, 1)
    with pytest.raises(BenchLimitError) as err:
        synthesize_program(roll, limits=BenchLimits(**{limit: allowed}), seed=7)
    e = err.value
    assert e.limit == limit and e.allowed == allowed
    assert e.value == pytest.approx(peak, rel=0.005)  # the true peak of the motion
    assert limit in str(e) and f"{allowed:g} {unit}" in str(e) and f"{e.value:.4g}" in str(e)


def test_scaling_puts_the_program_inside_the_limits(roll, program):
    limits = BenchLimits(max_angle_deg=20.0, max_rate_dps=6.0, max_accel_dps2=50.0)
    prog = synthesize_program(roll, limits=limits, seed=7, on_exceed="scale")
    angle, rate, accel = _dense_peaks(prog)
    assert rate <= 6.0 and rate >= 0.99 * 6.0  # the binding limit is met, not undershot
    assert angle <= 20.0 and accel <= 50.0
    assert prog.scale == pytest.approx(6.0 / program.peaks["rate_dps"], rel=1e-12)
    assert prog.variance == pytest.approx(prog.scale**2 * roll.variance, rel=1e-12)
    assert any("scaled by" in n and "max_rate_dps" in n for n in prog.notes)


def test_a_band_outside_the_bench_range_raises(roll):
    with pytest.raises(BenchLimitError) as err:
        synthesize_program(roll, limits=BenchLimits(f_max_hz=0.5), seed=1, on_exceed="scale")
    assert err.value.limit == "f_max_hz" and err.value.allowed == 0.5
    assert err.value.value == pytest.approx(0.6, abs=1e-9)
    with pytest.raises(BenchLimitError, match="f_min_hz"):
        synthesize_program(roll, limits=BenchLimits(f_min_hz=0.1), seed=1)


# -- reproducibility and output ----------------------------------------------------------------
def test_same_seed_gives_the_same_program_and_another_seed_other_phases(roll, program):
    again = synthesize_program(roll, limits=BenchLimits(), seed=7)
    other = synthesize_program(roll, limits=BenchLimits(), seed=8)
    assert again.program_id == program.program_id
    np.testing.assert_array_equal(again.phase_rad, program.phase_rad)
    assert other.program_id != program.program_id
    np.testing.assert_array_equal(other.amplitude_deg, program.amplitude_deg)
    assert np.mean(np.isclose(other.phase_rad, program.phase_rad)) < 0.01
    # the phases are numpy's default_rng(seed).uniform(0, 2π, n)
    ref = np.random.default_rng(7).uniform(0, 2 * np.pi, program.n_components)
    np.testing.assert_array_equal(program.phase_rad, ref)


def test_program_survives_a_json_round_trip(program):
    q = BenchProgram.from_dict(json.loads(json.dumps(program.to_dict())))
    t = np.linspace(0, 50, 501)
    np.testing.assert_array_equal(q.motion(t), program.motion(t))
    assert q.program_id == program.program_id and q.limits == program.limits


def test_csv_time_table_has_the_header_and_the_motion(program):
    text = program.to_csv(5.0, duration_s=60)
    header = [ln for ln in text.splitlines() if ln.startswith("#")]
    assert f"# dynerr bench program {program.program_id}" in header
    assert "# seed: 7" in header and f"# components: {program.n_components}" in header
    body = "\n".join(ln for ln in text.splitlines() if not ln.startswith("#"))
    table = np.genfromtxt(io.StringIO(body), delimiter=",", names=True)
    assert table.dtype.names == ("t_s", "angle_deg", "rate_dps")
    assert table.size == 300
    # the table's (FFT) values against the direct sum of the components
    np.testing.assert_allclose(table["angle_deg"], program.motion(table["t_s"]), atol=1e-6)
    np.testing.assert_allclose(table["rate_dps"], program.rate(table["t_s"]), atol=1e-6)


def test_components_csv_lists_every_component(program):
    text = program.components_csv()
    body = "\n".join(ln for ln in text.splitlines() if not ln.startswith("#"))
    rows = np.genfromtxt(io.StringIO(body), delimiter=",", names=True)
    assert rows.size == program.n_components
    np.testing.assert_allclose(rows["f_hz"], program.f_hz, rtol=1e-9)
    np.testing.assert_allclose(rows["amplitude_deg"], program.amplitude_deg, rtol=1e-8, atol=1e-15)


def test_derivatives_are_those_of_the_motion(program):
    # central differences of motion(t) with h = 1 ms: error ~ h²·max|x'''|/6 < 1e-4
    t = np.linspace(10, 20, 101)
    h = 1e-3
    rate_fd = (program.motion(t + h) - program.motion(t - h)) / (2 * h)
    accel_fd = (program.motion(t + h) - 2 * program.motion(t) + program.motion(t - h)) / h**2
    np.testing.assert_allclose(program.rate(t), rate_fd, atol=1e-4)
    np.testing.assert_allclose(program.accel(t), accel_fd, atol=1e-3)


# -- checking a recorded motion ------------------------------------------------------------------
def _boosted(program, band, db):
    """The program's motion with the components in [f_lo, f_hi) raised by `db` decibels."""
    sel = (program.f_hz >= band[0]) & (program.f_hz < band[1])
    gain = np.where(sel, 10 ** (db / 20), 1.0)
    t = np.arange(0, program.duration_s, 1 / FS)
    w = 2 * np.pi * program.f_hz
    return np.cos(np.outer(t, w) + program.phase_rad) @ (program.amplitude_deg * gain)


def test_the_programs_own_motion_is_valid(program):
    _, x = program.sample(FS)
    check = check_motion(x, FS, program)
    assert check.valid and check.status == "ok"
    assert len(check.bands) >= 3
    assert max(abs(b[4]) for b in check.bands) < 0.01
    # the bands tile the band and hold the whole target variance
    assert check.bands[0][0] == program.profile.band[0]
    assert check.bands[-1][1] == program.profile.band[1]
    assert sum(b[2] for b in check.bands) == pytest.approx(program.variance, rel=1e-12)
    json.dumps(check.to_dict(arrays=True))


@pytest.mark.parametrize(("db", "status", "valid"), [(4.0, "alarm", True), (8.0, "abort", False)])
def test_a_band_off_by_some_decibels_alarms_or_aborts(program, db, status, valid):
    bands = check_motion(program.sample(FS)[1], FS, program).bands
    target = max(bands, key=lambda b: b[2])  # the strongest band
    check = check_motion(_boosted(program, target[:2], db), FS, program)
    assert check.status == status and check.valid is valid
    levels = {b[:2]: b[4] for b in check.bands}
    assert levels[target[:2]] == pytest.approx(db, abs=0.01)
    others = [v for k, v in levels.items() if k != target[:2]]
    assert max(abs(v) for v in others) < 0.01
    assert status.upper() in check.message


def test_a_longer_record_is_cut_to_whole_periods(program):
    _, x = program.sample(FS, 1.4 * program.duration_s)
    check = check_motion(x, FS, program)
    assert check.window == "boxcar" and check.n_used == round(program.duration_s * FS)
    assert check.status == "ok" and max(abs(b[4]) for b in check.bands) < 0.01


def test_a_profile_target_accepts_the_programs_motion(roll, program):
    _, x = program.sample(FS)
    check = check_motion(x, FS, roll)
    # Hann window on a random-phase line spectrum: ~1 dB scatter per band (see docstring)
    assert check.valid
    assert check.total_level_db == pytest.approx(0.0, abs=1.0)


def test_check_motion_needs_a_long_enough_record(program):
    with pytest.raises(RecordTooShortError):
        check_motion(np.zeros(20), FS, program)


def test_a_deficit_in_a_weak_merged_band_is_seen_with_its_own_level(program):
    # Truth: the components of one weak tail band (< 1 % of the target variance) lowered by
    # 7 dB; over whole periods (boxcar) each band's area is exact (the component at the
    # closed upper edge f_hi is not lowered by _boosted, hence 0.1 dB).
    own = check_motion(program.sample(FS)[1], FS, program).sub_bands
    weak = [b for b in own if b[7] < 0.01 and b[2] > 0]
    assert weak, "the roll program has weak tail bands"
    band = weak[-1]
    check = check_motion(_boosted(program, band[:2], -7.0), FS, program)
    levels = {b[:2]: b[4] for b in check.sub_bands}
    assert levels[band[:2]] == pytest.approx(-7.0, abs=0.1)  # within its 8-bin band
    merged_level = check.bands[band[6]][4]
    assert abs(merged_level) < 3.0  # merging alone would have hidden it
    assert check.status == "alarm" and check.valid
    assert f"{levels[band[:2]]:+.2f} dB" in check.message and "weak band" in check.message
    d = check.to_dict()
    assert d["sub_bands"][own.index(band)]["level_db"] == levels[band[:2]]


@pytest.mark.parametrize(
    ("limits", "problems"),
    [
        ({}, {}),
        ({"max_angle_deg": 20.0, "f_min_hz": 0.0, "f_max_hz": 2.0}, {}),
        ({"max_rate_dps": 0.0}, {"max_rate_dps": "not_positive"}),
        ({"max_accel_dps2": float("inf")}, {"max_accel_dps2": "not_positive"}),
        ({"f_min_hz": -0.1}, {"f_min_hz": "negative"}),
        ({"f_min_hz": 1.0, "f_max_hz": 1.0}, {"f_max_hz": "empty_range"}),
        (
            {"max_angle_deg": -1.0, "f_min_hz": 2.0, "f_max_hz": 1.0},
            {"max_angle_deg": "not_positive", "f_max_hz": "empty_range"},
        ),
    ],
)
def test_bench_limit_problems_is_what_bench_limits_refuses(limits, problems):
    from analysis.program import bench_limit_problems

    assert bench_limit_problems(**limits) == problems
    if problems:
        with pytest.raises(AnalysisError, match=next(iter(problems))):
            BenchLimits(**limits)
    else:
        BenchLimits(**limits)
