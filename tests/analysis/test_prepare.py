"""Pair preparation: wrap_deg, alignment on the bench clock, latency, detrend.

Truths: the definition of the wrapped angle (congruent mod 360, in (−180, 180]); synthetic
signals whose delay and offset are set analytically by the test.
"""

import math
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from analysis.errors import GapError, LogFormatError, RecordTooShortError
from analysis.prepare import align, estimate_latency, load_pair, wrap_deg
from analysis.readers import Channel
from analysis.spectral import evaluate_pair


def _motion(t):
    """Band-limited test motion (deg): three sines with incommensurate periods 3.1, 7.3, 11.9 s."""
    return (
        2.0 * np.sin(2 * np.pi * t / 3.1 + 0.3)
        + 3.0 * np.sin(2 * np.pi * t / 7.3 + 1.1)
        + 1.5 * np.sin(2 * np.pi * t / 11.9 + 2.0)
    )


def _channel(name, t, v, t0=None, source="x.log"):
    return Channel(name, np.asarray(t, float), np.asarray(v, float), "deg", t0, source)


# --- wrap_deg --------------------------------------------------------------------------------


@settings(max_examples=500, deadline=None)
@given(st.floats(-1e6, 1e6, allow_nan=False))
def test_wrap_deg_is_in_half_open_interval_and_congruent(a):
    w = wrap_deg(a)
    assert -180.0 < w <= 180.0
    turns = (a - w) / 360.0
    assert abs(turns - round(turns)) < 1e-9 * max(1.0, abs(a)) + 1e-12


def test_wrap_deg_edges():
    np.testing.assert_array_equal(
        wrap_deg([180.0, -180.0, 540.0, 0.0, 360.0, -0.0]), [180.0, 180.0, 180.0, 0.0, 0.0, 0.0]
    )
    # just above 180°: 180 − a is −2.8e-14 and np.mod rounds it to 360, which must not
    # come out as −180
    assert wrap_deg(np.nextafter(180.0, 181.0)) == 180.0
    assert wrap_deg(-1e-20) == 0.0


# --- alignment -------------------------------------------------------------------------------


def test_a_heading_crossing_north_gives_a_small_error(tmp_path):
    # reference sweeps 358° → 2° through north at 1 Hz; device = reference + 0.05° at 5 Hz,
    # written wrapped into [0, 360) as a compass would.
    tr = np.arange(0, 40.0, 1.0)
    td = np.arange(0, 40.0, 0.2)

    def heading(t):
        return np.mod(358.0 + 0.1 * t, 360.0)

    bench = tmp_path / "bench.csv"
    bench.write_text(
        "t,x\n" + "".join(f"{a:.3f},{b:.4f}\n" for a, b in zip(tr, heading(tr), strict=True))
    )
    dev = tmp_path / "dev.csv"
    dev.write_text(
        "t,y\n"
        + "".join(
            f"{a:.3f},{np.mod(b + 0.05, 360):.4f}\n" for a, b in zip(td, heading(td), strict=True)
        )
    )
    pair = load_pair(dev, bench, quantity="heading")
    assert pair.heading is True and pair.t.size == 40
    np.testing.assert_allclose(pair.error, 0.05, atol=2e-4)  # written to 4 decimals
    assert np.all(np.abs(pair.y - pair.x) < 1.0)  # continuous: no ±360 jumps


def test_heading_is_inferred_from_the_quantity(tmp_path):
    t = np.arange(0, 30.0, 0.5)
    lines = "".join(f"{a},{b:.4f},{b + 0.1:.4f}\n" for a, b in zip(t, _motion(t), strict=True))
    path = tmp_path / "one.csv"
    path.write_text("t,x,y\n" + lines)
    assert load_pair(path).heading is False
    assert load_pair(path, quantity="heading").heading is True
    assert load_pair(path, quantity="roll").heading is False
    assert load_pair(path, quantity="roll", heading=True).heading is True


