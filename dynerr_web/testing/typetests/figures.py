"""The figure of a type-test result, as plain lists for static/js/typetests.js.

``{"x": axis key, "y": axis key, "traces": [{"name", "x", "y", "mode", "error_y"?,
"dash"?}], "bands": [{"name", "x0", "x1", "y0", "y1"}]}``; names and axis keys are words of
:data:`LABEL_KEYS` that the page translates. Each trace keeps at most :data:`MAX_POINTS`
points (every k-th sample).

* follow-up: |ε − b| against |dx/dt| (both turn directions), each plateau's follow-up
  error max|ε − b| with its U, and the limit of each rate band;
* settling: the heading against time (h), the three readings and the 0.7° band they lie in,
  the ten settle-point readings;
* static: δ_i on each heading with U, the fitted A–E curve, ±limit;
* course change, swirl, dynamic, speed correction: ε against time; card settling: each
  record's distance from its rest; friction: each record from its first reading with
  ±limit; output: the interval between sentences against time.
"""

from __future__ import annotations

import math

import numpy as np

from analysis.angles import wrap_deg

__all__ = ["LABEL_KEYS", "MAX_POINTS", "figure"]

MAX_POINTS = 1500
LABEL_KEYS = (
    "turn_rate",
    "error",
    "error_magnitude",
    "time_s",
    "time_h",
    "heading",
    "deviation",
    "measured",
    "plateau",
    "limit",
    "band",
    "readings",
    "settle_readings",
    "fit",
    "interval",
    "from_rest",
    "from_original",
)


def _thin(*arrays):
    n = len(arrays[0])
    k = max(1, math.ceil(n / MAX_POINTS))
    return [np.asarray(a, dtype=float)[::k].round(6).tolist() for a in arrays]


def _trace(name, x, y, mode="lines", **extra) -> dict:
    return {"name": name, "x": list(x), "y": list(y), "mode": mode, **extra}


def _limit_lines(x0: float, x1: float, limit) -> list[dict]:
    if limit is None:
        return []
    return [
        _trace("limit", [x0, x1], [s * limit, s * limit], dash=True, legend=s > 0)
        for s in (1.0, -1.0)
    ]


def _first_limit(parts: list[dict]):
    for p in parts:
        for c in p.get("checks") or [p.get("check") or {}]:
            if c.get("limit") is not None and c.get("unit") == "deg":
                return c["limit"]
    return None


def figure(rec, parts: list[dict], params: dict) -> dict:
    """The figure of `rec` (a :class:`.compute.Records`) and its results' dicts."""
    kind = rec.kind
    if kind == "follow_up":
        return _follow_up(rec, parts)
    if kind == "settling":
        return _settling(rec, parts[0])
    if kind == "static":
        return _static(parts[0])
    if kind == "card_settling":
        p = parts[0]
        traces = []
        for i, ((t, h, _fs), rest) in enumerate(
            zip(rec.singles, p.get("rest_deg") or [], strict=False)
        ):
            d = wrap_deg(np.asarray(h) - (rest or 0.0))
            tt, dd = _thin(t, d)
            traces.append(_trace("from_rest", tt, dd, side=i + 1))
        band = p.get("band_deg") or 1.0
        t_end = float(max(s[0][-1] for s in rec.singles))
        return {
            "x": "time_s",
            "y": "from_rest",
            "traces": traces,
            "bands": [{"name": "band", "x0": 0.0, "x1": t_end, "y0": -band, "y1": band}],
        }
    if kind == "friction":
        traces = []
        for i, (t, h, _fs) in enumerate(rec.singles):
            tt, dd = _thin(t, wrap_deg(np.asarray(h) - h[0]))
            traces.append(_trace("from_original", tt, dd, side=i + 1))
        t_end = float(max(s[0][-1] for s in rec.singles))
        return {
            "x": "time_s",
            "y": "from_original",
            "traces": traces + _limit_lines(0.0, t_end, _first_limit(parts)),
            "bands": [],
        }
    if kind == "output":
        t = np.asarray(rec.output.t_s, dtype=float)
        tt, dt = _thin(t[1:], np.diff(t))
        return {"x": "time_s", "y": "interval", "traces": [_trace("interval", tt, dt)], "bands": []}
    # course change, swirl, dynamic: ε against time
    e = wrap_deg(np.asarray(rec.y) - np.asarray(rec.x))
    tt, ee = _thin(rec.t, e)
    traces = [_trace("error", tt, ee)]
    if kind != "dynamic":
        traces += _limit_lines(tt[0], tt[-1], _first_limit(parts))
    return {"x": "time_s", "y": "error", "traces": traces, "bands": []}


