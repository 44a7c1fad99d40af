"""The private engine shared by :mod:`analysis.spectral` and :mod:`analysis.response`.

One path computes the auto- and cross-spectra of the reference and the device (Blackman–Tukey
from the correlation functions of formula 2, or Welch), the degrees of freedom of a variance
estimate and the χ² interval of σ; the public modules only choose parameters and shape the
results (the layering of scipy's ``_spectral_helper`` under ``welch``/``csd``). Nothing here
is public API: ``spectral`` and ``response`` both import it and neither imports the other's
private names; an import-linter contract in ``pyproject.toml`` keeps this module below them.

References are those of :mod:`analysis.spectral`: Jenkins & Watts (1968) Ch. 6 for lag
windows, Percival & Walden (1993) eq. (292b) for Welch's degrees of freedom, Bartlett (1946)
and Sokal (1997) for the degrees of freedom of a variance.
"""

from __future__ import annotations

import functools
import math
import sys
from typing import NamedTuple

import numpy as np

from analysis._numeric import chi2_ppf, next_fast_len
from analysis.angles import wrap_deg
from analysis.errors import AnalysisError, RecordTooShortError
from analysis.estimators import BLACKMAN_TUKEY, LAG_WINDOW_NAMES, SEGMENT_WINDOWS, WELCH

__all__ = ["LAG_WINDOWS", "band_variance", "lag_window"]

#: Lag windows (``estimators.LAG_WINDOW_NAMES``) and ``∫₋₁¹ w(u)² du`` (Jenkins & Watts 1968,
#: Table 6.5). Bandwidth ``b = fs / (M·∫w²)``, degrees of freedom ``ν = 2N / (M·∫w²)``:
#: Parzen b = 1.85·fs/M, ν = 3.71·N/M; Tukey–Hanning 1.33, 2.67; Bartlett 1.5, 3.
LAG_WINDOWS = dict(zip(LAG_WINDOW_NAMES, (151.0 / 280.0, 0.75, 2.0 / 3.0), strict=True))

#: A Blackman–Tukey estimate needs the maximum lag to be at most this fraction of the record
#: (ν ≥ 18 for Parzen); Welch needs at least this many segment lengths in the record.
_BT_MAX_LAG_FRACTION = 0.2
_WELCH_MIN_SEGMENTS = 3.0
#: Default maximum lag, as a fraction of the record (Parzen: ν ≈ 37).
_BT_DEFAULT_LAG_FRACTION = 0.1
#: Default Welch segment, as a fraction of the record (Hann, 50 % overlap: ν ≈ 28).
_WELCH_DEFAULT_SEGMENT_FRACTION = 0.125
_MIN_SAMPLES = 32
#: Relative spectral-vs-time σ disagreement that is reported (Welch loses what varies slower
#: than a segment; Blackman–Tukey's area equals the time-domain variance).
_SIGMA_MISMATCH = 0.02
#: Sokal's automatic window for ν: the correlation sum stops at the first lag M ≥ c·τ̂(M)
#: (the tail beyond holds about e^{−c} of Σρ² for an exponentially decaying ρ²).
_DOF_WINDOW_C = 5.0
#: Periods longer than ``T/_SLOW_CYCLES`` (half the record) are a drift the record hardly
#: resolves (the ``interval_unreliable`` finding and the interval's slow share).
_SLOW_CYCLES = 2.0
#: A given motion band is widened by this many resolution bandwidths on each side.
_BAND_WIDEN_CELLS = 2.5


def lag_window(name: str, m: int) -> np.ndarray:
    """Lag window ``w_k``, k = 0…M (one side; the window is even in k).

    Parameters
    ----------
    name : {"parzen", "tukey-hanning", "bartlett"}
        Parzen: ``1 − 6u² + 6|u|³`` for ``|u| ≤ 1/2``, ``2(1 − |u|)³`` for ``1/2 < |u| ≤ 1``;
        Tukey–Hanning: ``(1 + cos πu)/2``; Bartlett: ``1 − |u|``; ``u = k/M`` ([2], Ch. 6).
    m : int
        Maximum lag M, samples (≥ 2).

    Returns
    -------
    w : ndarray, shape (M + 1,)
        ``w_0 = 1`` and ``w_M = 0`` for all three windows.

    Notes
    -----
    Parzen and Bartlett have non-negative spectral windows, so their PSD estimates are
    non-negative and their coherence never exceeds 1; Tukey–Hanning has negative sidelobes
    and can give slightly negative ordinates next to strong peaks.
    """
    if m < 2:
        raise AnalysisError(f"maximum lag must be at least 2 samples, got {m}")
    u = np.arange(m + 1) / m
    if name == "parzen":
        # by halves, products for powers: the same values as the formula, some 10× faster
        w = np.empty(m + 1)
        h = int(np.searchsorted(u, 0.5, side="right"))  # u[:h] ≤ 1/2
        a = u[:h]
        w[:h] = 1.0 - 6.0 * (a * a) + 6.0 * (a * a * a)
        b = 1.0 - u[h:]
        w[h:] = 2.0 * (b * b * b)
        return w
    if name == "tukey-hanning":
        return 0.5 * (1.0 + np.cos(np.pi * u))
    if name == "bartlett":
        return 1.0 - u
    raise AnalysisError(
        f"unknown lag window {name!r} (expected one of {', '.join(sorted(LAG_WINDOWS))})"
    )


def band_variance(f, G, f1: float, f2: float) -> float:
    """Area of a one-sided PSD over ``[f1, f2]``.

    Parameters
    ----------
    f : array_like
        Increasing frequencies, Hz.
    G : array_like
        PSD at `f`, unit²/Hz.
    f1, f2 : float
        Band edges, Hz, clipped to ``[f[0], f[-1]]``.

    Returns
    -------
    float
        ``∫_{f1}^{f2} G df`` by the trapezoid rule with G linear between grid points (exact
        for that interpolant, so adjacent bands add up to the whole area), unit².
    """
    f = np.asarray(f, dtype=float)
    G = np.asarray(G, dtype=float)
    lo, hi = max(float(f1), f[0]), min(float(f2), f[-1])
    if hi <= lo:
        return 0.0
    inside = (f > lo) & (f < hi)
    ff = np.concatenate(([lo], f[inside], [hi]))
    gg = np.concatenate(([np.interp(lo, f, G)], G[inside], [np.interp(hi, f, G)]))
    return float(np.trapezoid(gg, ff))


class _Spectra(NamedTuple):
    """Auto/cross spectra of one estimator, shared by :func:`evaluate` and the response."""

    f: np.ndarray
    G_xx: np.ndarray
    G_yy: np.ndarray
    G_xy: np.ndarray  # complex
    G_e: np.ndarray
    r_e: np.ndarray
    method: str
    window: str
    max_lag: int | None
    nperseg: int | None
    resolution_hz: float
    dof: float
    notes: tuple[str, ...]
    #: The error's periodogram and autocovariance on the ν grid (``shared=True``), else None.
    err: _ErrorSpectrum | None = None


