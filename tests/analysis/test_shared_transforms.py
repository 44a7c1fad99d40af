"""The shared-transform engine against straightforward sums (issue 18 item 12).

``evaluate`` computes σ, ν and the band split from a few shared FFTs (the correlation grid,
a head–tail correction for the lags it wraps, a polyphase DFT of the bands' low bins, a chirp
z-transform for the noise band). Here each quantity is recomputed the plain way on a small
record — ``np.correlate`` for ``R̂_ε``, an explicit DFT matrix for the periodogram, the cosine
sums of the Blackman–Tukey estimate and Bartlett/Sokal's ν written out as a loop-free sum —
and must agree to 1e-9 relative: the optimisation may change rounding only.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from analysis._engine import LAG_WINDOWS, _dof_nfft, _ErrorSpectrum, _low_bins, lag_window
from analysis._numeric import next_fast_len
from analysis.spectral import evaluate

FS = 10.0
N = 2000
REL = 1e-9


def _records():
    rng = np.random.default_rng(7)
    t = np.arange(N) / FS
    x = 6.0 * np.sin(2 * np.pi * 0.08 * t) + 3.0 * np.sin(2 * np.pi * 0.21 * t + 1.0)
    b, a = scipy.signal.butter(2, 0.3)
    colored = scipy.signal.lfilter(b, a, rng.standard_normal(N))
    # closed: a correlated noise whose Sokal window closes after a few lags
    closed = x + 0.05 * colored + 0.02 * rng.standard_normal(N)
    # unclosed: a lag error at the motion's own lines (ρ does not decay): every lag to N/2
    # is summed, so the lags the correlation grid wraps (past L − N) are used
    lag = 0.4 * np.sin(2 * np.pi * 0.08 * t - 0.3) + 0.1 * np.sin(2 * np.pi * 0.21 * t + 0.2)
    unclosed = x + lag + 0.01 * rng.standard_normal(N)
    return {"closed": (x, closed), "unclosed": (x, unclosed)}


def _acf(ec):
    """``Σ_t ε_t ε_{t+k}``, k = 0…N−1, by ``np.correlate`` (no FFT)."""
    return np.correlate(ec, ec, mode="full")[ec.size - 1 :]


def _sokal_dof(r, n):
    """ν = N/τ, τ = 1 + 2 Σ_{k≤M} (1 − k/N)(N/(N − k))² ρ(k)², M the first ≥ 5 τ_c(M) (≤ N/2).

    ``τ_c = 1 + F·(τ − 1)`` is the correlated part's τ: ``F = (R(0)/R_c(0))²`` with
    ``R_c(0) = min(max(|R(1)|, 2R(1) − R(2)), R(0))``, clipped to ``[1, max(1, N/(20 τ))]``.
    """
    m_max = max(2, n // 2)
    k = np.arange(1, m_max + 1)
    g = (1.0 - k / n) * (n / (n - k)) ** 2
    tau = 1.0 + 2.0 * np.cumsum(g * (r[1 : m_max + 1] / r[0]) ** 2)
    r0s = min(max(abs(r[1]), 2.0 * r[1] - r[2]), r[0])
    crit = tau
    if r0s > 0:
        f = np.clip((r[0] / r0s) ** 2, 1.0, np.maximum(n / (20.0 * np.maximum(tau, 1.0)), 1.0))
        crit = 1.0 + f * (tau - 1.0)
    ok = np.flatnonzero(k >= 5.0 * crit)
    i = ok[0] if ok.size else tau.size - 1
    return n / max(tau[i], 1.0), bool(ok.size)


def _dft_power(ec, L):
    """``|Σ_t ε_t e^{−2πijt/L}|²``, j = 0…L/2, by an explicit DFT matrix."""
    j = np.arange(L // 2 + 1)[:, None]
    t = np.arange(ec.size)[None, :]
    E = np.exp(-2j * np.pi * ((j * t) % L) / L) @ ec
    return E.real**2 + E.imag**2


def _band_acf(power, L, j1, j2, m):
    """``irfft`` of ``power`` zeroed outside bins j1…j2, at lags 0…m, as cosine sums."""
    j = np.arange(power.size)
    c = np.where((j == 0) | (2 * j == L), 1.0, 2.0) * np.where((j >= j1) & (j <= j2), power, 0)
    k = np.arange(m + 1)[:, None]
    return (np.cos(2 * np.pi * ((k * j[None, :]) % L) / L) @ c) / L


def _bt_psd(r_e, m, fs, window="parzen"):
    """``G(f_j) = (2/fs)(w_0 R_0 + 2 Σ_k w_k R_k cos(πjk/M))`` written out."""
    w = lag_window(window, m)
    j = np.arange(m + 1)[:, None]
    k = np.arange(1, m + 1)[None, :]
    return (2.0 / fs) * (w[0] * r_e[0] + 2.0 * (np.cos(np.pi * j * k / m) @ (w[1:] * r_e[1:])))


def _rel(a, b):
    return abs(a - b) / max(abs(b), 1e-300)


@pytest.mark.parametrize("case", ["closed", "unclosed"])
def test_sigma_nu_and_band_shares_equal_the_plain_sums(case):
    x, y = _records()[case]
    ev = evaluate(x, y, FS)
    ec = (y - y.mean()) - (x - x.mean())
    r = _acf(ec)
    # σ: the area of the BT PSD is R̂_ε(0) (discrete Parseval)
    assert _rel(ev.sigma, np.sqrt(r[0] / N)) < REL
    # the PSD itself, from R̂_ε by the cosine sums
    m = round(ev.max_lag_s * FS)
    G = _bt_psd(r[: m + 1] / N, m, FS)
    assert np.max(np.abs(ev.psd - G)) < REL * np.max(G)
    # band shares: sums of the error's periodogram on the ν grid (issue 18 item 8), by an
    # explicit DFT matrix, one-sided (bins 0 and L/2 once), bins with f1 ≤ f < f2
    L = _dof_nfft(N)
    power = _dft_power(ec, L)
    j = np.arange(power.size)
    w = np.where((j == 0) | (2 * j == L), 1.0, 2.0)
    fc = (j / L) * FS
    total = np.dot(w, power)
    for name, band in ev.bands.items():
        sel = (fc >= band.f1) & ((fc < band.f2) | (band.f2 >= FS / 2))
        share = np.dot(w[sel], power[sel]) / total
        assert abs(band.fraction - share) < REL * max(share, 1e-3), name
    # ν of σ: Bartlett's formula, Sokal's window, R̂ by np.correlate
    nu, closed = _sokal_dof(r, N)
    assert closed == (case == "closed")
    assert ev.dof_sigma_method == ("correlation" if closed else "correlation-unclosed")
    assert _rel(ev.dof_sigma, nu) < REL
    # ν of each band: the same formula on the band-limited error (|E_j|² zeroed outside the
    # band on the ν grid L ≥ N + N/2), periodogram by a DFT matrix, ACF by cosine sums
    L = next_fast_len(N + N // 2)
    power = _dft_power(ec, L)
    fc = np.arange(power.size) / L * FS
    for name, band in ev.bands.items():
        sel = np.flatnonzero((fc >= band.f1) & (fc <= band.f2))
        if name == "drift" and "drift_band_unresolved" in {d["code"] for d in ev.finding_details}:
            assert band.dof == 2.0  # the record does not resolve the drift: one Fourier cell
            continue
        rb = _band_acf(power, L, sel[0], sel[-1], N // 2)
        nu_b, _ = _sokal_dof(rb, N)
        # the noise band (up to fs/2: the whole minus the band below, by a chirp z-transform)
        # is exact; a band well below fs/2 sums ρ² on a 16× oversampled lag grid (Poisson's
        # formula, the engine's documented shortcut), within a few tenths of a per cent
        assert _rel(band.dof, nu_b) < (REL if name == "noise" else 2e-2), name


@pytest.mark.parametrize("case", ["closed", "unclosed"])
def test_welch_spectra_equal_scipy_and_its_nu_the_plain_sum(case):
    x, y = _records()[case]
    ev = evaluate(x, y, FS, method="welch")
    kw = {"fs": FS, "nperseg": ev.nperseg, "nfft": next_fast_len(ev.nperseg)}
    xc, yc = x - x.mean(), y - y.mean()
    _, gxx = scipy.signal.welch(xc, **kw)
    _, gyy = scipy.signal.welch(yc, **kw)
    _, gxy = scipy.signal.csd(xc, yc, **kw)
    for g in (gxx, gyy, gxy):
        g[[0, -1] if kw["nfft"] % 2 == 0 else [0]] *= 2.0  # every ordinate a density
    resp = ev.response
    for ours, ref in ((resp.G_xx, gxx), (resp.G_yy, gyy), (resp.G_xy, gxy)):
        assert np.max(np.abs(ours - ref)) < REL * np.max(np.abs(ref))
    ge = gxx + gyy - 2 * gxy.real
    assert _rel(ev.sigma, np.sqrt(np.trapezoid(ge, np.arange(ge.size) * FS / kw["nfft"]))) < REL
    # r_e reported for Welch: R̂_ε to one segment, np.correlate
    r = _acf(yc - xc) / N
    assert np.max(np.abs(ev.r_e - r[: ev.r_e.size])) < REL * r[0]


def test_the_unwrapped_autocovariance_and_low_bins_equal_the_plain_sums():
    rng = np.random.default_rng(3)
    for n in (97, 1000, 2001):
        ec = np.cumsum(rng.standard_normal(n))  # a random walk: long lags matter
        ec -= ec.mean()
        grid = next_fast_len(n + n // 10)  # wraps lags past grid − N
        err = _ErrorSpectrum(ec, np.fft.rfft(ec, grid), grid)
        r = _acf(ec)
        got = err.r()
        assert got.size == max(2, n // 2) + 1
        assert np.max(np.abs(got - r[: got.size])) < REL * r[0]
        L = next_fast_len(n + n // 2)
        ref = _dft_power(ec, L)
        k = min(40, ref.size)
        assert np.max(np.abs(_low_bins(ec, L, k) - ref[:k])) < REL * ref.max()
        assert abs(err.total_power() - ref[1:].sum()) < REL * ref[1:].sum()


def test_lag_windows_keep_their_formulas():
    for name, c_w in LAG_WINDOWS.items():
        for m in (2, 3, 10, 1001):
            u = np.arange(m + 1) / m
            ref = {
                "parzen": np.where(u <= 0.5, 1 - 6 * u**2 + 6 * u**3, 2 * (1 - u) ** 3),
                "tukey-hanning": 0.5 * (1 + np.cos(np.pi * u)),
                "bartlett": 1 - u,
            }[name]
            assert np.max(np.abs(lag_window(name, m) - ref)) < 1e-15
        assert c_w > 0


def test_a_low_band_on_an_odd_small_grid_takes_its_exact_cosine_sums():
    # bins 0…225 on L = 9000: 16·226 points round up to the odd 3645, so the band's ACF is
    # summed lag by lag (chirp z) instead of on the oversampled grid — it must equal the
    # masked inverse FFT of the periodogram (here a DFT matrix and cosine sums)
    from analysis._engine import _DofEngine, _LowBand

    n, fs = 6000, 10.0
    rng = np.random.default_rng(11)
    b, a = scipy.signal.butter(2, 0.02)
    ec = scipy.signal.lfilter(b, a, rng.standard_normal(n)) + 0.1 * rng.standard_normal(n)
    ec -= ec.mean()
    grid = next_fast_len(n + 600)
    eng = _DofEngine(_ErrorSpectrum(ec, np.fft.rfft(ec, grid), grid))
    L = eng.nfft
    assert L == 9000 and next_fast_len(16 * 226) % 2 == 1
    assert isinstance(eng._acf(fs, 0.0, 0.25)[0], _LowBand)
    nu, _, _ = eng.dof(fs, 0.0, 0.25)
    power = np.abs(np.fft.fft(ec, L)[: L // 2 + 1]) ** 2  # a complex FFT, not the rfft path
    rb = _band_acf(power, L, 0, 225, n // 2)
    assert _rel(nu, _sokal_dof(rb, n)[0]) < REL


def test_the_blocked_loops_give_the_plain_sums(monkeypatch):
    # the polyphase low bins and Welch's segments are summed a block at a time; with blocks
    # of one row / one segment they must still be numpy's rfft of the whole grid and
    # scipy's welch/csd
    from analysis import _engine
    from analysis._engine import _divisor_at_least

    monkeypatch.setattr(_engine, "_BLOCK_BYTES", 4096)
    rng = np.random.default_rng(5)
    n = 200_003
    ec = np.cumsum(rng.standard_normal(n))
    ec -= ec.mean()
    L, k = _dof_nfft(n), 700
    rows = L // _divisor_at_least(L, max(2 * k + 2, 32768))
    assert rows >= 3 and n % rows  # several rows, each a block, and a part-filled last column
    ref = np.abs(np.fft.rfft(ec, L)[:k]) ** 2
    assert np.max(np.abs(_low_bins(ec, L, k) - ref)) < REL * ref.max()

    x, y = _records()["closed"]
    ev = evaluate(x, y, FS, method="welch", nperseg=256)
    kw = {"fs": FS, "nperseg": 256, "nfft": next_fast_len(256)}
    xc, yc = x - x.mean(), y - y.mean()
    _, gxx = scipy.signal.welch(xc, **kw)
    _, gxy = scipy.signal.csd(xc, yc, **kw)
    for g in (gxx, gxy):
        g[[0, -1] if kw["nfft"] % 2 == 0 else [0]] *= 2.0
    for ours, g in ((ev.response.G_xx, gxx), (ev.response.G_xy, gxy)):
        assert np.max(np.abs(ours - g)) < REL * np.max(np.abs(g))


def test_the_chirp_z_cosine_sums_from_any_first_lag_are_the_plain_sums():
    # truth: Σ_j a_j cos(2πjl/L) written out; a noise band's window that does not close in
    # the first lags is extended from the lag it reached (_LagSums), not summed again
    from analysis._engine import _cos_sums, _LagSums

    rng = np.random.default_rng(9)
    a, L = rng.random(51), 9000
    lags = np.arange(0, 701)
    ref = np.cos(2 * np.pi * np.outer(lags, np.arange(a.size)) / L) @ a
    for start, k in ((0, 700), (120, 700), (699, 700)):
        got = _cos_sums(a, L, k, start=start)
        assert np.max(np.abs(got - ref[start : k + 1])) < REL * np.abs(a).sum()
    sums = _LagSums(a, L)
    for k in (10, 40, 700, 300):
        assert np.max(np.abs(sums.prefix(k) - ref[: k + 1])) < REL * np.abs(a).sum()
