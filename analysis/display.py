"""Thinning of curves for display: min/max decimation of a time series, log-binned PSDs.

The web layer thins the curves it plots with these; :mod:`analysis` itself keeps the full
arrays. Both keep what the eye and the method need: the peaks of a series, the area of a PSD.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from analysis._engine import _cumtrapz, band_variance
from analysis.errors import AnalysisError

__all__ = ["decimate_minmax", "log_bin"]


def decimate_minmax(t: ArrayLike, v: ArrayLike, n_buckets: int) -> tuple[np.ndarray, np.ndarray]:
    """Thin a time series for display, keeping its peaks.

    Parameters
    ----------
    t, v : array_like
        Time (any unit) and values, same length.
    n_buckets : int
        Number of equal-count buckets.

    Returns
    -------
    t_out, v_out : ndarray
        For each bucket its minimum and its maximum sample, in time order (``2·n_buckets``
        points at most); the input unchanged (copied) when it is already that short. The
        global extremes are always kept.
    """
    t = np.asarray(t)
    v = np.asarray(v)
    if t.shape != v.shape or t.ndim != 1:
        raise AnalysisError(f"t and v must be 1-D of one length, got {t.shape} and {v.shape}")
    if n_buckets < 1:
        raise AnalysisError(f"n_buckets must be at least 1, got {n_buckets}")
    n = v.size
    if n <= 2 * n_buckets:
        return t.copy(), v.copy()
    k = -(-n // n_buckets)
    nb = -(-n // k)
    padded = np.concatenate((v, np.full(nb * k - n, v[-1])))
    blocks = padded.reshape(nb, k)
    base = np.arange(nb) * k
    i_min = np.minimum(base + np.argmin(blocks, axis=1), n - 1)
    i_max = np.minimum(base + np.argmax(blocks, axis=1), n - 1)
    idx = np.unique(np.concatenate((i_min, i_max)))
    return t[idx], v[idx]


def log_bin(
    f: ArrayLike, G: ArrayLike, n_per_decade: int = 20, *, return_edges: bool = False
) -> tuple:
    """Average a PSD in logarithmic frequency bins, keeping its area.

    Parameters
    ----------
    f : array_like
        Increasing frequencies, Hz (``f[0]`` may be 0).
    G : array_like
        PSD, unit²/Hz.
    n_per_decade : int
        Bins per decade of frequency.
    return_edges : bool
        Also return the bin edges (Hz), ``len(fc) + 1`` values.

    Returns
    -------
    fc : ndarray
        Bin centres, Hz: the geometric mean of the edges (half the upper edge for the first bin
        when it starts at 0 Hz).
    Gb : ndarray
        Mean PSD over each bin, ``(C(f_b) − C(f_a))/(f_b − f_a)`` with ``C`` the running
        trapezoid area; unit²/Hz.
    edges : ndarray
        Only with `return_edges`.

    Notes
    -----
    Bin edges are grid frequencies (where the grid is coarser than a log bin, a bin is one grid
    cell), the first bin starts at ``f[0]``, so ``Σ Gb·(f_b − f_a)`` equals the trapezoid area
    of ``G`` over ``[f[0], f[-1]]`` exactly.
    """
    f = np.asarray(f, dtype=float)
    G = np.asarray(G, dtype=float)
    if f.shape != G.shape or f.ndim != 1 or f.size < 2:
        raise AnalysisError("f and G must be 1-D of one length (at least 2 points)")
    if n_per_decade < 1:
        raise AnalysisError(f"n_per_decade must be at least 1, got {n_per_decade}")
    positive = f[f > 0]
    if positive.size < 2:
        fc = np.array([f.mean()])
        Gb = np.array([band_variance(f, G, f[0], f[-1]) / np.ptp(f)])
        return (fc, Gb, f[[0, -1]]) if return_edges else (fc, Gb)
    lo, hi = positive[0], positive[-1]
    n_edges = max(2, math.ceil(math.log10(hi / lo) * n_per_decade) + 1)
    targets = np.geomspace(lo, hi, n_edges)
    idx = np.unique(np.concatenate(([0], np.searchsorted(f, targets), [f.size - 1])))
    idx = idx[idx < f.size]
    c = _cumtrapz(G, f)
    a, b = idx[:-1], idx[1:]
    Gb = (c[b] - c[a]) / (f[b] - f[a])
    fc = np.where(f[a] > 0, np.sqrt(np.abs(f[a] * f[b])), 0.5 * f[b])
    return (fc, Gb, f[idx]) if return_edges else (fc, Gb)
