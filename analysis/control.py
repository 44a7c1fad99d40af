"""Run rules for a Shewhart individuals chart: Western Electric rules 1–4, Nelson rules 1–8.

A control chart of individuals ``x[0], x[1], …`` in test order has a centre line ``c`` and a
process standard deviation ``σ`` estimated from the average moving range of two,
``σ̂ = MR̄ / d2`` with ``d2 = 1.128`` [3]_. The zones are ``c ± 1σ`` (C), ``± 2σ`` (B, the
*warning limits*) and ``± 3σ`` (A, the control limits). A run rule fires on a pattern of
consecutive points that a stable process shows rarely:

======  ========  ==========================================================================
WE      Nelson    pattern
======  ========  ==========================================================================
1       1         one point beyond 3σ
2       5         2 of 3 consecutive points beyond 2σ on the same side
3       6         4 of 5 consecutive points beyond 1σ on the same side
4       —         8 consecutive points on one side of the centre line
—       2         9 consecutive points on one side of the centre line
—       3         6 consecutive points steadily increasing or decreasing
—       4         14 consecutive points alternating up and down
—       7         15 consecutive points within 1σ (either side)
—       8         8 consecutive points beyond 1σ, on both sides (none within 1σ)
======  ========  ==========================================================================

"Beyond" is strict (a point exactly on a limit is not beyond); a point exactly on the centre
line is on neither side and breaks a run; equal neighbours break a trend or an alternation.
Windows of the same rule that fire and overlap (or touch) are one signal, so a long run is
reported once, from its first to its last point.

References
----------
.. [1] Western Electric Co., *Statistical Quality Control Handbook*, 1956, §1.B.3 (tests for
   unnatural patterns, zones A/B/C).
.. [2] L. S. Nelson, "The Shewhart control chart — tests for special causes", *Journal of
   Quality Technology* 16(4), 237–239, 1984.
.. [3] D. C. Montgomery, *Introduction to Statistical Quality Control*, 7th ed., §6.4 and
   Appendix Table VI (d2 = 1.128 for subgroups of two).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from analysis.errors import AnalysisError

__all__ = [
    "D2",
    "RULE_SETS",
    "RULE_TEXT",
    "ControlRules",
    "RuleSignal",
    "run_rules",
    "sigma_from_moving_range",
]

#: d2 for moving ranges of two ([3] Table VI): σ̂ = MR̄ / d2.
D2 = 1.128

RuleSet = Literal["western_electric", "nelson", "none"]

#: Rule codes of each rule set, in the order they are checked.
RULE_SETS: dict[str, tuple[str, ...]] = {
    "western_electric": ("WE1", "WE2", "WE3", "WE4"),
    "nelson": ("N1", "N2", "N3", "N4", "N5", "N6", "N7", "N8"),
    "none": (),
}

#: English sentence for each rule code.
RULE_TEXT: dict[str, str] = {
    "WE1": "One point beyond 3 sigma.",
    "WE2": "2 of 3 consecutive points beyond 2 sigma on the same side.",
    "WE3": "4 of 5 consecutive points beyond 1 sigma on the same side.",
    "WE4": "8 consecutive points on one side of the centre line.",
    "N1": "One point beyond 3 sigma.",
    "N2": "9 consecutive points on one side of the centre line.",
    "N3": "6 consecutive points steadily increasing or decreasing.",
    "N4": "14 consecutive points alternating up and down.",
    "N5": "2 of 3 consecutive points beyond 2 sigma on the same side.",
    "N6": "4 of 5 consecutive points beyond 1 sigma on the same side.",
    "N7": "15 consecutive points within 1 sigma of the centre line.",
    "N8": "8 consecutive points beyond 1 sigma, on both sides of the centre line.",
}


@dataclass(frozen=True)
class RuleSignal:
    """One firing of a run rule.

    Attributes
    ----------
    rule : str
        Rule code, ``"WE1"``–``"WE4"`` or ``"N1"``–``"N8"`` (:data:`RULE_TEXT`).
    start, stop : int
        0-based indices of the first and last point of the pattern (inclusive).
    points : tuple of int
        Indices of the points that make the pattern (for "k of m" rules only the k beyond the
        zone; for runs, every point of the run).
    """

    rule: str
    start: int
    stop: int
    points: tuple[int, ...]

    @property
    def text(self) -> str:
        return RULE_TEXT[self.rule]

    def to_dict(self) -> dict:
        return {
            "rule": self.rule,
            "text": self.text,
            "start": self.start,
            "stop": self.stop,
            "points": list(self.points),
        }


@dataclass(frozen=True)
class ControlRules:
    """Zones of an individuals chart and the run-rule signals on it.

    Attributes
    ----------
    rule_set : {"western_electric", "nelson", "none"}
    centre, sigma : float
        Centre line and σ, in the unit of the individuals.
    upper_warning, lower_warning : float
        ``centre ± 2σ``.
    upper_control, lower_control : float
        ``centre ± 3σ``.
    signals : tuple of RuleSignal
        In rule order, then by start index.
    """

    rule_set: str
    centre: float
    sigma: float
    upper_warning: float
    lower_warning: float
    upper_control: float
    lower_control: float
    signals: tuple[RuleSignal, ...]

    @property
    def signalling_points(self) -> tuple[int, ...]:
        """Sorted indices of every point in some signal."""
        return tuple(sorted({i for s in self.signals for i in s.points}))

    def to_dict(self) -> dict:
        return {
            "rule_set": self.rule_set,
            "centre": self.centre,
            "sigma": self.sigma,
            "upper_warning": self.upper_warning,
            "lower_warning": self.lower_warning,
            "upper_control": self.upper_control,
            "lower_control": self.lower_control,
            "signals": [s.to_dict() for s in self.signals],
        }


def sigma_from_moving_range(x) -> float:
    """Process σ from the average moving range of two, ``σ̂ = MR̄ / d2``, d2 = 1.128 ([3]).

    Parameters
    ----------
    x : array_like, shape (n,), n >= 2
        Individuals in test order.

    Returns
    -------
    float
        σ̂ in the unit of ``x``.
    """
    x = _individuals(x)
    if x.size < 2:
        raise AnalysisError(f"a moving range needs at least 2 individuals, got {x.size}")
    return float(np.mean(np.abs(np.diff(x))) / D2)


def run_rules(
    x, *, centre: float, sigma: float, rule_set: RuleSet = "western_electric"
) -> ControlRules:
    """Check a sequence of individuals against the Western Electric or Nelson run rules.

    Parameters
    ----------
    x : array_like, shape (n,)
        Individuals in test order (any unit; ``centre`` and ``sigma`` in the same unit).
    centre : float
        Centre line ``c`` (usually the mean of the individuals).
    sigma : float
        Process σ > 0, usually :func:`sigma_from_moving_range`.
    rule_set : {"western_electric", "nelson", "none"}
        Western Electric rules 1–4 [1]_ or Nelson rules 1–8 [2]_; ``"none"`` returns the zones
        without signals.

    Returns
    -------
    ControlRules
        Warning limits ``c ± 2σ``, control limits ``c ± 3σ`` and the signals.

    Raises
    ------
    AnalysisError
        Non-finite individuals, centre or σ, σ <= 0, or an unknown rule set.
    """
    x = _individuals(x)
    if rule_set not in RULE_SETS:
        raise AnalysisError(f"unknown rule set {rule_set!r}; expected one of {sorted(RULE_SETS)}")
    if not (np.isfinite(centre) and np.isfinite(sigma)) or sigma <= 0:
        raise AnalysisError(f"centre {centre!r} and sigma {sigma!r} must be finite with sigma > 0")
    z = (x - float(centre)) / float(sigma)
    signals: list[RuleSignal] = []
    for rule in RULE_SETS[rule_set]:
        signals.extend(_CHECKS[rule](z, rule))
    c, s = float(centre), float(sigma)
    return ControlRules(
        rule_set=rule_set,
        centre=c,
        sigma=s,
        upper_warning=c + 2 * s,
        lower_warning=c - 2 * s,
        upper_control=c + 3 * s,
        lower_control=c - 3 * s,
        signals=tuple(signals),
    )


def _individuals(x) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim != 1:
        raise AnalysisError(f"individuals must be one-dimensional, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        bad = int(np.flatnonzero(~np.isfinite(x))[0])
        raise AnalysisError(f"individual {bad} is {x[bad]!r}; expected a finite number")
    return x


def _merge(rule: str, windows: list[tuple[int, ...]]) -> list[RuleSignal]:
    """Firing windows (each the tuple of its pattern points) → signals, overlapping or
    touching windows joined."""
    out: list[RuleSignal] = []
    for pts in windows:
        if out and pts[0] <= out[-1].stop + 1:
            last = out.pop()
            merged = tuple(sorted(set(last.points) | set(pts)))
            out.append(RuleSignal(rule, merged[0], max(last.stop, pts[-1]), merged))
        else:
            out.append(RuleSignal(rule, pts[0], pts[-1], tuple(pts)))
    return out


def _k_of_m(z: np.ndarray, rule: str, k: int, m: int, level: float) -> list[RuleSignal]:
    """k of m consecutive points beyond ``level`` σ on the same side."""
    out: list[RuleSignal] = []
    for side in (1.0, -1.0):
        beyond = side * z > level
        windows = []
        for i in range(z.size - m + 1):
            idx = tuple(i + j for j in range(m) if beyond[i + j])
            if len(idx) >= k:
                windows.append(idx)
        out.extend(_merge(rule, windows))  # one side at a time: sides never join
    return sorted(out, key=lambda s: s.start)


def _runs(mask: np.ndarray, rule: str, length: int) -> list[RuleSignal]:
    """Maximal runs of True at least ``length`` long."""
    out, i, n = [], 0, mask.size
    while i < n:
        if not mask[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and mask[j + 1]:
            j += 1
        if j - i + 1 >= length:
            out.append(RuleSignal(rule, i, j, tuple(range(i, j + 1))))
        i = j + 1
    return out


def _one_side(z: np.ndarray, rule: str, length: int) -> list[RuleSignal]:
    return sorted(_runs(z > 0, rule, length) + _runs(z < 0, rule, length), key=lambda s: s.start)


def _diff_runs(z: np.ndarray, rule: str, points: int, ok) -> list[RuleSignal]:
    """Runs of points whose ``points - 1`` successive differences satisfy ``ok(d_prev, d)``."""
    d = np.diff(z)
    out, i = [], 0
    while i < d.size:
        if d[i] == 0:
            i += 1
            continue
        j = i
        while j + 1 < d.size and ok(d[j], d[j + 1]):
            j += 1
        if j - i + 2 >= points:  # differences i..j span points i..j+1
            out.append(RuleSignal(rule, i, j + 1, tuple(range(i, j + 2))))
        i = j + 1
    return out


def _beyond3(z, rule):
    return [RuleSignal(rule, int(i), int(i), (int(i),)) for i in np.flatnonzero(np.abs(z) > 3)]


def _trend(z, rule):
    return _diff_runs(z, rule, 6, lambda a, b: a * b > 0)


def _alternating(z, rule):
    return _diff_runs(z, rule, 14, lambda a, b: a * b < 0)


_CHECKS = {
    "WE1": _beyond3,
    "WE2": lambda z, r: _k_of_m(z, r, 2, 3, 2.0),
    "WE3": lambda z, r: _k_of_m(z, r, 4, 5, 1.0),
    "WE4": lambda z, r: _one_side(z, r, 8),
    "N1": _beyond3,
    "N2": lambda z, r: _one_side(z, r, 9),
    "N3": _trend,
    "N4": _alternating,
    "N5": lambda z, r: _k_of_m(z, r, 2, 3, 2.0),
    "N6": lambda z, r: _k_of_m(z, r, 4, 5, 1.0),
    "N7": lambda z, r: _runs(np.abs(z) < 1, r, 15),
    "N8": lambda z, r: [
        s
        for s in _runs(np.abs(z) > 1, r, 8)
        if np.any(z[s.start : s.stop + 1] > 0) and np.any(z[s.start : s.stop + 1] < 0)
    ],
}