def test_one_csv_gives_the_pair_on_its_clock(tmp_path):
    t = np.arange(0, 20.0, 0.1)
    x = _motion(t)
    path = tmp_path / "one.csv"
    path.write_text(
        "time_s;x_deg;y_deg\n"
        + "".join(
            f"{a:.1f};{b:.6f};{b * 1.01 + 0.2:.6f}\n".replace(".", ",")
            for a, b in zip(t, x, strict=True)
        )
    )
    pair = load_pair(path)
    np.testing.assert_allclose(pair.t, t, atol=1e-12)
    np.testing.assert_allclose(pair.x, x, atol=5e-7)
    np.testing.assert_allclose(pair.y - pair.x, 0.01 * x + 0.2, atol=1e-6)
    assert pair.fs == pytest.approx(10.0) and pair.overlap_s == pytest.approx((0.0, 19.9))


def test_one_file_without_a_device_column_is_refused(tmp_path):
    path = tmp_path / "one.csv"
    path.write_text("t,x\n0,1\n1,2\n")
    with pytest.raises(LogFormatError, match="missing column: no device column") as info:
        load_pair(path)
    assert info.value.line == 1


def test_absolute_times_place_the_device_on_the_bench_clock():
    # device starts 12.5 s after the bench; its samples are the motion at absolute time
    t0 = datetime(2024, 1, 1, tzinfo=UTC)
    tr = np.arange(0, 100.0, 1.0)
    td = np.arange(0, 100.0, 0.1)
    ref = _channel("reference", tr, _motion(tr), t0, "bench.csv")
    dev = _channel("device", td, _motion(td + 12.5), t0 + timedelta(seconds=12.5), "dev.csv")
    pair = align(ref, dev)
    assert pair.overlap_s == (13.0, 99.0)  # first bench sample after 12.5 s, last bench sample
    np.testing.assert_allclose(pair.y, pair.x, atol=0.03)  # linear interpolation of 0.1 s steps
    assert pair.t0 == t0 and pair.sources == ("bench.csv", "dev.csv")


def test_rezero_takes_both_relative_clocks_to_start_at_zero():
    # issue 8 item 2: re-zeroing used to be the default; it is now asked for, with a finding
    tr = np.arange(100.0, 160.0, 1.0)  # bench clock counts from 100 s
    td = np.arange(0.0, 60.0, 0.25)
    ref, dev = _channel("x", tr, _motion(tr - 100)), _channel("y", td, _motion(td))
    pair = align(ref, dev, rezero=True)
    np.testing.assert_array_equal(pair.t, np.arange(0, 60.0, 1.0))
    np.testing.assert_allclose(pair.y, pair.x, atol=0.02)
    (found,) = [f for f in pair.findings if f["code"] == "rezeroed"]
    assert found["start_diff_s"] == -100.0
    # without rezero the two relative clocks are one clock: they do not overlap
    with pytest.raises(RecordTooShortError, match="--rezero"):
        align(ref, dev)


def test_it_refuses_an_overlap_shorter_than_needed():
    t0 = datetime(2024, 1, 1, tzinfo=UTC)
    ref = _channel("x", np.arange(0, 60.0), np.zeros(60), t0)
    dev = _channel("y", np.arange(0, 60.0), np.zeros(60), t0 + timedelta(seconds=51))
    # overlap 51–59 s: 8 s, 9 bench samples
    with pytest.raises(RecordTooShortError, match="overlap for 8 s") as info:
        align(ref, dev)
    assert info.value.duration_s == pytest.approx(8.0) and info.value.required_s == 10.0
    assert align(ref, dev, min_overlap_s=8.0).overlap_s == (51.0, 59.0)


def test_fs_resamples_both_onto_a_uniform_grid():
    tr = np.cumsum(np.r_[0.0, np.full(99, 1.0) + 0.01 * np.sin(np.arange(99))])
    td = np.arange(0, 100.0, 0.1)
    pair = align(_channel("x", tr, _motion(tr)), _channel("y", td, _motion(td)), fs=2.0)
    np.testing.assert_allclose(np.diff(pair.t), 0.5)
    np.testing.assert_allclose(pair.x, np.interp(pair.t, tr, _motion(tr)), atol=1e-12)
    np.testing.assert_allclose(pair.y, np.interp(pair.t, td, _motion(td)), atol=1e-12)
    assert pair.fs == pytest.approx(2.0)


