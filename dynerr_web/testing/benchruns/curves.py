"""Display-sized curves of a result, for the plotly charts of the result page.

The analysis keeps full arrays (a 15-minute 1 kHz run has 900 000 samples and a PSD of tens of
thousands of points); the browser gets a few thousand points per chart: the PSD averaged in
logarithmic bins (area kept), the time series min/max-decimated (peaks kept), the correlation
function and the frequency response thinned.

The JSON keys are the contract with the result page (``templates/benchruns/…``):
``psd``, ``motion_band``, ``bands``, ``series``, ``corr``, ``response``, ``motion``.
"""

from __future__ import annotations

import math

import numpy as np

from analysis.display import decimate_minmax, log_bin
from analysis.prepare import wrap_deg

__all__ = ["MAX_CORR_POINTS", "MAX_SERIES_POINTS", "build_curves", "motion_curve", "series_curve"]

MAX_SERIES_POINTS = 4000
MAX_CORR_POINTS = 2000
_PSD_BINS_PER_DECADE = 40
_SIG = 6  # significant digits sent to the browser; the stored analysis keeps full precision


def _r(values, sig: int = _SIG) -> list:
    """Round to `sig` significant digits as plain floats (None for NaN/inf)."""
    a = np.asarray(values, dtype=float).ravel()
    out: list[float | None] = []
    for v in a.tolist():
        if not math.isfinite(v):
            out.append(None)
        elif v == 0.0:
            out.append(0.0)
        else:
            out.append(float(f"{v:.{sig}g}"))
    return out


def _thin_index(n: int, n_max: int) -> np.ndarray:
    if n <= n_max:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, n_max).round().astype(int))


def series_curve(t, x, y, e, *, n_max: int = MAX_SERIES_POINTS) -> dict:
    """Reference, device and error on one decimated time axis, peaks of x and ε kept.

    The sample indices are the union of each bucket's minimum and maximum of the error and of
    the reference (:func:`analysis.spectral.decimate_minmax` on each), so the chart shows the
    true extremes of both; at most `n_max` points.
    """
    t = np.asarray(t, dtype=float)
    n = t.size
    if n <= n_max:
        idx = np.arange(n)
    else:
        # Four extremes per bucket at most (min/max of ε and of x).
        buckets = max(1, n_max // 4)
        ii = np.arange(n, dtype=float)
        ie, _ = decimate_minmax(ii, np.asarray(e, dtype=float), buckets)
        ix, _ = decimate_minmax(ii, np.asarray(x, dtype=float), buckets)
        idx = np.unique(np.concatenate((ie, ix)).astype(int))
    return {
        "t": _r(t[idx], 7),
        "x": _r(np.asarray(x)[idx]),
        "y": _r(np.asarray(y)[idx]),
        "e": _r(np.asarray(e)[idx]),
    }


def _psd_curve(ev) -> dict:
    fb, gb = log_bin(ev.f, ev.psd, n_per_decade=_PSD_BINS_PER_DECADE)
    # Cumulative variance at the bin centres, read off the full-resolution running area.
    cum = np.interp(fb, ev.f, ev.cumulative)
    return {"f": _r(fb), "G": _r(gb), "cumulative": _r(cum)}


def _corr_curve(ev) -> dict:
    lags = np.asarray(ev.lags, dtype=float)
    idx = _thin_index(lags.size, MAX_CORR_POINTS)
    return {"lag_s": _r(lags[idx]), "r_e": _r(np.asarray(ev.r_e)[idx])}


def _response_curve(resp) -> dict | None:
    if resp is None:
        return None
    f = np.asarray(resp.f, dtype=float)
    keep = f > 0
    f = f[keep]
    gain = np.asarray(resp.gain, dtype=float)[keep]
    phase = np.asarray(resp.phase_deg, dtype=float)[keep]
    coh = np.asarray(resp.coherence, dtype=float)[keep]
    if f.size == 0:
        return None
    # Log-spaced picks: the chart is log in f, so equal spacing wastes points at the top.
    n_max = 400
    if f.size > n_max:
        targets = np.geomspace(f[0], f[-1], n_max)
        idx = np.unique(np.clip(np.searchsorted(f, targets), 0, f.size - 1))
    else:
        idx = np.arange(f.size)
    return {
        "f": _r(f[idx]),
        "gain": _r(gain[idx]),
        "phase_deg": _r(phase[idx]),
        "coherence": _r(coh[idx]),
    }


def _bands(ev) -> list[dict]:
    out = []
    for name, share in ev.bands.items():
        out.append(
            {
                "name": name,
                "f1": float(share.f1),
                "f2": float(share.f2),
                "sigma_deg": float(share.sigma),
                "fraction": float(share.fraction),
            }
        )
    return out


def build_curves(*, ev, t, x, y, motion: dict | None = None) -> dict:
    """All curves of a result page, JSON-safe and display-sized.

    Parameters
    ----------
    ev : analysis.spectral.Evaluation
        The evaluation of the run.
    t, x, y : array_like
        The aligned pair (s, deg, deg) the evaluation was made from.
    motion : dict, optional
        :func:`motion_curve` of the bench-motion check.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    e = y - x
    if ev.heading:
        e = wrap_deg(e)
    return {
        "psd": _psd_curve(ev),
        "motion_band": [float(ev.motion_band[0]), float(ev.motion_band[1])],
        "bands": _bands(ev),
        "series": series_curve(t, x, y, e),
        "corr": _corr_curve(ev),
        "response": _response_curve(ev.response),
        "motion": motion,
    }


def motion_curve(check) -> dict:
    """The achieved bench-motion PSD against its target, log-binned, with the check's bands.

    Parameters
    ----------
    check : analysis.program.MotionCheck
    """
    f = np.asarray(check.f, dtype=float)
    lo = min(b[0] for b in check.bands) if check.bands else float(f[1])
    hi = max(b[1] for b in check.bands) if check.bands else float(f[-1])
    # A decade either side of the checked band is enough to see leakage and spurious motion.
    sel = (f >= lo / 10) & (f <= min(hi * 10, f[-1]))
    sel &= f > 0
    fs_, achieved, target = f[sel], np.asarray(check.psd)[sel], np.asarray(check.target_psd)[sel]
    if fs_.size >= 2:
        fb, ab = log_bin(fs_, achieved, n_per_decade=_PSD_BINS_PER_DECADE)
        _, tb = log_bin(fs_, target, n_per_decade=_PSD_BINS_PER_DECADE)
    else:
        fb, ab, tb = fs_, achieved, target
    return {
        "f": _r(fb),
        "achieved": _r(ab),
        "target": _r(tb),
        "alarm_db": float(check.alarm_db),
        "abort_db": float(check.abort_db),
        "bands": [
            {
                "f_lo": float(b[0]),
                "f_hi": float(b[1]),
                "level_db": None if not math.isfinite(b[4]) else float(b[4]),
                "status": b[5],
            }
            for b in check.bands
        ],
        "status": check.status,
        "valid": bool(check.valid),
        "message": check.message,
    }
