"""What every type test shares: its refusal, one checked quantity, the verdict and JSON output.

A :class:`Check` is one measured quantity against one limit with its expanded uncertainty
``U`` (k = 2). The verdict of a ``"max"`` limit is the ILAC-G8 rule's of
:func:`analysis.conformity.mean_criterion` (``simple``: ``q ≤ L``; ``guarded``: the specific
risk ``P(q_true > L) ≤ 2.5 %`` with ``q_true ~ N(q, (U/2)²)``), so a type test decides as a
dynamic-error run does. A ``"min"`` limit (a sentence rate that shall reach 10 Hz) is
decided by simple acceptance, or with the guard band ``q − U ≥ L`` under ``guarded``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from analysis.angles import wrap_deg
from analysis.conformity import RULES, VERDICTS, mean_criterion
from analysis.errors import AnalysisError

__all__ = [
    "Check",
    "TypeTestError",
    "judge",
    "overall",
    "pair_series",
]

#: Verdict of a check whose limit is not applied (not reached, not asked for).
NOT_TESTED = "not tested"


class TypeTestError(AnalysisError):
    """A type test refused its input (too few headings, a ramp that never reaches the rate…).

    Parameters
    ----------
    message : str
        What is wrong, with the values, in English.
    code : str
        Stable name of the refusal.
    params : dict, optional
        The values a wording in another language needs.
    """

    def __init__(self, message: str, *, code: str, params: dict | None = None):
        self.message = str(message)
        self.code = code
        self.params = dict(params or {})
        super().__init__(self.message)

    def __reduce__(self):
        return (_rebuild, (self.message, self.code, self.params))


def _rebuild(message, code, params):
    return TypeTestError(message, code=code, params=params)


@dataclass(frozen=True)
class Check:
    """One measured quantity against one limit.

    Attributes
    ----------
    name : str
        The quantity (``"follow_up_error"``, ``"settle_point_error"``…).
    value : float
        The measured quantity, in `unit`.
    unit : str
    limit : float or None
        The limit applied (after sec φ or 1/H); None: not applied.
    sense : {"max", "min"}
    U : float or None
        Expanded uncertainty (k = 2) of `value`, in `unit`.
    rule : str
    acceptance_limit : float or None
        The value up to which the rule accepts (``limit`` under ``simple``).
    p_exceeds : float or None
        ``P(true value beyond the limit | data)`` (guarded/non-binary with a U).
    verdict : str
        One of :data:`analysis.conformity.VERDICTS` or ``"not tested"``.
    source : str
        Standard, edition and clause of the limit; ``(draft)`` when read from a draft.
    """

    name: str
    value: float
    unit: str
    limit: float | None
    sense: str
    U: float | None
    rule: str
    acceptance_limit: float | None
    p_exceeds: float | None
    verdict: str
    source: str


def judge(
    name: str,
    value: float,
    limit: float | None,
    *,
    unit: str = "deg",
    U: float | None = None,
    rule: str = "simple",
    sense: str = "max",
    source: str = "",
) -> Check:
    """Decide `value` against `limit` by an ILAC-G8 rule (see the module's notes).

    Parameters
    ----------
    name, unit, source : str
    value : float
        The measured quantity (``"max"``: a magnitude, compared as ``|value|``).
    limit : float or None
        None, or a non-finite `value`: the check is ``"not tested"``.
    U : float, optional
        Expanded uncertainty, k = 2 (the standard uncertainty is ``U/2``).
    rule : {"simple", "guarded", "non_binary"}
    sense : {"max", "min"}

    Returns
    -------
    Check
    """
    if rule not in RULES:
        raise TypeTestError(
            f"unknown decision rule {rule!r} (expected one of {', '.join(RULES)})",
            code="unknown_rule",
            params={"rule": rule},
        )
    value = float(value)
    u = float(U) if (U is not None and math.isfinite(U) and U > 0) else None
    if limit is None or not math.isfinite(value):
        return Check(name, value, unit, limit, sense, U, rule, None, None, NOT_TESTED, source)
    if sense == "min":
        acc = float(limit) + (u if (u is not None and rule != "simple") else 0.0)
        verdict = "pass" if value >= acc else "fail"
        return Check(name, value, unit, limit, sense, U, rule, acc, None, verdict, source)
    crit = mean_criterion(rule=rule, mean=value, limit=float(limit), u=None if u is None else u / 2)
    return Check(
        name,
        value,
        unit,
        float(limit),
        sense,
        U,
        rule,
        crit.acceptance_limit,
        crit.p_exceeds,
        crit.verdict,
        source,
    )


def overall(checks) -> str:
    """The worst verdict of the checks that were tested (``"not tested"`` when none was)."""
    tested = [c.verdict for c in checks if c.verdict != NOT_TESTED]
    return max(tested, key=VERDICTS.index) if tested else NOT_TESTED


def _clean(v):
    if isinstance(v, dict):
        return {str(k): _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if isinstance(v, np.ndarray):
        return _clean(v.tolist())
    if isinstance(v, (np.floating, np.integer, np.bool_)):
        return _clean(v.item())
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


class ResultMixin:
    """``to_dict()`` of a result dataclass: JSON-safe (NaN and infinity become None)."""

    def to_dict(self) -> dict:
        """Plain Python of every field, NaN and ±inf as None, tuples as lists."""
        return _clean({f.name: _plain(getattr(self, f.name)) for f in fields(self)})  # type: ignore[arg-type]


def _plain(v):
    if hasattr(v, "__dataclass_fields__"):
        return asdict(v)
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return v


# --------------------------------------------------------------------------------------------
# arrays


def unwrap_deg(a) -> np.ndarray:
    """A heading made continuous across north (deg): only multiples of 360° are added, so a
    heading that does not cross north comes back bit for bit."""
    return np.unwrap(np.asarray(a, dtype=float), period=360.0)


def check_rate(fs) -> float:
    """`fs` as a positive finite float, or ``bad_rate``."""
    if fs is None or not (math.isfinite(float(fs)) and float(fs) > 0):
        raise TypeTestError(
            f"sample rate must be a positive number of Hz, got {fs!r}",
            code="bad_rate",
            params={"fs": fs},
        )
    return float(fs)


def check_series(*arrays, names=("reference", "device"), min_n: int = 3) -> list[np.ndarray]:
    """1-D float arrays of one length ≥ `min_n`, all finite; refusals ``not_same_length``,
    ``not_finite``, ``record_too_short``."""
    out = [np.asarray(a, dtype=float).ravel() for a in arrays]
    n = out[0].size
    for name, a in zip(names, out, strict=False):
        if a.size != n:
            raise TypeTestError(
                f"{name} has {a.size} samples, {names[0]} {n}",
                code="not_same_length",
                params={"n": n, "n_other": a.size},
            )
        if not np.all(np.isfinite(a)):
            raise TypeTestError(
                f"{name} holds {int(np.sum(~np.isfinite(a)))} non-finite samples",
                code="not_finite",
                params={"name": name},
            )
    if n < min_n:
        raise TypeTestError(
            f"{n} samples: the test needs at least {min_n}",
            code="record_too_short",
            params={"n": n, "min_n": min_n},
        )
    return out


def heading_error(reference, device) -> np.ndarray:
    """``ε = y − x`` wrapped into (−180°, 180°] (:func:`analysis.angles.wrap_deg`)."""
    return np.asarray(wrap_deg(np.asarray(device) - np.asarray(reference)), dtype=float)


def turn_rate(reference, fs: float) -> np.ndarray:
    """``dx/dt`` of a heading, °/s: central differences of the unwrapped heading."""
    return np.gradient(unwrap_deg(reference)) * fs


def pair_series(
    reference, device, fs
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A pair test's inputs, checked (:func:`check_rate`, :func:`check_series`), with the
    error and the reference's rate.

    Returns
    -------
    fs : float
        Sample rate, Hz.
    x, y : ndarray
        Reference and device headings, deg.
    e : ndarray
        ``ε = y − x`` (:func:`heading_error`), deg.
    w : ndarray
        The reference's rate (:func:`turn_rate`), °/s.
    """
    fs = check_rate(fs)
    x, y = check_series(reference, device)
    return fs, x, y, heading_error(x, y), turn_rate(x, fs)


def runs(mask, min_len: int) -> list[tuple[int, int]]:
    """``[(start, stop), …]`` of the runs of True in `mask` at least `min_len` long."""
    edges = np.diff(np.concatenate([[0], np.asarray(mask).astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(int(a), int(b)) for a, b in zip(starts, stops, strict=True) if b - a >= min_len]