def test_an_irregular_reference_clock_is_resampled_at_its_mean_rate():
    tr = np.r_[np.arange(0, 50.0), np.arange(53.0, 100.0)]  # a 3 s hole
    pair = align(_channel("x", tr, _motion(tr)), _channel("y", tr, _motion(tr) + 1))
    np.testing.assert_allclose(np.diff(pair.t), np.diff(pair.t)[0])
    assert any("irregular" in n for n in pair.notes)


# --- latency ---------------------------------------------------------------------------------


@pytest.mark.parametrize("delay", [0.37, -0.8, 1.25, 0.0])
def test_a_known_delay_is_recovered(delay):
    fs = 10.0
    t = np.arange(0, 300.0, 1 / fs)
    x = _motion(t)
    y = _motion(t - delay)  # device late by `delay` s: y(t) = x(t − L)
    assert estimate_latency(x, y, fs) == pytest.approx(delay, abs=0.01)
    assert estimate_latency(x, y, fs, method="detrended") == pytest.approx(delay, abs=0.02)


def test_latency_with_noise_and_offset():
    rng = np.random.default_rng(1)
    fs = 5.0
    t = np.arange(0, 600.0, 1 / fs)
    x = _motion(t)
    y = _motion(t - 0.6) + 0.3 + 0.02 * rng.standard_normal(t.size)
    assert estimate_latency(x, y, fs) == pytest.approx(0.6, abs=0.03)


def test_latency_is_reported_and_compensated_only_when_asked():
    fs = 10.0
    tr = np.arange(0, 200.0, 1 / fs)
    x = _motion(tr)
    td = np.arange(0, 200.0, 0.05)
    ref, dev = _channel("x", tr, x), _channel("y", td, _motion(td - 0.45))
    plain = align(ref, dev)
    assert plain.latency_s == pytest.approx(0.45, abs=0.01) and not plain.latency_compensated
    fixed = align(ref, dev, compensate_latency=True)
    assert fixed.latency_compensated and fixed.latency_s == pytest.approx(0.45, abs=0.01)
    # the residual of a 0.45 s lag on this motion is ~1°; compensated it is interpolation noise
    assert np.std(plain.y - plain.x) > 0.5
    assert np.std(fixed.y - fixed.x) < 0.02


def test_latency_of_a_constant_signal_is_undefined():
    t = np.arange(0, 100.0)
    pair = align(_channel("x", t, np.full(100, 5.0)), _channel("y", t, np.full(100, 5.5)))
    assert math.isnan(pair.latency_s) and any("latency not estimated" in n for n in pair.notes)
    assert pair.to_dict()["latency_s"] is None


# --- detrend, to_dict ------------------------------------------------------------------------


def test_detrend_removes_mean_or_line_from_both():
    t = np.arange(0, 100.0, 0.5)
    ref = _channel("x", t, _motion(t) + 10 + 0.01 * t)
    dev = _channel("y", t, _motion(t) + 10.5 + 0.03 * t)
    const = align(ref, dev, detrend="constant")
    assert abs(const.x.mean()) < 1e-12 and abs(const.y.mean()) < 1e-12
    lin = align(ref, dev, detrend="linear")
    # ε = 0.5 + 0.02 t is a line: nothing of it survives a linear detrend
    np.testing.assert_allclose(lin.y - lin.x, 0.0, atol=1e-10)


def test_pair_to_dict_is_json_safe():
    import json

    t = np.arange(0, 20.0, 0.5)
    pair = align(_channel("x", t, _motion(t)), _channel("y", t, _motion(t)), quantity="roll")
    d = pair.to_dict(arrays=True)
    json.dumps(d)
    assert d["n"] == t.size and d["quantity"] == "roll" and len(d["y"]) == t.size


def _iso(t0, seconds):
    return (t0 + timedelta(seconds=float(seconds))).isoformat().replace("+00:00", "Z")