def _follow_up(rec, parts: list[dict]) -> dict:
    """|ε − b| against |turn rate| (the quantity the limits bound, both turn directions
    together), the follow-up error of each plateau with its U, and each rate band's limit."""
    x = np.asarray(rec.x, dtype=float)
    rate = np.gradient(x) * float(rec.fs)
    offset = float(parts[0].get("offset_deg") or 0.0) if parts else 0.0
    e = wrap_deg(np.asarray(rec.y) - x) - offset
    rr, ee = _thin(np.abs(rate), np.abs(e))
    traces = [_trace("measured", rr, ee, mode="markers")]
    px = [p.get("plateau_rate_dps") for p in parts]
    py = [p.get("follow_up_error_deg") for p in parts]
    traces.append(
        _trace(
            "plateau",
            px,
            py,
            mode="markers",
            error_y=[p.get("U_deg") for p in parts],
            big=True,
        )
    )
    bands = []
    for p in parts:
        c = p.get("check") or {}
        lim = c.get("limit")
        if lim is None:
            continue
        r = abs(float(p.get("rate_dps") or 0.0))
        lo = 0.0 if r <= 10.0 else 10.0
        hi = 10.0 if r <= 10.0 else max(20.0, r)
        bands.append({"name": "limit", "x0": lo, "x1": hi, "y0": 0.0, "y1": lim})
    return {"x": "turn_rate", "y": "error_magnitude", "traces": traces, "bands": bands}


def _settling(rec, p: dict) -> dict:
    t, h, _fs = rec.singles[0]
    th, hh = _thin(np.asarray(t) / 3600.0, h)
    traces = [_trace("heading", th, hh)]
    bands = []
    at = list(p.get("readings_at_s") or [])
    if at:
        r = np.interp(at, t, h)
        traces.append(_trace("readings", [a / 3600 for a in at], r.tolist(), mode="markers"))
        lo = float(np.min(r))
        width = 0.7
        for c in p.get("checks") or []:
            if c.get("name") == "settle_band" and c.get("limit") is not None:
                width = float(c["limit"])
        mid = lo + (float(np.max(r)) - lo) / 2.0
        bands.append(
            {
                "name": "band",
                "x0": at[0] / 3600,
                "x1": float(t[-1]) / 3600,
                "y0": mid - width / 2,
                "y1": mid + width / 2,
            }
        )
        settle = list(p.get("settle_readings_deg") or [])
        if settle:
            st = [(at[-1] + 1200.0 * i) / 3600 for i in range(len(settle))]
            traces.append(_trace("settle_readings", st, settle, mode="markers"))
    return {"x": "time_h", "y": "heading", "traces": traces, "bands": bands}


def _static(p: dict) -> dict:
    psi = list(p.get("headings_deg") or [])
    d = list(p.get("errors_deg") or [])
    u = [2.0 * (v or 0.0) for v in p.get("u_deg") or []]
    traces = [_trace("measured", psi, d, mode="markers", error_y=u, big=True)]
    fit = p.get("fit") or {}
    coef = fit.get("coefficients_deg") or {}
    if coef:
        g = np.arange(0.0, 360.5, 2.0)
        r = np.radians(g)
        curve = (
            coef.get("A", 0.0)
            + coef.get("B", 0.0) * np.sin(r)
            + coef.get("C", 0.0) * np.cos(r)
            + coef.get("D", 0.0) * np.sin(2 * r)
            + coef.get("E", 0.0) * np.cos(2 * r)
        )
        traces.append(_trace("fit", g.tolist(), curve.round(6).tolist()))
    traces += _limit_lines(0.0, 360.0, _first_limit([p]))
    return {"x": "heading", "y": "deviation", "traces": traces, "bands": []}
