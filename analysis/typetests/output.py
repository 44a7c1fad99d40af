"""Output checks from a device's NMEA log: step, rate, jitter, transmission error, alerts.

MSC.116(73) 3.5 defines the *transmission and resolution error* (a step output with 1/6°
resolution is its example); its limit is < ±0.2°. High-speed craft need ≥ 10 readings per
second on a digital interface (IMO A.821(19), as quoted). ISO/DIS 22090-1:2025 (a draft)
asks for a ``Power fail`` alert (5.8.2, test 6.13.2) and a ``System fault`` alert (5.8.3,
6.13.3), defined in its Annex A; the alert sentences looked for here are ALR, ALF, ALC,
ARC and TXT carrying those words.

The heading samples come from the project's NMEA reader (:func:`analysis.readers.read_log`);
the field text (its decimals) and the alert sentences from the same lines
(:func:`analysis.nmea.split_sentence`, :func:`analysis.nmea.parse_logger_prefix`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from analysis.nmea import parse_logger_prefix, split_sentence
from analysis.typetests import presets
from analysis.typetests._common import (
    NOT_TESTED,
    Check,
    ResultMixin,
    TypeTestError,
    check_series,
    heading_error,
    judge,
)

__all__ = ["ALERT_KINDS", "Alert", "OutputLog", "OutputResult", "output_check", "read_output_log"]

#: Sentence kinds that carry alerts (IEC 61162-1: ALR legacy, ALF/ALC/ARC bridge alert
#: management, TXT text).
ALERT_KINDS = ("ALR", "ALF", "ALC", "ARC", "TXT")
#: The alerts a power cut must raise, by the words they carry (ISO/DIS 22090-1:2025 Annex A).
REQUIRED_ALERTS = {"power_fail_alert": "power fail", "system_fault_alert": "system fault"}
_HEADING_KINDS = ("HDT", "HDG", "HDM", "THS")


@dataclass(frozen=True)
class Alert:
    """An alert sentence: time (s, on the heading's time base), kind, text, file line."""

    t_s: float
    kind: str
    text: str
    line: int


@dataclass(frozen=True, eq=False)
class OutputLog:
    """A device's heading output: sample times and values, the field decimals, its alerts.

    Attributes
    ----------
    t_s : ndarray
        Sentence times, s.
    heading_deg : ndarray
    decimals : int or None
        Most decimals written in the heading field (None: not read from text).
    alerts : tuple of Alert
    source : str
    """

    t_s: np.ndarray
    heading_deg: np.ndarray
    decimals: int | None = None
    alerts: tuple[Alert, ...] = ()
    source: str = ""


def read_output_log(path, *, sentence: str | None = None) -> OutputLog:
    """Read a device's NMEA output log for :func:`output_check`.

    Parameters
    ----------
    path : path-like
        NMEA 0183 log (with or without logger timestamps; see
        :func:`analysis.readers.read_log`).
    sentence : str, optional
        Heading sentence kind to use (``"HDT"``…); default the reader's best.

    Returns
    -------
    OutputLog

    Raises
    ------
    LogFormatError
        As :func:`analysis.readers.read_log`.
    """
    from analysis.readers import read_log

    rec = read_log(path, fmt="nmea", quantity="heading", sentence=sentence)
    ch = rec.channels["heading"]
    text = Path(path).read_text(encoding="utf-8", errors="replace").splitlines()
    lines = ch.lines if ch.lines is not None else np.arange(1, len(ch) + 1)
    decimals = None
    for ln in lines[: min(len(lines), 2000)]:
        _, rest, _ = parse_logger_prefix(text[int(ln) - 1].strip())
        try:
            s = split_sentence(rest)
        except ValueError:
            continue
        if s.kind in _HEADING_KINDS and s.fields:
            f = s.fields[0]
            nd = len(f.split(".", 1)[1]) if "." in f else 0
            decimals = nd if decimals is None else max(decimals, nd)
    alerts = []
    for i, raw in enumerate(text, start=1):
        try:
            stamp, rest, _ = parse_logger_prefix(raw.strip())
            s = split_sentence(rest)
        except ValueError:
            continue
        if s.kind not in ALERT_KINDS:
            continue
        if stamp is not None and ch.t0 is not None:
            t = (stamp - ch.t0).total_seconds()
        else:  # the time of the last heading sentence before it
            k = int(np.searchsorted(lines, i)) - 1
            t = float(ch.t[max(k, 0)])
        alerts.append(Alert(float(t), s.kind, ",".join(s.fields), i))
    return OutputLog(ch.t, ch.values, decimals, tuple(alerts), ch.source)


@dataclass(frozen=True)
class OutputResult(ResultMixin):
    """Quality of a heading output.

    Attributes
    ----------
    n : int
    rate_hz : float
        ``1/median(Δt)``, Hz.
    mean_rate_hz : float
        ``(n − 1)/(t_n − t_1)``, Hz.
    readings_per_second : float
        Median number of sentences in each whole second of the log (what the HSC
        requirement counts; a whole number unless the rate is not).
    interval_std_s : float
        Standard deviation of Δt, s.
    jitter_s : float
        ``interval_std_s/√2``: the standard deviation of each sentence's time about a
        regular clock when the sentences jitter independently, s.
    max_interval_s : float
        Longest Δt, s.
    step_deg : float or None
        Quantisation step of the values: the typical smallest difference between distinct
        values, deg (None when fewer than two distinct values).
    decimals : int or None
        Decimals written in the field.
    transmission_error_deg : float
        Against `reference`: ``max |y − r|``; without it the resolution error bound
        ``step/2`` (``transmission_basis`` says which), deg.
    transmission_basis : str
        ``"reference"`` or ``"step"``.
    alerts : tuple of Alert
        The alert sentences found.
    checks : tuple of Check
        ``transmission_error``, ``sentence_rate`` (when the preset has one),
        ``power_fail_alert`` and ``system_fault_alert`` (value: latency after the power cut,
        s; not tested without a power cut).
    verdict : str
    preset : str
    """

    n: int
    rate_hz: float
    mean_rate_hz: float
    readings_per_second: float
    interval_std_s: float
    jitter_s: float
    max_interval_s: float
    step_deg: float | None
    decimals: int | None
    transmission_error_deg: float
    transmission_basis: str
    alerts: tuple[Alert, ...]
    checks: tuple[Check, ...]
    verdict: str
    preset: str


def _step(values: np.ndarray) -> float | None:
    u = np.unique(np.round(np.mod(values, 360.0), 9))
    if u.size < 2:
        return None
    d = np.diff(u)
    d = d[d > 1e-9]
    small = d[d <= 1.5 * d.min()]
    return float(np.median(small))


def output_check(
    log: OutputLog,
    *,
    reference=None,
    power_cut_s: float | None = None,
    alert_window_s: float = 30.0,
    preset: str | None = None,
    rule: str = "simple",
    U_reference_deg: float | None = None,
) -> OutputResult:
    """Check a heading output: quantisation step, sentence rate and jitter, transmission
    error, and the alerts a power cut must raise.

    Parameters
    ----------
    log : OutputLog
        From :func:`read_output_log`, or built from arrays.
    reference : array_like, optional
        What the device should have sent at each sentence time (its internal heading, or
        the turntable's at rest), deg.
    power_cut_s : float, optional
        When the bench cut the main power, s on the log's time base.
    alert_window_s : float
        An alert counts when it comes within this long after the cut, s (a choice of this
        module: the draft's Annex A states no time here).
    preset : {"msc116", "a821-hsc"}, optional
    rule : {"simple", "guarded", "non_binary"}
    U_reference_deg : float, optional
        Expanded uncertainty of the transmission error (the reference's), deg.

    Returns
    -------
    OutputResult

    Raises
    ------
    TypeTestError
        ``record_too_short`` (< 3 sentences), ``not_same_length``, ``not_finite``,
        ``not_increasing`` (times).
    """
    t, h = check_series(log.t_s, log.heading_deg, names=("time", "heading"))
    dt = np.diff(t)
    if np.any(dt <= 0):
        raise TypeTestError(
            "sentence times must increase", code="not_increasing", params={"n": int(t.size)}
        )
    med = float(np.median(dt))
    step = _step(h)
    if reference is not None:
        (r,) = check_series(reference, names=("reference",))
        if r.size != h.size:
            raise TypeTestError(
                f"reference has {r.size} values, the output {h.size}",
                code="not_same_length",
                params={"n": int(h.size), "n_other": int(r.size)},
            )
        te, basis = float(np.max(np.abs(heading_error(r, h)))), "reference"
    else:
        q = step if step is not None else (10.0**-log.decimals if log.decimals else 0.0)
        te, basis = q / 2.0, "step"
    sec = np.floor(t - t[0]).astype(np.int64)
    whole = sec < int(np.floor(t[-1] - t[0]))  # the last, partial second left out
    rps = float(np.median(np.bincount(sec[whole]))) if whole.any() else float(t.size)
    lims = presets.limits("output", preset)
    checks = []
    lt = lims["transmission_error"]
    checks.append(
        judge(
            "transmission_error",
            te,
            lt.value_at(),
            U=U_reference_deg,
            rule=rule,
            source=lt.source(),
        )
    )
    if "sentence_rate" in lims:
        lr = lims["sentence_rate"]
        checks.append(
            judge("sentence_rate", rps, lr.value_at(), unit="Hz", sense="min", source=lr.source())
        )
    for name, words in REQUIRED_ALERTS.items():
        src = lims[name].source() if name in lims else ""
        if power_cut_s is None:
            checks.append(
                Check(name, math.nan, "s", None, "max", None, rule, None, None, NOT_TESTED, src)
            )
            continue
        found = [
            a.t_s - power_cut_s
            for a in log.alerts
            if words in a.text.lower() and 0 <= a.t_s - power_cut_s <= alert_window_s
        ]
        late = min(found) if found else math.nan
        checks.append(
            Check(
                name,
                late,
                "s",
                alert_window_s,
                "max",
                None,
                rule,
                alert_window_s,
                None,
                "pass" if found else "fail",
                src,
            )
        )
    return OutputResult(
        n=int(t.size),
        rate_hz=1.0 / med,
        mean_rate_hz=float((t.size - 1) / (t[-1] - t[0])),
        readings_per_second=rps,
        interval_std_s=float(np.std(dt, ddof=1)),
        jitter_s=float(np.std(dt, ddof=1) / math.sqrt(2.0)),
        max_interval_s=float(dt.max()),
        step_deg=step,
        decimals=log.decimals,
        transmission_error_deg=te,
        transmission_basis=basis,
        alerts=tuple(log.alerts),
        **presets.outcome("output", preset, checks),
    )