def test_two_csv_files_on_their_own_iso_clocks_and_rates(tmp_path):
    # bench 1 Hz from 10:00:00, device 8 Hz from 09:59:57.3; both sample the same motion of
    # absolute time, the device with +0.25° bias
    t0 = datetime(2024, 6, 1, 10, 0, 0, tzinfo=UTC)
    tb = np.arange(0, 120.0, 1.0)
    td = np.arange(0, 130.0, 0.125)
    dev_start = -2.7
    bench = tmp_path / "bench.csv"
    # Russian-Excel style bench export: ';' and decimal comma, radians
    rad = [f"{np.radians(_motion(a)):.9f}".replace(".", ",") for a in tb]
    bench.write_text(
        "timestamp;x_rad\n" + "".join(f"{_iso(t0, a)};{v}\n" for a, v in zip(tb, rad, strict=True))
    )
    dev = tmp_path / "dev.csv"
    dev.write_text(
        "time\ty_deg\n"
        + "".join(f"{_iso(t0, dev_start + a)}\t{_motion(dev_start + a) + 0.25:.6f}\n" for a in td)
    )
    pair = load_pair(dev, bench)
    assert pair.t0 == t0 and pair.t[0] == 0.0 and pair.t.size == 120
    # linear interpolation error ≤ h²/8 · max|x''| with h = 0.125 s and
    # max|x''| ≤ Σ A_i ω_i² (the three sines of _motion)
    curvature = sum(a * (2 * np.pi / p) ** 2 for a, p in ((2.0, 3.1), (3.0, 7.3), (1.5, 11.9)))
    np.testing.assert_allclose(pair.y - pair.x, 0.25, atol=0.125**2 / 8 * curvature + 1e-6)


def test_an_nmea_device_against_a_csv_bench_in_radians(tmp_path):
    t0 = datetime(2024, 6, 1, 10, 0, 0, tzinfo=UTC)
    tb = np.arange(0, 60.0, 0.5)
    bench = tmp_path / "bench.csv"
    bench.write_text(
        "t,reference\n" + "".join(f"{_iso(t0, a)},{np.radians(_motion(a)):.9f}\n" for a in tb)
    )

    def sentence(body):
        c = 0
        for ch in body:
            c ^= ord(ch)
        return f"${body}*{c:02X}"

    td = np.arange(0, 60.0, 0.1)
    dev = tmp_path / "dev.log"
    dev.write_text(
        "".join(
            f"{_iso(t0, a)} {sentence(f'PSXN,23,{_motion(a) - 0.1:.3f},0.00,90.00,0.00')}\n"
            for a in td
        )
    )
    pair = load_pair(dev, bench, quantity="roll", unit="rad")
    assert pair.quantity == "roll" and not pair.heading and pair.t.size == tb.size
    # device written to 3 decimals and interpolated at 10 Hz (bound h²/8 · Σ A ω²)
    curvature = sum(a * (2 * np.pi / p) ** 2 for a, p in ((2.0, 3.1), (3.0, 7.3), (1.5, 11.9)))
    np.testing.assert_allclose(pair.y - pair.x, -0.1, atol=0.1**2 / 8 * curvature + 5e-4)


# --- one time base, holes, instants, headings (issue 8 items 2, 3, 4, 6) -----------------------


@dataclass(frozen=True, eq=False)
class _Lined(Channel):
    """A Channel with the readers' optional 1-based line number of each sample."""

    lines: np.ndarray | None = None


def _codes(pair_or_dict):
    found = pair_or_dict.findings if hasattr(pair_or_dict, "findings") else pair_or_dict
    return [f["code"] for f in found]


def _write(path, header, rows):
    path.write_text(header + "\n" + "".join(",".join(f"{v:.6f}" for v in r) + "\n" for r in rows))
    return path


def test_relative_clocks_are_one_clock_and_a_late_device_keeps_its_constant_error(tmp_path):
    # device log starting 2 s after the bench log on one relative clock, true error 0.3° +
    # white noise 0.02°: truth σ = the std of that noise on the device's own samples
    rng = np.random.default_rng(3)
    tb = np.arange(0.0, 300.0, 0.1)
    td = np.arange(2.0, 300.0, 0.1)
    noise = 0.02 * rng.standard_normal(td.size)
    bench = _write(tmp_path / "bench.csv", "t,x", zip(tb, _motion(tb), strict=True))
    dev = _write(tmp_path / "dev.csv", "t,y", zip(td, _motion(td) + 0.3 + noise, strict=True))
    pair = load_pair(dev, bench)
    assert pair.t[0] == pytest.approx(2.0) and pair.clock == "device"
    assert np.std(pair.error) == pytest.approx(np.std(noise), rel=0.01)
    assert np.mean(pair.error) == pytest.approx(0.3, abs=0.002)
    assert abs(pair.latency_s) < 0.01 and "latency_start_share" not in _codes(pair)
    # re-zeroed on request, the 2 s start difference becomes a 2 s "latency": both findings
    wrong = load_pair(dev, bench, rezero=True)
    assert np.std(wrong.error) > 1.0  # the motion difference over 2 s
    assert _codes(wrong)[:1] == ["rezeroed"] and "latency_start_share" in _codes(wrong)
    share = next(f for f in wrong.findings if f["code"] == "latency_start_share")
    assert share["latency_s"] == pytest.approx(-2.0, abs=0.05) and share["start_diff_s"] == 2.0


