"""analysis.incremental.StreamPairing against independent truths: the reference exactly at
its own instants, a sine interpolated within the cubic Hermite's analytic error bound, the
same arrays whatever the pieces, the uniform grid of a clock with a missing sample, a hole
refused as :func:`analysis.prepare.align` refuses it, and headings across 0°/360°."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.incremental import StreamPairing

US = 1_000_000


def _feed(p, td, yd, tr, xr, cuts_d=None, cuts_r=None):
    cuts_d = [td.size] if cuts_d is None else cuts_d
    cuts_r = [tr.size] if cuts_r is None else cuts_r
    a = b = 0
    for cd, cr in zip(cuts_d, cuts_r, strict=True):
        p.add_device(td[a:cd], yd[a:cd])
        p.add_reference(tr[b:cr], xr[b:cr])
        a, b = cd, cr
        p.pair()
    return p


def test_on_the_reference_s_own_instants_the_reference_is_kept_exactly():
    rng = np.random.default_rng(1)
    t = (1_700_000_000 * US + np.arange(3000) * 50_000).astype(np.int64)
    x = rng.normal(0.0, 5.0, t.size)
    y = x + rng.normal(0.0, 0.1, t.size)
    p = _feed(StreamPairing(heading=False), t, y, t, x)
    assert p.fs == 20.0
    # the overlap starts at the reference's second instant; the last two wait for knots
    np.testing.assert_array_equal(p.x, x[1 : 1 + p.x.size])
    np.testing.assert_array_equal(p.y, y[1 : 1 + p.y.size])
    assert p.x.size == t.size - 3


def test_a_sine_is_interpolated_within_the_hermite_error_bound():
    # Catmull–Rom on a uniform grid is O(h³): |err| ≤ A·ω³·h³ (a bound, not the code)
    fs_r, f = 50.0, 0.3
    h, w, amp = 1.0 / fs_r, 2 * np.pi * f, 20.0
    tr = (np.arange(5000) * US / fs_r).astype(np.int64)
    td = (np.arange(2000) * 50_000 + 7_000).astype(np.int64)  # 20 Hz, 7 ms after
    p = _feed(
        StreamPairing(heading=False),
        td, amp * np.sin(w * td / US), tr, amp * np.sin(w * tr / US),
    )  # fmt: skip
    # the overlap starts at the device's first instant after the reference's second (57 ms)
    truth = amp * np.sin(w * td[1 : 1 + p.x.size] / US)
    assert np.max(np.abs(p.x - truth)) <= amp * (w * h) ** 3
    assert np.max(np.abs(p.x - truth)) > 0  # interpolated, not copied


def test_pieces_of_any_size_give_the_same_arrays_bit_for_bit():
    rng = np.random.default_rng(7)
    n = 6000
    td = (1_700_000_000 * US + np.arange(n) * 20_000 + rng.integers(-400, 400, n)).astype(np.int64)
    keep = np.ones(n, bool)
    keep[rng.choice(n, 30, replace=False)] = False  # a clock that misses samples
    td = td[keep]
    yd = (350.0 + 20.0 * np.sin(td / 3e6)) % 360.0
    tr = (1_700_000_000 * US - 300_000 + np.arange(2 * n) * 10_000).astype(np.int64)
    xr = (350.0 + 20.0 * np.sin(tr / 3e6)) % 360.0
    whole = _feed(StreamPairing(heading=True), td, yd, tr, xr)
    cd = [*np.sort(rng.integers(0, td.size, 200)).tolist(), td.size]
    cr = [*np.sort(rng.integers(0, tr.size, 200)).tolist(), tr.size]
    pieces = _feed(StreamPairing(heading=True), td, yd, tr, xr, cd, cr)
    assert whole.x.size > 5000 and whole.fs == pieces.fs
    np.testing.assert_array_equal(whole.x, pieces.x)
    np.testing.assert_array_equal(whole.y, pieces.y)
    # headings across 360°/0°: the error is the wrapped difference, not ±360
    err = (whole.y - whole.x + 180.0) % 360.0 - 180.0
    assert np.max(np.abs(err)) < 1e-3


def test_a_missing_sample_is_put_on_the_uniform_grid_by_its_nearest_neighbour():
    t = (np.arange(1000) * 100_000).astype(np.int64)  # 10 Hz
    y = np.arange(1000, dtype=float)
    drop = 600
    td, yd = np.delete(t, drop), np.delete(y, drop)
    p = _feed(StreamPairing(heading=False), td, yd, t, y)
    assert p.fs == 10.0
    k = drop - 1  # grid points count from the device's first instant after t[1]
    # the grid point of the missing sample takes a neighbour's (equidistant: the earlier)
    assert p.y[k] == drop - 1 and p.y[k - 1] == drop - 1 and p.y[k + 1] == drop + 1
    np.testing.assert_array_equal(p.x[k], p.y[k])  # x at that sample's own instant


def test_a_hole_stops_the_pairing_with_the_align_rule_s_limit():
    t = (np.arange(3000) * 20_000).astype(np.int64)  # 50 Hz: the limit is max(5 h, 0.25 s)
    y = np.zeros(t.size)
    gap = (t >= 30 * US) & (t < 30 * US + 300_000)  # 0.3 s without the device
    p = _feed(StreamPairing(heading=False), t[~gap], y[~gap], t, y)
    assert p.hole is not None and p.hole["code"] == "hole" and p.hole["stream"] == "device"
    assert p.hole["max_gap_s"] == pytest.approx(0.25)
    assert p.hole["gap_s"] == pytest.approx(0.32)
    assert p.x.size == pytest.approx(30 * 50 - 1, abs=1)  # up to the hole, nothing after
    short = (t >= 30 * US) & (t < 30 * US + 200_000)  # 0.2 s: under the limit, on the grid
    q = _feed(StreamPairing(heading=False), t[~short], y[~short], t, y)
    assert q.hole is None and q.x.size == t.size - 3