def _spectra(
    xc, yc, fs, *, method, max_lag_s, resolution_hz, nperseg, window, shared=False, ec=None
) -> _Spectra:
    """The estimator's auto/cross spectra; with ``shared`` also the error's :class:`_ErrorSpectrum`.

    `ec`, when given, is ``yc − xc`` as the caller has it already (not computed again).

    Blackman–Tukey: :func:`_correlate_shared` (two forward, three inverse FFTs on one grid).
    Welch: the segments of x and y are transformed once (the quantities of
    ``scipy.signal.welch``/``csd``), and the error once, forward and back, on ``N + nperseg``.
    """
    n = xc.size
    duration = n / fs
    if method == BLACKMAN_TUKEY:
        if nperseg is not None:
            raise AnalysisError("nperseg applies to method='welch'; use max_lag_s")
        window = window or LAG_WINDOW_NAMES[0]
        if window not in LAG_WINDOWS:
            raise AnalysisError(
                f"unknown lag window {window!r} (expected one of {', '.join(sorted(LAG_WINDOWS))})"
            )
        c_w = LAG_WINDOWS[window]
        m = _bt_lag(n, fs, c_w, window, max_lag_s, resolution_hz)
        r_x, r_y, r_xy, r_yx, r_e, err = _correlate_shared(xc, yc, m, shared=shared, ec=ec)
        w = lag_window(window, m)
        scale = 2.0 / fs  # G = 2·Δt·Σ w R e^{−jωτ}: one-sided, formula 1
        G_xx = _bt_sym(w * r_x, m) * scale
        G_xy = _bt_cross(w * r_xy, w * r_yx, m) * scale
        G_e = _bt_sym(w * r_e, m) * scale
        # the transform is linear and R_y = R_ε − R_x + R_xy + R_yx: so is G_yy, one FFT fewer
        G_yy = G_e - G_xx + 2.0 * G_xy.real if r_y.any() else np.zeros(m + 1)
        sum_w2 = 2.0 * np.sum(w**2) - 1.0  # Σ_{k=−M}^{M} w_k²
        return _Spectra(
            f=_grid(m, fs),
            G_xx=G_xx,
            G_yy=G_yy,
            G_xy=G_xy,
            G_e=G_e,
            r_e=r_e,
            method=BLACKMAN_TUKEY,
            window=window,
            max_lag=m,
            nperseg=None,
            resolution_hz=fs / sum_w2,
            dof=2.0 * n / sum_w2,
            notes=(
                f"Blackman–Tukey: formula 2 on biased (1/N) FFT correlation functions, "
                f"{window} lag window, maximum lag {m / fs:.4g} s",
            ),
            err=err,
        )

    if max_lag_s is not None:
        raise AnalysisError("max_lag_s applies to method='blackman-tukey'; use nperseg")
    if window not in (None, *SEGMENT_WINDOWS):
        raise AnalysisError(f"Welch uses the Hann segment window, got window={window!r}")
    seg = _welch_segment(n, fs, nperseg, resolution_hz)
    nfft = next_fast_len(seg)
    win = _hann(seg)  # Welch only: the Blackman–Tukey path does not import scipy.signal
    f, G_xx, G_yy, G_xy = _welch_spectra(xc, yc, fs, win, seg // 2, nfft)
    G_e = G_xx + G_yy - 2.0 * G_xy.real  # Fourier transform of formula 2
    if shared:
        ec = yc - xc if ec is None else ec
        grid = next_fast_len(n + seg)
        err = _ErrorSpectrum(ec, np.fft.rfft(ec, grid), grid)
        r_e = err.r(seg) / n
    else:
        err = None
        r_e = _autocorrelate(yc - xc if ec is None else ec, seg)
    return _Spectra(
        f=f,
        G_xx=G_xx,
        G_yy=G_yy,
        G_xy=G_xy,
        G_e=G_e,
        r_e=r_e,
        method=WELCH,
        window="hann",
        max_lag=None,
        nperseg=seg,
        resolution_hz=fs * np.sum(win**2) / np.sum(win) ** 2,
        dof=_welch_dof(win, seg // 2, n),
        notes=(
            f"Welch: Hann segments of {seg / fs:.4g} s, 50 % overlap, "
            f"{1 + (n - seg) // (seg - seg // 2)} segments, record {duration:.4g} s",
        ),
        err=err,
    )


def _welch_spectra(xc, yc, fs, win, noverlap, nfft):
    """Welch's one-sided G_xx, G_yy, G_xy (densities at every ordinate), each segment once.

    The quantities of ``scipy.signal.welch(x)``, ``welch(y)`` and ``csd(x, y)`` with
    ``detrend="constant"``, ``scaling="density"`` and ``average="mean"`` (``conj(X)·Y``:
    ``R_xy(τ) = E[x(t) y(t+τ)]``), except that the 0 Hz and Nyquist ordinates are doubled
    like the rest (so that the trapezoid rule gives scipy's area): ``G = 2·mean_s(conj(X_s)
    Y_s)/(fs·Σw²)``. Each signal's segments are transformed once, where the three scipy
    calls transform x twice and y twice, a few segments at a time (:data:`_BLOCK_BYTES`: no
    working array of the record's size).
    """
    from numpy.lib.stride_tricks import sliding_window_view

    seg = win.size
    step = seg - noverlap
    scale = 2.0 / (fs * float(np.sum(win * win)))
    size = nfft // 2 + 1

    def segments(s):
        s = s - s.mean(axis=-1, keepdims=True)
        s *= win
        return np.fft.rfft(s, nfft, axis=-1)

    sx = sliding_window_view(xc, seg)[::step]
    sy = sliding_window_view(yc, seg)[::step]
    nseg = sx.shape[0]
    per = max(1, min(nseg, _BLOCK_BYTES // (16 * size)))
    # the sums over the segments, segment after segment (the order one einsum / sum over all
    # of them takes): Σ Re², Σ Im² of X and of Y, Σ conj(X)·Y
    acc = [np.zeros(size) for _ in range(4)]
    G_xy = np.zeros(size, dtype=complex)
    for i0 in range(0, nseg, per):
        X = segments(sx[i0 : i0 + per])
        Y = segments(sy[i0 : i0 + per])
        for r in range(X.shape[0]):
            for a, part in zip(acc, (X.real, X.imag, Y.real, Y.imag), strict=True):
                a += np.einsum("j,j->j", part[r], part[r])
        np.conjugate(X, out=X)
        X *= Y
        for r in range(X.shape[0]):
            G_xy += X[r]
    G_xx = acc[0] + acc[1]
    G_yy = acc[2] + acc[3]
    k = scale / nseg
    f = np.arange(nfft // 2 + 1) * (1.0 / (nfft * (1.0 / fs)))  # scipy's rfftfreq
    return f, G_xx * k, G_yy * k, G_xy * k


def _prepare(x, y, fs, *, heading, detrend, error=False):
    """Validate, wrap (headings), centre and detrend; return x_c, y_c, mean error, notes
    (and, with `error`, ``ε_c = y_c − x_c`` in the buffer the mean error was taken from)."""
    if not (isinstance(fs, int | float | np.floating | np.integer) and math.isfinite(fs)):
        raise AnalysisError(f"fs must be a finite number of hertz, got {fs!r}")
    if fs <= 0:
        raise AnalysisError(f"fs must be positive, got {fs} Hz")
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.ndim != 1 or y.ndim != 1 or x.size != y.size:
        raise AnalysisError(
            f"x and y must be 1-D arrays of one length, got shapes {x.shape} and {y.shape}"
        )
    sums = []  # Σx, Σy: the finite check's sums are the means' (np.mean is this sum over n)
    for name, arr in (("x", x), ("y", y)):
        sums.append(np.add.reduce(arr))
        if math.isfinite(float(sums[-1])):
            continue  # a NaN or ±inf makes the sum non-finite; only then look for it
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise AnalysisError(
                f"{name} has {bad.size} non-finite values (first at index {bad[0]}); "
                "expected finite angles in degrees"
            )
    n = x.size
    if n < _MIN_SAMPLES:
        raise RecordTooShortError(
            f"record of {n} samples is too short for a spectral estimate "
            f"(expected at least {_MIN_SAMPLES})",
            duration_s=n / fs,
            required_s=_MIN_SAMPLES / float(fs),
            code="too_few_samples",
            params={"samples": int(n), "required": _MIN_SAMPLES},
        )
    notes = []
    if heading:
        e = wrap_deg(y - x)
        x = np.unwrap(x, period=360.0)
        y = x + e
        notes.append(
            "heading: error wrapped into (−180°, 180°]; R_x, R_y, R_xy, R_yx computed on the "
            "unwrapped reference x_u and the device on the same turn, y_u = x_u + wrap(y − x)"
        )
    d = y - x
    e_mean = float(np.mean(d))
    if detrend in (None, "constant"):
        xc = x - (x.mean() if heading else sums[0] / n)
        yc = y - (y.mean() if heading else sums[1] / n)
    elif detrend == "linear":
        import scipy.signal

        xc = scipy.signal.detrend(x, type="linear")
        yc = scipy.signal.detrend(y, type="linear")
        notes.append("a least-squares line was removed from x and y (and so from the error)")
    else:
        raise AnalysisError(f"detrend must be None, 'constant' or 'linear', got {detrend!r}")
    if error:
        return xc, yc, e_mean, notes, np.subtract(yc, xc, out=d)
    return xc, yc, e_mean, notes


def _default_lag(n: int) -> int:
    return max(2, int(n * _BT_DEFAULT_LAG_FRACTION))


def _bt_lag(n, fs, c_w, window, max_lag_s, resolution_hz) -> int:
    duration = n / fs
    if max_lag_s is not None and resolution_hz is not None:
        raise AnalysisError("give max_lag_s or resolution_hz, not both")
    if resolution_hz is not None:
        if not resolution_hz > 0:
            raise AnalysisError(f"resolution_hz must be positive, got {resolution_hz}")
        m = math.ceil(fs / (resolution_hz * c_w))
        asked = f"a resolution of {resolution_hz:g} Hz with the {window} lag window"
    elif max_lag_s is not None:
        if not max_lag_s > 0:
            raise AnalysisError(f"max_lag_s must be positive, got {max_lag_s}")
        m = round(max_lag_s * fs)
        asked = f"a maximum lag of {max_lag_s:g} s"
    else:
        return _default_lag(n)
    m = max(m, 2)
    if m > _BT_MAX_LAG_FRACTION * n:
        need = m / (_BT_MAX_LAG_FRACTION * fs)
        raise RecordTooShortError(
            f"record of {duration:.4g} s is too short for {asked}: it needs at least "
            f"{need:.4g} s (maximum lag {m / fs:.4g} s at most a fifth of the record)",
            duration_s=duration,
            required_s=need,
            code="record_too_short",
            params={"duration_s": duration, "required_s": need},
        )
    return m


def _welch_segment(n, fs, nperseg, resolution_hz) -> int:
    duration = n / fs
    if nperseg is not None and resolution_hz is not None:
        raise AnalysisError("give nperseg or resolution_hz, not both")
    if resolution_hz is not None:
        if not resolution_hz > 0:
            raise AnalysisError(f"resolution_hz must be positive, got {resolution_hz}")
        seg = math.ceil(1.5 * fs / resolution_hz)  # Hann ENBW = 1.5·fs/nperseg
        asked = f"a resolution of {resolution_hz:g} Hz (Hann segments of {seg / fs:.4g} s)"
    elif nperseg is not None:
        seg = int(nperseg)
        if seg < 8:
            raise AnalysisError(f"nperseg must be at least 8 samples, got {nperseg}")
        asked = f"segments of {seg} samples ({seg / fs:.4g} s)"
    else:
        return max(8, int(n * _WELCH_DEFAULT_SEGMENT_FRACTION))
    seg = max(seg, 8)
    if seg * _WELCH_MIN_SEGMENTS > n:
        need = seg * _WELCH_MIN_SEGMENTS / fs
        raise RecordTooShortError(
            f"record of {duration:.4g} s is too short for {asked}: it needs at least "
            f"{need:.4g} s (three segment lengths)",
            duration_s=duration,
            required_s=need,
            code="record_too_short",
            params={"duration_s": duration, "required_s": need},
        )
    return seg


def _correlate(xc, yc, m):
    """Biased R_x, R_y, R_xy, R_yx at lags 0…m by FFT zero-padded to L ≥ N + m (no wrap)."""
    n = xc.size
    nfft = next_fast_len(n + m)
    X = np.fft.rfft(xc, nfft)
    Y = np.fft.rfft(yc, nfft)
    r_x = np.fft.irfft(X.real**2 + X.imag**2, nfft)[: m + 1] / n
    r_y = np.fft.irfft(Y.real**2 + Y.imag**2, nfft)[: m + 1] / n
    X = np.conj(X, out=X)
    X *= Y  # conj(X)·Y
    del Y
    c = np.fft.irfft(X, nfft)
    r_xy = c[: m + 1] / n
    r_yx = np.concatenate((c[:1], c[: nfft - m - 1 : -1])) / n  # R_xy(−k), k = 0…m
    return r_x, r_y, r_xy, r_yx


def _dof_nfft(n: int) -> int:
    """The ν engine's grid: zero padding to ``L ≥ N + N/2``, so ``R̂_ε`` is exact to lag N/2."""
    return next_fast_len(n + max(2, n // 2))


class _ErrorSpectrum:
    """The centred error's autocovariance to lag N/2 and its periodogram on the ν grid.

    ``r(m)`` is ``N·R̂_ε(k) = Σ_t ε_t ε_{t+k}``, k = 0…m ≤ N/2, exact: the inverse FFT of
    ``|E|²`` on the grid ``L ≥ N + M`` the correlation functions already use gives
    ``R(k) + R(L − k)``; the wrapped term, nonzero for ``k > L − N`` only, is the correlation
    of the record's head with its tail (one short FFT correlation, taken only when a lag past
    ``L − N`` is asked for). ``power_low(k)`` is ``|E_j|²``, j < k, on the ν grid
    ``nfft = L_ν ≥ N + N/2`` (the bands' grid) by a polyphase DFT (``_low_bins``) — the bands
    below the motion band's top need a few hundred bins of it, not a transform of 1.5 N points;
    ``power_full()`` transforms the whole grid, for a band that needs it. ``total_power()`` is
    ``Σ_{j≥1} |E_j|²`` by Parseval. One forward and one inverse FFT of the record's own grid,
    shared by the PSD, ν, the bands and the mean's interval.
    """

    def __init__(self, ec, E, grid: int, *, out=None):
        n = ec.size
        self.n = n
        self.ec = ec
        self.grid = grid
        self.m_max = max(2, n // 2)
        self.nfft = _dof_nfft(n)
        self.size = self.nfft // 2 + 1
        # E is consumed; `out` (length grid) takes the inverse transform and is kept
        c = np.fft.irfft(_power(E, out=E), grid, out=out)
        self._exact = min(grid - n, self.m_max)  # lags 0…_exact have no wrapped term
        self._c = c[: min(self.m_max, grid - 1) + 1]
        self._r: np.ndarray | None = None
        self._low = np.empty(0)
        self._plan = 0
        self._full: np.ndarray | None = None
        self._total: float | None = None
        self._edges: tuple[float, float] | None = None

    def r(self, m: int | None = None) -> np.ndarray:
        """``N·R̂_ε(k)``, k = 0…m (default N/2)."""
        m = self.m_max if m is None else min(int(m), self.m_max)
        if m <= self._exact:
            return self._c[: m + 1]
        r = self._r
        if r is None:
            r = self._r = self._unwrap()
        return r[: m + 1]

    def _unwrap(self):
        n, L, mm = self.n, self.grid, self.m_max
        r = self._c[: mm + 1].copy()
        k0 = L - n + 1  # the first lag with a wrapped term R(L − k)
        if k0 <= mm:
            j0 = L - mm  # R(j) for j = j0…N−1: head ε[:D] against tail ε[j0:]
            d = n - j0
            f = next_fast_len(2 * d - 1)
            h = np.fft.rfft(self.ec[:d], f)
            g = np.fft.rfft(self.ec[j0:], f)
            h = np.conj(h, out=h)
            h *= g
            del g
            corr = np.fft.irfft(h, f)[:d]  # corr[i] = N·R̂(j0 + i)
            r[k0:] -= corr[::-1]  # k = k0…m_max ↔ j = L − k = j0 + (m_max − k)
        return r

    def plan_low(self, k: int) -> None:
        """Say that bins j < `k` will be asked for: the first :meth:`power_low` computes them
        all (one polyphase pass for the slow share, the drift, the motion and a user's band,
        where asking one band after the other would repeat it for each larger band)."""
        self._plan = max(self._plan, min(int(k), self.size))

    def power_low(self, k: int) -> np.ndarray:
        """``|E_j|²`` on the ν grid for j = 0…k−1."""
        k = min(int(k), self.size)
        if self._full is not None:
            return self._full[:k]
        if k > self._low.size:
            want = max(k, self._plan)
            if 16 * want > self.size:
                return self.power_full()[:k]
            # one polyphase pass serves the slow share, the drift and the motion band
            want = min(max(want, 2 * self._low.size, 1024), self.size)
            self._low = _low_bins(self.ec, self.nfft, want)
        return self._low[:k]

    def power_full(self) -> np.ndarray:
        full = self._full
        if full is None:
            E = np.fft.rfft(self.ec, self.nfft)
            full = np.square(E.real)
            full += np.square(E.imag)
            self._full = full
        return full

    def edge_power(self) -> tuple[float, float]:
        """``(|E_0|², |E_{L/2}|²)`` on the ν grid (``(Σε)²`` and ``(Σ(−1)^t ε_t)²``; the
        second 0 for an odd L), each summed once for the total and every band."""
        edges = self._edges
        if edges is None:
            e = self.ec
            e0 = float(np.sum(e)) ** 2
            e_ny = float(np.sum(e[0::2]) - np.sum(e[1::2])) ** 2 if self.nfft % 2 == 0 else 0.0
            edges = self._edges = (e0, e_ny)
        return edges

    def total_power(self) -> float:
        """``Σ_{j=1}^{nfft/2} |E_j|²`` = ``(L·Σε² − |E_0|² + |E_{L/2}|²)/2`` (Parseval)."""
        total = self._total
        if total is None:
            e = self.ec
            e0, e_ny = self.edge_power()
            s = self.nfft * _dot(e, e) - e0
            if self.nfft % 2 == 0:
                s += e_ny
            total = self._total = 0.5 * s
        return total


#: Working arrays are kept to blocks of about this many bytes: in this process a freshly
#: allocated page costs more than streaming through it many times (glibc maps blocks over
#: 32 MB anew on every call, and each first touch is a page fault).
_BLOCK_BYTES = 1 << 24


def _low_bins(e, L: int, k: int) -> np.ndarray:
    """``|rfft(e, L)[j]|²`` for j = 0…k−1 by a polyphase DFT (exact, O(L log q + k·L/q)).

    With ``L = q·p`` and ``t = s·p + r``: ``E_j = Σ_r e^{−2πijr/L} Σ_s e_{sp+r} e^{−2πijs/q}``;
    the inner sums for j < q/2 are p real FFTs of length q (cache-sized), the outer a k × p
    product with the twiddles, summed over blocks of rows (:data:`_BLOCK_BYTES`) so that no
    working array of the record's size is allocated.
    """
    n = e.size
    q = _divisor_at_least(L, max(2 * k + 2, 32768))
    p = L // q
    whole = n // p
    cols = e[: whole * p].reshape(whole, p)  # cols[s, r] = e[s·p + r]
    tail = e[whole * p :]  # e[whole·p + r], r < tail.size: column `whole` of the first rows
    j = np.arange(k, dtype=np.int64)
    rows = max(1, min(p, _BLOCK_BYTES // (8 * q)))
    a = np.zeros((rows, q))  # a[r, s], zero-padded to q
    E = np.zeros(k, dtype=complex)
    for r0 in range(0, p, rows):
        r1 = min(r0 + rows, p)
        blk = a[: r1 - r0]
        blk[:, :whole] = cols[:, r0:r1].T
        if whole < q:
            blk[:, whole] = 0.0
            t = tail[r0:r1]
            blk[: t.size, whole] = t
        F = np.fft.rfft(blk, axis=1)[:, :k]  # F[r, j]
        rr = np.arange(r0, r1, dtype=np.int64)
        tw = np.exp(-2j * np.pi * (np.outer(rr, j) % L) / L)
        E += np.einsum("rj,rj->j", tw, F)
    return np.square(E.real) + np.square(E.imag)


def _divisor_at_least(L: int, m: int) -> int:
    """The smallest divisor of the 5-smooth L that is ≥ m (L itself if none smaller)."""
    best = L
    a = 1
    while a <= L:
        b = a
        while b <= L:
            c = b
            while c <= L:
                if L % c == 0 and m <= c < best:
                    best = c
                c *= 5
            b *= 3
        a *= 2
    return best


def _correlate_shared(xc, yc, m, *, shared, ec=None):
    """R_x, R_y, R_xy, R_yx, R_ε at lags 0…m (biased, 1/N) and the error spectrum.

    ``X``, ``Y`` forward on one grid ``L ≥ N + m``; ``R_x = IFFT|X|²/N`` and
    ``R_xy = IFFT(conj(X)·Y)/N`` (``R_yx`` its negative lags). ``R_ε`` is the biased
    autocovariance of ``ε_c = y_c − x_c``, which formula 2 equals exactly: the
    :class:`_ErrorSpectrum` of ``E = Y − X`` (one more inverse FFT; lags to N/2 for ν, the
    bands and the mean's interval). ``R_y`` follows from formula 2, ``R_ε − R_x + R_xy + R_yx``
    (0 exactly for a device that does not move): five transforms of N + m points where the
    four functions and ν's own took five of them and two of 1.5 N. ``R_ε`` from ``ε``
    directly keeps the digits formula 2's sum of four large functions loses.
    """
    n = xc.size
    nfft = next_fast_len(n + m)
    X = np.fft.rfft(xc, nfft)
    Y = np.fft.rfft(yc, nfft)
    E = Y - X
    # the three inverse transforms into one output, the error's last (its lags are kept):
    # conj(X)·Y in Y's place, then |X|² there, then |E|² in E's place
    np.conjugate(X, out=X)
    np.multiply(X, Y, out=Y)  # conj(X)·Y, operands in that order (the rounding of X *= Y)
    c = np.fft.irfft(Y, nfft)
    r_xy = c[: m + 1] / n
    r_yx = np.concatenate((c[:1], c[: nfft - m - 1 : -1])) / n  # R_xy(−k), k = 0…m
    np.fft.irfft(_power(X, out=Y), nfft, out=c)  # |conj X|² = |X|²
    r_x = c[: m + 1] / n
    del X, Y
    err = _ErrorSpectrum(yc - xc if ec is None else ec, E, nfft, out=c)  # E consumed: |E|²
    del E
    r_e = err.r(m) / n
    # a device that does not move: R_y = 0 exactly, not the rounding of R_ε − R_x
    r_y = r_e - r_x + r_xy + r_yx if yc.any() else np.zeros(m + 1)
    return r_x, r_y, r_xy, r_yx, r_e, (err if shared else None)


def _power(F, *, out):
    """``|F|²`` written into the complex array `out` (which may be F itself), imaginary part
    0: the spectrum ``irfft`` takes as it is. A real power spectrum would be cast to a new
    complex array inside ``irfft`` (a pass and an allocation of the record's size);
    ``Re² + Im²`` in that order, the values a real ``square + square`` gives, squared on the
    contiguous (re, im) pairs.
    """
    pairs = out.view(float).reshape(-1, 2)
    np.square(F.view(float).reshape(-1, 2), out=pairs)
    pairs[:, 0] += pairs[:, 1]
    pairs[:, 1] = 0.0
    return out


def _autocorrelate(ec, m):
    n = ec.size
    nfft = next_fast_len(n + m)
    E = np.fft.rfft(ec, nfft)
    return np.fft.irfft(E.real**2 + E.imag**2, nfft)[: m + 1] / n


def _grid(m, fs):
    return np.arange(m + 1) * (fs / (2.0 * m))


def _bt_sym(c, m):
    """Σ_{k=−M}^{M} c_|k| e^{−jπjk/M} at j = 0…M for an even sequence (length-2M DFT)."""
    seq = np.empty(2 * m)
    seq[: m + 1] = c
    seq[m + 1 :] = c[1:m][::-1]
    return np.fft.rfft(seq).real


def _bt_cross(c_pos, c_neg, m):
    """Σ_k c_k e^{−jπjk/M} at j = 0…M with c_k = c_pos[k] (k ≥ 0), c_neg[−k] (k < 0)."""
    seq = np.empty(2 * m)
    seq[: m + 1] = c_pos
    seq[m + 1 :] = c_neg[1:m][::-1]
    return np.fft.rfft(seq)


def _cumtrapz(G, f):
    out = np.zeros(f.size)
    np.cumsum(0.5 * (G[1:] + G[:-1]) * np.diff(f), out=out[1:])
    return out


class _DofEngine:
    """ν of quadratic estimates ``Σ a_t ε_t²`` from the error's own correlation function.

    Bartlett (1946): for a Gaussian ε, ``Var(Σ a_t ε_t²) = 2 Σ_k A(k)·R(k)²`` with
    ``A(k) = Σ_t a_t a_{t+k}``, so with ``Σ a_t = 1``

        ν = 2·E²/Var = R(0)² / Σ_k A(k)·R(k)² = 1 / (A(0)·τ),   τ = Σ_k (A(k)/A(0))·ρ(k)²

    (``a_t = 1/N`` for the Blackman–Tukey area ``R̂_ε(0)``: ``ν = N/τ``; the Hann² weights of
    the overlapping segments for Welch). ``τ`` is estimated from ``R̂_ε`` of the whole record
    (for a band, of the band-limited error: ``|E_j|²`` zeroed outside the band), rescaled by
    ``N/(N − k)`` (the biased estimator's ``E R̂(k) = (1 − k/N)·R(k)``), and summed over
    ``|k| ≤ M`` with Sokal's automatic window: the first ``M ≥ c·τ̂(M)``, ``c = 5``. No lag
    window widens the bandwidth: a resonance of damping ζ keeps its ``τ ≈ fs/(2ζω₀)``. The
    noise of ``R̂(k)²`` (``Var R̂(k) ≈ Σ R²/N``, growing ``τ̂`` by about ``2M/N``) is left in:
    it offsets the downward bias of ``ρ̂(k)`` on records only a few ``τ`` long, and
    ``benchmarks/bench_coverage.py`` shows ν's median within some 20 % of the true ν and the
    coverage at 95 ± 2 % with it. When no ``M ≤ N/2`` meets the rule the error is correlated
    over a good part of the record (a drift the record does not resolve): ν is then that of
    ``M = N/2`` and the result is marked unclosed.

    Cost: no transform of the record of its own. The whole error's ``R̂_ε`` (to N/2) and the
    low bins of ``|E_j|²`` on the grid ``L_ν ≥ N + N/2`` come from the evaluation's
    :class:`_ErrorSpectrum` (the transforms the PSD already made, a head–tail correction, a
    polyphase DFT); a band well below fs/2 takes one small inverse FFT (``_band_acf``), and a
    band that reaches fs/2 (the noise band) is the whole minus the band below it, evaluated at
    the lags Sokal's window needs by a chirp z-transform (``_cos_sums``). The lag sums stop
    at the first lag that closes the window.

    References: M. S. Bartlett, J. R. Statist. Soc. Suppl. 8 (1946) 27–41; A. D. Sokal,
    "Monte Carlo methods in statistical mechanics", in Functional Integration, Plenum, 1997,
    Sect. 3 (automatic windowing).
    """

    def __init__(self, err, a=None, *, q=1):
        if isinstance(err, np.ndarray):  # a bare centred error: transform it here
            n = err.size
            grid = next_fast_len(n + 2)
            err = _ErrorSpectrum(err, np.fft.rfft(err, grid), grid)
        n = err.n
        self.err = err
        self.n = n
        self.m_max = err.m_max
        self.nfft = err.nfft
        self.size = err.size
        m = self.m_max
        # (N/(N − k))², k = 0…N/2, at the lags a sum reaches only (_LagWeights)
        self.unbias = _LagWeights(lambda k: (n / (n - k)) ** 2, m)
        # uniform weights 1/N: A(k)/A(0) = 1 − k/N (the time-domain variance, BT's area)
        self.weights = {"uniform": (1.0 / n, _LagWeights(lambda k: 1.0 - k / n, m))}
        if a is not None:
            self.weights["estimator"] = (_dot(a, a), _weights_acf(a, m, q))
        else:
            self.weights["estimator"] = self.weights["uniform"]
        self._r: dict = {}
        self._total = None

    # -- frequencies of the grid: bin j is at (j/nfft)·fs, the value numpy's arange gives

    def _fc(self, j, fs):
        return (j / self.nfft) * fs

    def _first_bin(self, f, fs, *, strict=False):
        """The first bin j with ``fc_j ≥ f`` (``> f`` with `strict`), ``fc_j = (j/nfft)·fs``."""
        last = self.size
        j = min(max(0, int(f / fs * self.nfft) - 2), last)
        while j < last and (self._fc(j, fs) <= f if strict else self._fc(j, fs) < f):
            j += 1
        return j

    def plan_bands(self, fs, edges) -> None:
        """Say which band edges (Hz) the bands will ask for, so that the low bins they need
        come from one polyphase pass (:meth:`_ErrorSpectrum.plan_low`); edges at fs/2 need
        none of their own."""
        low = [f for f in edges if 0.0 < f < fs / 2.0]
        if low:
            self.err.plan_low(self._first_bin(max(low), fs, strict=True) + 1)

    def _acf(self, fs, f1, f2):
        """``R̂`` of the error (or of its band [f1, f2] Hz) and the lag step ``s`` (samples).

        A band well below fs/2 is band-limited, and so is ``ρ²`` (to twice its top): its
        inverse FFT is taken on a grid 16× its top frequency, i.e. at lags ``k·s`` with
        ``s = nfft/n'`` — Poisson's summation formula then gives the lag sums exactly as
        ``s·Σ_k' g(k's)`` at a fraction of the cost. A band that reaches fs/2 is returned as
        a :class:`_UpperBand` (the whole minus the band below it, lag by lag on demand).
        """
        if f1 is None:
            return _Whole(self.err), 1.0
        key = (f1, f2)
        if key not in self._r:
            self._r[key] = self._band_acf(fs, f1, f2)
        return self._r[key]

    def _band_acf(self, fs, f1, f2, *, upper_open=False):
        size = self.size
        j1 = self._first_bin(f1, fs)
        j2 = self._first_bin(f2, fs, strict=not upper_open) - 1  # last bin ≤ f2 (< f2)
        if j2 < j1:  # no bin in the band
            return np.zeros(self.m_max + 1), 1.0
        top = j2
        n_small = next_fast_len(16 * (top + 1))
        if n_small % 2 or 2 * n_small > self.nfft:
            if j2 == size - 1:  # up to fs/2: the whole, or the whole minus the band below
                return (_UpperBand(self, j1) if j1 > 0 else _Whole(self.err)), 1.0
            if 16 * (j2 + 1) <= size:  # a low band (an odd n'): its own cosine sums
                return _LowBand(self, j1, j2), 1.0
            p = np.zeros(size)
            p[j1 : j2 + 1] = self.err.power_full()[j1 : j2 + 1]
            return np.fft.irfft(p, self.nfft)[: self.m_max + 1], 1.0
        p = np.zeros(n_small // 2 + 1)
        p[j1 : top + 1] = self.err.power_low(top + 1)[j1 : top + 1]
        step = self.nfft / n_small
        k_max = int(self.m_max / step) + 2
        return np.fft.irfft(p, n_small)[: k_max + 1] * (n_small / self.nfft), step

    def dof(self, fs, f1=None, f2=None, *, weights="estimator"):
        """(ν, M, closed) for the whole error or the band [f1, f2] Hz."""
        r, step = self._acf(fs, f1, f2)
        if isinstance(r, (_UpperBand, _LowBand, _Whole)):
            # prefixes that double: each extends the lags already summed (_LagSums)
            k = 4096
            while True:
                k = min(k, self.m_max)
                out = self._dof(r.prefix(k), 1.0, weights, complete=k >= self.m_max)
                if out is not None:
                    return out
                k *= 2
        return self._dof(r, step, weights, complete=True)

    def _dof(self, r, step, weights, *, complete):
        """ν from ``r`` (lags 0…, step `step`); None when `r` is a prefix that did not close."""
        if not r[0] > 0:
            return float("nan"), 0, False
        a0, wacf = self.weights[weights]
        lags = np.arange(1, r.size) * step
        if step == 1.0:
            g = wacf.head(r.size)[1:] * self.unbias.head(r.size)[1:]
        else:
            # both on the integer lags 0…m_max: interpolate at k·s by index (np.interp's
            # linear rule, clamped at the end, without its search over N/2 points)
            g = wacf.interp(lags) * self.unbias.interp(lags)
        tau = step * (1.0 + 2.0 * np.cumsum(g * (r[1:] / r[0]) ** 2))
        ok = np.flatnonzero(lags >= _DOF_WINDOW_C * _window_tau(tau, r, step, self.n))
        closed = ok.size > 0
        if not (closed or complete):
            return None
        i = int(ok[0]) if closed else tau.size - 1
        t = max(float(tau[i]), 1.0)  # τ ≥ ρ(0)² = 1
        return float(1.0 / (a0 * t)), round(float(lags[i])), closed

    def slow_share(self, periods):
        """Share of the error variance at frequencies below ``periods/T`` (raw periodogram)."""
        total = self.err.total_power()
        if not total > 0:
            return 0.0
        # bins j ≥ 1 with (j/nfft)·N < periods·(1 + 1e-9): the first that is not, by search
        lim = periods * (1.0 + 1e-9)
        j = max(1, int(lim / self.n * self.nfft) - 2)
        while j < self.size and (j / self.nfft) * self.n < lim:
            j += 1
        return float(np.sum(self.err.power_low(j)[1:j]) / total)

    def centring_loss(self, m):
        """``Var(ē)/R̂(0)``: the share of the variance the record's own centring removes.

        ``E[s²] = σ²·(1 − Σ_k (1 − |k|/N)·ρ(k)/N)``; the sum is estimated as
        ``Σ_{|k|≤m} w_k R̂(k)/N`` with a Parzen lag window to ``m`` (non-negative: the Parzen
        estimate of the spectrum at 0 Hz). ``R̂`` of the centred record runs low at long lags,
        so for a drift slower than the record this is a lower bound.
        """
        m = int(min(max(m, 2), self.m_max))
        r = self.err.r(m)
        if not r[0] > 0:
            return 0.0  # no variance (a constant error): nothing to lose
        w = lag_window("parzen", m)
        return max(float((r[0] + 2.0 * _dot(w[1:], r[1 : m + 1])) / (self.n * r[0])), 0.0)

    def segment_centring_loss(self, seg, m):
        """The share of the variance Welch's per-segment centring removes, ``ℓ = 1 − E[σ̂²]/σ²``.

        Each segment of ``L = seg`` samples is centred on its own mean ``ē_s`` and weighted by
        ``a_n = w_n²/Σw²`` (Hann), so ``E Σ a_n (ε_n − ē_s)² = R(0) − 2Σ_n a_n c_n + V`` with
        ``c_n = Cov(ε_n, ē_s) = (1/L)Σ_{j<L} R(n − j)`` and
        ``V = Var(ē_s) = (1/L)Σ_{|k|<L}(1 − |k|/L)R(k)``:

            ℓ = (2Σ_n a_n c_n − V)/R(0).

        ``R`` is ``R̂(k)·N/(N − k)`` tapered by a Parzen lag window to ``m`` (as
        :meth:`centring_loss`): a lower bound for a drift slower than ``m``. It holds the
        record's own centring (a segment's mean removes the record's again), so for Welch it
        replaces :meth:`centring_loss`.
        """
        seg = int(seg)
        m = int(min(max(m, 2), self.m_max, seg - 1))
        r = self.err.r(m)
        if not (r[0] > 0 and seg > 1):
            return 0.0
        k = np.arange(m + 1)
        rk = r * (self.n / (self.n - k)) * lag_window("parzen", m)
        full = np.zeros(seg)
        full[: m + 1] = rk
        cum = np.cumsum(full)  # C(j) = Σ_{k≤j} R(k)
        n_idx = np.arange(seg)
        c = (cum[n_idx] + cum[seg - 1 - n_idx] - full[0]) / seg
        a = _hann(seg) ** 2
        a /= a.sum()
        v = (full[0] + 2.0 * float(np.sum((1.0 - k[1:] / seg) * rk[1:]))) / seg
        return max(float((2.0 * _dot(a, c) - v) / full[0]), 0.0)

    def mean_window(self, c):
        """Sokal's automatic window on the mean's own correlation time: the first lag
        ``m ≥ c·τ₁(m)``, ``τ₁(m) = 1 + 2Σ_{k≤m} ρ̂(k)·N/(N − k)`` (N/2 when none).

        ``τ₁ = S(0)/R(0)`` is what ``Var(ē) ≈ τ₁·R(0)/N`` needs, where ν's window follows
        ``Σρ²``: a drift holding a share ``a`` of the variance enters ``Σρ²`` as ``a²`` and
        ``Σρ`` as ``a``, so ν's window closes on the rest of the error before the drift's
        correlation has decayed. A large ``c`` serves the Parzen window's bias at 0 Hz
        (about ``−12(τ/m)²`` for a correlation ``e^{−|k|/τ}``). The lags past the record's own
        grid (``_ErrorSpectrum.r``'s wrapped correction) are taken only when the exact ones
        do not close.
        """
        n = self.n
        for m in (min(self.err._exact, self.m_max), self.m_max):
            r = self.err.r(m)
            if not (r.size > 1 and r[0] > 0):
                return 2
            k = np.arange(1, r.size)
            tau1 = 1.0 + 2.0 * np.cumsum(r[1:] / r[0] * (n / (n - k)))
            ok = np.flatnonzero(k >= c * tau1)
            if ok.size:
                return int(k[ok[0]])
        return self.m_max

    def mean_variance(self, m):
        """``(Var(ē), ν)``: the long-run variance of the error over N, and its degrees of freedom.

        ``Var(ē) = Σ_k (1 − |k|/N)·R(k)/N ≈ Ŝ(0)/N`` with ``Ŝ(0) = Σ_{|k|≤m} w_k R̂(k)`` (Parzen
        lag window to ``m``, the spectral density at 0 Hz times fs, non-negative). The centred
        record's ``E R̂(k) ≈ (1 − |k|/N)·(R(k) − Var(ē))`` biases ``Ŝ(0)`` low by
        ``W·Var(ē)`` with ``W = Σ_{|k|≤m} w_k (1 − |k|/N)``: ``Ŝ(0)/(1 − W/N)`` removes it. ν of a
        lag-window estimate at 0 Hz is ``N/(m·∫w²)`` (half that of another frequency;
        ``∫w² = 0.539`` for Parzen; Priestley, Spectral Analysis and Time Series, 6.2.4).
        """
        m = int(min(max(m, 2), self.m_max))
        r = self.err.r(m) / self.n
        w = lag_window("parzen", m)
        s0 = float(r[0] + 2.0 * _dot(w[1:], r[1 : m + 1]))
        big_w = 1.0 + 2.0 * float(np.sum(w[1:] * (1.0 - np.arange(1, m + 1) / self.n)))
        s0 = max(s0, 0.0) / max(1.0 - big_w / self.n, 0.1)
        return s0 / self.n, self.n / (0.539 * m)


class _LagWeights:
    """A function of the integer lag k = 0…m (``A(k)/A(0)``, ``(N/(N − k))²``) evaluated at the
    lags a sum asks for only: Sokal's window usually closes within a few thousand lags of the
    N/2 the arrays would hold. ``fn`` maps an int64 array of lags to the values, elementwise,
    so every value is the one the whole array would hold at that index."""

    def __init__(self, fn, m: int):
        self.fn = fn
        self.m = m
        self._full: np.ndarray | None = None

    @property
    def size(self) -> int:
        return self.m + 1

    def head(self, k: int) -> np.ndarray:
        """The values at lags 0…k−1 (k ≤ m + 1)."""
        if self._full is not None:
            return self._full[:k]
        return self.fn(np.arange(min(int(k), self.m + 1), dtype=np.int64))

    def full(self) -> np.ndarray:
        """The values at lags 0…m."""
        if self._full is None:
            self._full = self.fn(np.arange(self.m + 1, dtype=np.int64))
        return self._full

    def interp(self, x) -> np.ndarray:
        """:func:`_interp_lags` of the whole array at ``x ≥ 0``, from the values at
        ``⌊x⌋`` and ``⌊x⌋ + 1`` only."""
        if self._full is not None:
            return _interp_lags(self._full, x)
        last = self.m
        i = np.minimum(x.astype(np.int64), last - 1)
        t = x - i
        v0 = self.fn(i)
        out = v0 + t * (self.fn(i + 1) - v0)
        out[x >= last] = self.fn(np.array([last], dtype=np.int64))[0]
        return out


#: The nugget-aware window (:func:`_window_tau`) scales the correlated part's τ by at most
#: ``N/(_NUGGET_NOISE·τ)``: the noise of ``ρ̂(k)²`` (about ``τ/N`` a lag) then adds at most
#: half the lags to Sokal's criterion, so the window still closes on a white error.
_NUGGET_NOISE = 4.0 * _DOF_WINDOW_C


def _window_tau(tau, r, step, n):
    """The τ Sokal's criterion ``M ≥ c·τ`` is applied to: that of the error's correlated part.

    An error that is white noise (a "nugget": a reference's or a device's reading noise) plus
    a correlated process of variance share ``a`` has ``ρ(k) = a·ρ_c(k)`` for ``k ≥ 1``, so
    ``τ − 1 = a²(τ_c − 1)``: the window ``M = c·τ`` closes long before the correlated part's
    own ``ρ_c²`` has decayed, and the tail it drops is most of ``τ`` (white 0.04° on a
    ζ = 0.05 resonance of 0.03°: ν 730 claimed against 146 true, a 64 % interval). The
    smooth part's variance is read off the first lags, ``R_c(0) ≈ max(|R̂(1)|, 2R̂(1) − R̂(2))``
    (the line through lags 1 and 2 extrapolated to 0), and the window is closed on
    ``1 + (R̂(0)/R_c(0))²·(τ − 1)`` — the correlated part's own τ, ``c`` times which its tail
    beyond ``M`` is about ``e^{−c}`` of it. ν itself is still ``1/(A(0)·τ(M))``. The factor is
    at least 1 (a window is only ever lengthened) and at most ``N/(_NUGGET_NOISE·τ)``.
    """
    if r.size < 3 or not r[0] > 0:
        return tau
    r0s = max(abs(float(r[1])), 2.0 * float(r[1]) - float(r[2]))
    r0s = min(r0s, float(r[0]))
    if not r0s > 0:
        return tau
    cap = n / (_NUGGET_NOISE * np.maximum(tau, step))
    factor = np.clip((float(r[0]) / r0s) ** 2, 1.0, np.maximum(cap, 1.0))
    return step + factor * (tau - step)


def _interp_lags(v, x):
    """``np.interp(x, arange(v.size), v)`` for ``x ≥ 0``: linear between integer lags."""
    last = v.size - 1
    i = np.minimum(x.astype(np.int64), last - 1)
    t = x - i
    out = v[i] + t * (v[i + 1] - v[i])
    out[x >= last] = v[last]
    return out


class _UpperBand:
    """``R̂`` of the band ``j ≥ j1`` (up to fs/2), lag by lag: the whole minus the band below.

    ``r_hi(k) = r(k) − r_lo(k)`` with ``r_lo(k) = (1/L)·Σ_{j<j1} c_j |E_j|² cos(2πjk/L)``
    (``c_0 = 1``, else 2: numpy's ``irfft``) summed by :func:`_cos_sums` at the lags asked
    for only — Sokal's window on a noise band closes within a few correlation times. When the
    band holds less than 10⁻⁶ of the variance the difference would lose the digits that give
    ``ρ``, and the band's own inverse FFT is taken instead.
    """

    def __init__(self, eng: _DofEngine, j1: int):
        self.eng = eng
        self.j1 = j1
        err = eng.err
        a = err.power_low(j1) * 2.0
        a[0] = err.power_low(1)[0]
        self.a = a / eng.nfft
        self.full = None
        lo0 = float(np.sum(self.a))
        r0 = float(err.r(0)[0])
        if not r0 - lo0 > 1e-6 * abs(r0):
            p = err.power_full().copy()
            p[:j1] = 0.0
            self.full = np.fft.irfft(p, eng.nfft)[: eng.m_max + 1]

        self.low = _LagSums(self.a, eng.nfft)

    def prefix(self, k):
        """``r_hi`` at lags 0…k."""
        if self.full is not None:
            return self.full[: k + 1]
        return self.eng.err.r(k) - self.low.prefix(k)


class _LowBand:
    """``R̂`` of the band of bins j1…j2 (well below fs/2), lag by lag by :func:`_cos_sums`:
    ``(1/L)·Σ_j c_j |E_j|² cos(2πjk/L)``, the band's masked inverse FFT at the lags asked for."""

    def __init__(self, eng: _DofEngine, j1: int, j2: int):
        self.eng = eng
        a = eng.err.power_low(j2 + 1) * 2.0
        a[0] *= 0.5
        a[:j1] = 0.0
        self.a = a / eng.nfft
        self.low = _LagSums(self.a, eng.nfft)

    def prefix(self, k):
        return self.low.prefix(k)


class _LagSums:
    """:func:`_cos_sums` of `a` at lags 0…k, the lags summed before kept: a longer prefix
    sums only the lags it adds."""

    def __init__(self, a, L: int):
        self.a = a
        self.L = L
        self.y = np.empty(0)

    def prefix(self, k):
        have = self.y.size
        if k + 1 > have:
            self.y = np.concatenate((self.y, _cos_sums(self.a, self.L, k, start=have)))
        return self.y[: k + 1]


class _Whole:
    """The whole error's ``R̂``, lag by lag on demand (see :meth:`_ErrorSpectrum.r`)."""

    def __init__(self, err: _ErrorSpectrum):
        self.err = err

    def prefix(self, k):
        return self.err.r(k)


def _cos_sums(a, L: int, k: int, *, start: int = 0) -> np.ndarray:
    """``y_l = Σ_{j=0}^{T} a_j cos(2πjl/L)`` for l = start…k, by Bluestein's chirp z-transform.

    ``jl = (j² + l² − (l − j)²)/2`` turns the sum into a convolution of ``a_j e^{iπj²/L}`` with
    the chirp ``e^{−iπm²/L}``, m = l − j (three FFTs of ``≥ 2T + k − start + 1`` points); the
    phases are reduced modulo 2L in integers first, so they keep their digits for any L.
    Rabiner, Schafer & Rader, IEEE Trans. Audio Electroacoust. 17 (1969) 86–92.
    """
    t = a.size - 1
    count = k - start + 1
    nf = next_fast_len(2 * t + count)
    two_l = 2 * L
    j = np.arange(t + 1, dtype=np.int64)
    u = np.zeros(nf, dtype=complex)
    u[: t + 1] = a * np.exp(1j * np.pi * ((j * j) % two_l) / L)
    mm = np.arange(start - t, k + 1, dtype=np.int64)
    v = np.zeros(nf, dtype=complex)
    v[: t + count] = np.exp(-1j * np.pi * ((mm * mm) % two_l) / L)
    y = np.fft.ifft(np.fft.fft(u) * np.fft.fft(v))[t : t + count]
    lag = np.arange(start, k + 1, dtype=np.int64)
    y *= np.exp(1j * np.pi * ((lag * lag) % two_l) / L)
    return y.real


def _weights_acf(a, m, q):
    """``A(k)/A(0)``, k = 0…m, of smooth weights ``a`` from every `q`-th sample (a
    :class:`_LagWeights`: evaluated at the lags asked for).

    ``A(k) = Σ_t a_t a_{t+k}``; Welch's Hann² weights vary over a segment, so with
    ``q ≤ nperseg/32`` the Riemann sums of the decimated weights give ``A`` to well under
    1 % and the FFT is `q` times shorter.
    """
    ad = a[::q]
    nfft = next_fast_len(ad.size + m // q + 2)
    fa = np.fft.rfft(ad, nfft)
    ac = np.fft.irfft(fa.real**2 + fa.imag**2, nfft)[: m // q + 2]
    # np.interp(k, arange(ac.size)·q, ac/ac[0]) at k = 0…m, by index (no search over N/2),
    # at the lags asked for
    acn = ac / ac[0]
    return _LagWeights(lambda k: _interp_lags(acn, k / q), m)


@functools.lru_cache(maxsize=8)
def _hann(seg: int) -> np.ndarray:
    """``scipy.signal.get_window("hann", seg)`` (periodic), computed once per length: the
    segments, their weights and Welch's ν all use it. Read-only."""
    import scipy.signal

    win = scipy.signal.get_window("hann", seg)
    win.flags.writeable = False
    return win


def _estimator_weights(n, seg):
    """Weights ``a_t`` (Σ = 1) Welch's area puts on ``ε_t²``: Hann² of each segment, summed."""
    win = _hann(seg) ** 2
    step = seg - seg // 2
    nb = 1 + (n - seg) // step
    a = np.zeros(n)
    for s in range(nb):
        a[s * step : s * step + seg] += win
    return a / a.sum()


def _sigma_ci(sigma, dof):
    if not (math.isfinite(dof) and dof > 0 and sigma > 0):
        return (float("nan"), float("nan"))
    # χ²_ν quantiles. ``analysis._numeric.chi2_ppf`` (no scipy import for the command line)
    # sums ~9√ν series terms per Newton step, a millisecond at the ν ~ 10⁵ of a white band on
    # a long record; when scipy.special is loaded anyway (analysis.spectral's scipy.stats),
    # its cephes inverse is used instead. The two agree to ~1e-15 relative.
    special = sys.modules.get("scipy.special")
    if special is not None:
        lo = sigma * math.sqrt(dof / float(special.chdtri(dof, 0.025)))
        hi = sigma * math.sqrt(dof / float(special.chdtri(dof, 0.975)))
    else:
        lo = sigma * math.sqrt(dof / chi2_ppf(0.975, dof))
        hi = sigma * math.sqrt(dof / chi2_ppf(0.025, dof))
    return (float(lo), float(hi))


def _welch_dof(win, noverlap, n):
    """Welch dof, Percival & Walden (1993) eq. (292b).

    ``ν = 2N_B / (1 + 2 Σ_{m=1}^{N_B−1} (1 − m/N_B)·|Σ_t h_t h_{t+m·s}|²)`` with ``Σ h² = 1``,
    N_B segments and step s.
    """
    seg = win.size
    step = seg - noverlap
    nb = 1 + (n - seg) // step
    h = win / math.sqrt(np.sum(win**2))
    acc = 0.0
    for mm in range(1, nb):
        lag = mm * step
        if lag >= seg:
            break
        acc += (1.0 - mm / nb) * _dot(h[: seg - lag], h[lag:]) ** 2
    return 2.0 * nb / (1.0 + 2.0 * acc)


def _dot(a, b) -> float:
    """``Σ a_i b_i`` of two 1-D arrays, by ``einsum`` rather than BLAS: BLAS's dot of a long
    vector wakes its thread pool, whose threads then spin some 30 ms of CPU after it returns
    (more than the product itself on a million samples); the sum is the same to rounding."""
    return float(np.einsum("i,i->", a, b))


def _num(v):
    v = float(v)
    return v if math.isfinite(v) else None


def _jsonable(a):
    a = np.asarray(a, dtype=float)
    if np.all(np.isfinite(a)):
        return a.tolist()
    return [float(v) if math.isfinite(v) else None for v in a.tolist()]