def test_one_absolute_and_one_relative_clock_are_refused_unless_rezeroed():
    t0 = datetime(2024, 1, 1, tzinfo=UTC)
    t = np.arange(0, 60.0, 0.5)
    ref = _channel("x", t, _motion(t), t0, "bench.log")
    dev = _channel("y", t, _motion(t), None, "dev.csv")
    with pytest.raises(LogFormatError, match=r"dev\.csv: relative time only") as info:
        align(ref, dev)
    assert "rezero=True" in info.value.expected
    assert _codes(align(ref, dev, rezero=True))[0] == "rezeroed"


def _holed(rng, hole=(200.0, 260.0), fs=10.0, duration=600.0):
    t = np.arange(0.0, duration, 1 / fs)
    return t[(t < hole[0]) | (t >= hole[1])]


def test_a_60_s_hole_is_refused_with_file_line_and_size():
    rng = np.random.default_rng(0)
    tb = np.arange(0.0, 600.0, 0.1)
    td = _holed(rng)
    k = int(np.flatnonzero(np.diff(td) > 1)[0])
    dev = _Lined("y", td, _motion(td), "deg", None, "dev.csv", lines=np.arange(td.size) + 2)
    with pytest.raises(GapError) as info:
        align(_channel("x", tb, _motion(tb), None, "bench.csv"), dev)
    err = info.value
    # the first sample after the hole is sample k + 1, written on line k + 3 (header line 1)
    assert err.path == "dev.csv" and err.line == k + 3
    assert err.gap_s == pytest.approx(60.1) and err.max_gap_s == pytest.approx(0.5)
    assert "a hole in time: 60.1 s" in str(err) and "on_gap='split'" in str(err)
    # a Channel without line numbers names the sample and its time instead
    with pytest.raises(GapError, match=rf"sample {k + 2} \(1-based\) at t = 260 s"):
        align(_channel("x", tb, _motion(tb)), _channel("y", td, _motion(td)))


