"""Pair preparation: wrap_deg, alignment on the bench clock, latency, detrend.

Truths: the definition of the wrapped angle (congruent mod 360, in (−180, 180]); synthetic
signals whose delay and offset are set analytically by the test.
"""

import math
from datetime import UTC, datetime, timedelta

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from analysis.errors import LogFormatError, RecordTooShortError
from analysis.prepare import align, estimate_latency, load_pair, wrap_deg
from analysis.readers import Channel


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