def test_split_evaluates_the_longest_part_between_holes():
    rng = np.random.default_rng(1)
    tb = np.arange(0.0, 600.0, 0.1)
    td = _holed(rng)
    noise = 0.05 * rng.standard_normal(td.size)
    ref, dev = _channel("x", tb, _motion(tb)), _channel("y", td, _motion(td) + noise)
    pair = align(ref, dev, on_gap="split")
    # the longest part is 260–599.9 s; truth: the noise on those device samples
    assert pair.overlap_s == pytest.approx((260.0, 599.9))
    part = td >= 260.0
    assert np.std(pair.error) == pytest.approx(np.std(noise[part]), rel=1e-3)
    (found,) = [f for f in pair.findings if f["code"] == "gap_split"]
    assert found["n_parts"] == 2 and found["longest_hole_s"] == pytest.approx(60.1)
    with pytest.raises(RecordTooShortError, match="longest part"):
        align(ref, dev, on_gap="split", min_overlap_s=400.0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_scattered_missing_samples_and_jitter_keep_sigma(seed):
    # 5 % of a 10 Hz device's samples missing, its instants jittered by ±0.02 s (recorded
    # as sampled); truth: σ of the error samples the device really has
    rng = np.random.default_rng(seed)
    tb = np.arange(0.0, 600.0, 0.1)
    td = np.arange(0.0, 600.0, 0.1) + rng.uniform(-0.02, 0.02, tb.size)
    td = td[rng.random(td.size) > 0.05]
    e = 0.1 * rng.standard_normal(td.size) + 0.01 * _motion(td)
    pair = align(_channel("x", tb, _motion(tb)), _channel("y", td, _motion(td) + e))
    ev = evaluate_pair(pair)
    truth = np.std(e[(td >= pair.t[0] - 0.05) & (td <= pair.t[-1] + 0.05)])
    assert ev.sigma == pytest.approx(truth, rel=0.01)
    # the nominal (median) step, not the mean step 0.105 that missing samples give
    np.testing.assert_allclose(np.diff(pair.t), 0.1, atol=1e-5)
    (found,) = [f for f in pair.findings if f["code"] == "resampled_median_rate"]
    assert found["median_step_s"] == pytest.approx(0.1, abs=1e-5)
    assert found["n_filled"] > 0.03 * td.size
    # the finding's σ on the grid is the time-domain σ of the pair
    assert found["sigma_grid_deg"] == pytest.approx(np.std(pair.error), rel=1e-9)
    assert abs(found["sigma_change_pct"]) < 1.0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sub_sample_latency_compensation_keeps_a_white_noise(seed):
    # device late by 0.037 s (a third of a sample) + white noise 0.05°: truth = its std
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 600.0, 0.1)
    e = 0.05 * rng.standard_normal(t.size)
    pair = align(
        _channel("x", t, _motion(t)),
        _channel("y", t, _motion(t - 0.037) + e),
        compensate_latency=True,
    )
    assert pair.latency_s == pytest.approx(0.037, abs=0.002) and pair.clock == "device"
    assert evaluate_pair(pair).sigma == pytest.approx(np.std(e), rel=0.02)


@pytest.mark.parametrize("seed", [0, 1])
def test_a_2_hz_device_against_a_10_hz_bench_keeps_its_error(seed):
    # truth: the error on the device's own instants against the analytic reference
    rng = np.random.default_rng(seed)
    tb = np.arange(0.0, 600.0, 0.1)
    td = np.arange(0.03, 600.0, 0.5)
    e = 0.05 * rng.standard_normal(td.size) + 0.02 * np.sin(2 * np.pi * td / 40)
    pair = align(_channel("x", tb, _motion(tb)), _channel("y", td, _motion(td) + e))
    assert pair.clock == "device" and pair.fs == pytest.approx(2.0)
    np.testing.assert_array_equal(pair.y, _motion(td) + e)  # the device is not interpolated
    assert evaluate_pair(pair).sigma == pytest.approx(np.std(e), rel=0.03)
    assert "low_device_rate" not in _codes(pair)  # 2 Hz: 6.2 samples per 3.1 s period


def test_a_device_slow_for_the_motion_band_is_named():
    tb = np.arange(0.0, 300.0, 0.05)
    td = np.arange(0.0, 300.0, 1.0)  # 1 Hz against motion up to 1/3.1 Hz
    pair = align(_channel("x", tb, _motion(tb)), _channel("y", td, _motion(td)))
    (found,) = [f for f in pair.findings if f["code"] == "low_device_rate"]
    # 99 % of the motion variance lies at the 3.1 s line (0.323 Hz), within the leakage of
    # the unwindowed periodogram (3 bins of 1/300 Hz)
    assert found["motion_hi_hz"] == pytest.approx(1 / 3.1, abs=0.01)
    assert found["samples_per_period"] == pytest.approx(3.1, abs=0.1)


def test_a_denser_device_interpolated_onto_the_reference_says_what_its_noise_loses():
    # device at 10 Hz sampled half-way between the 1 Hz reference instants: linear
    # interpolation halves a white noise's variance, σ × √0.5 (−29 %)
    tr = np.arange(0.0, 120.0, 1.0)
    td = np.arange(0.05, 120.0, 0.1)
    pair = align(_channel("x", tr, _motion(tr)), _channel("y", td, _motion(td)))
    assert pair.clock == "reference"
    (found,) = [f for f in pair.findings if f["code"] == "device_interpolated"]
    assert found["white_noise_change_pct"] == pytest.approx(100 * (math.sqrt(0.5) - 1), abs=0.1)


def _spin(t, rate=150.0):
    return np.mod(10.0 + rate * t, 360.0)


def test_large_heading_steps_are_compared_on_the_low_rate_log():
    # a 1 Hz device turning 150° per sample against a 20 Hz reference (7.5° per sample);
    # truth: error 0.2° + white noise 0.05° on the device's own samples
    rng = np.random.default_rng(4)
    tb = np.arange(0.0, 120.0, 0.05)
    td = np.arange(0.0, 120.0, 1.0)
    e = 0.2 + 0.05 * rng.standard_normal(td.size)
    ref = _channel("heading", tb, _spin(tb), None, "bench.csv")
    pair = align(ref, _channel("heading", td, np.mod(_spin(td) + e, 360.0)), heading=True)
    np.testing.assert_allclose(pair.error, e, atol=1e-6)
    assert "heading_steps_on_clock" in _codes(pair)


def test_an_interpolated_heading_with_large_steps_is_refused_with_its_line():
    # both at 1 Hz turning 150° per sample: the device is the clock, so the reference would
    # be interpolated between samples 150° apart
    tb = np.arange(0.0, 120.0, 1.0)
    td = tb + 0.5
    ref = _Lined("heading", tb, _spin(tb), "deg", None, "bench.csv", lines=np.arange(120) + 2)
    with pytest.raises(LogFormatError, match="changes by 150°") as info:
        align(ref, _channel("heading", td, _spin(td)), heading=True)
    assert info.value.path == "bench.csv" and info.value.line == 3  # sample 1, line 3
    assert "within 90°" in info.value.expected


def _north(t):
    return np.mod(350.0 + 0.5 * t, 360.0)  # crosses north at t = 20 s


def test_a_heading_across_north_without_heading_is_refused():
    tb = np.arange(0.0, 60.0, 0.5)
    td = tb + 0.25
    dev = _Lined("y", td, _north(td) + 0.1, "deg", None, "dev.csv", lines=np.arange(120) + 2)
    with pytest.raises(LogFormatError, match="heading across north") as info:
        align(_channel("x", tb, _north(tb), None, "bench.csv"), dev)
    # the device is the clock (same rate); the error leaves ±180° first near north (t ≈ 20 s)
    assert info.value.path == "dev.csv" and "--heading" in info.value.expected
    assert abs(td[info.value.line - 2] - 20.0) <= 1.0
    pair = align(_channel("x", tb, _north(tb)), dev, heading=True)
    # truth 0.1°; the spline of the bench heading is exact up to its 4th derivative (0 here)
    np.testing.assert_allclose(pair.error, 0.1, atol=1e-9)


def test_heading_is_detected_from_column_names_with_a_finding(tmp_path):
    tb = np.arange(0.0, 60.0, 0.5)
    td = tb + 0.25
    bench = _write(tmp_path / "bench.csv", "t,hdg", zip(tb, _north(tb), strict=True))
    dev = _write(tmp_path / "dev.csv", "t,hdg", zip(td, np.mod(_north(td) + 0.1, 360), strict=True))
    pair = load_pair(dev, bench)
    assert pair.heading and _codes(pair)[0] == "heading_detected"
    np.testing.assert_allclose(pair.error, 0.1, atol=2e-6)  # written to 6 decimals
    with pytest.raises(LogFormatError, match="heading across north") as info:
        load_pair(dev, bench, heading=False)
    assert info.value.path == str(dev)  # the full path of the log, for the web form


def test_pair_findings_reach_the_evaluation():
    t = np.arange(0.0, 60.0, 0.5)
    ref, dev = _channel("x", t + 5, _motion(t)), _channel("y", t, _motion(t) + 0.1)
    pair = align(ref, dev, rezero=True)
    ev = evaluate_pair(pair)
    assert "rezeroed" in [f["code"] for f in ev.finding_details]
    assert pair.findings[0]["text"] in ev.findings
    assert pair.to_dict()["findings"][0]["code"] == "rezeroed"


def test_a_gap_error_survives_pickling():
    import pickle

    err = GapError("dev.csv", 12, "a hole", "less", gap_s=60.0, t_s=1.0, max_gap_s=0.5)
    back = pickle.loads(pickle.dumps(err))
    assert (back.path, back.line, back.gap_s, back.max_gap_s) == ("dev.csv", 12, 60.0, 0.5)
    assert str(back) == str(err)
