"""Reference case files: reading and checking the format ``dynerr-reference-case/1``.

A case is one JSON object (``docs/validation/reference-cases.md`` is the full description a
second implementation follows)::

    {"format": "dynerr-reference-case/1", "id": "S1-sines-bt", "title": "...",
     "kind": "spectral", "inputs": {...}, "checks": [...],
     "quick": {"inputs": {...}, "checks": [...]},        # optional
     "truth": "how the expected values are known", "provenance": "..."}

Each check names a quantity the kind produces and either a ``value`` with ``abs_tol`` and/or
``rel_tol`` (pass when ``|obtained − value| ≤ max(abs_tol, rel_tol·|value|)``) or bounds
``min`` / ``max`` (pass when ``min ≤ obtained ≤ max``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from analysis.errors import AnalysisError

__all__ = [
    "CASES_DIR",
    "CASE_FORMAT",
    "KINDS",
    "Case",
    "CaseFormatError",
    "Check",
    "load_case",
    "load_cases",
]

#: The format name and version every case file states.
CASE_FORMAT = "dynerr-reference-case/1"
#: The published cases shipped with the analysis package.
CASES_DIR = Path(__file__).resolve().parent / "cases"
#: The kinds of case this implementation runs (``analysis.validation.kinds``).
KINDS = ("spectral", "real_pair", "deterministic", "budget_monte_carlo", "coverage")
_KEYS = {"format", "id", "title", "kind", "inputs", "checks", "quick", "truth", "provenance"}


class CaseFormatError(AnalysisError):
    """A case file that does not follow ``dynerr-reference-case/1``: names the file and what."""

    code = "case_format"

    def __init__(self, path: Path | str, message: str):
        self.path = Path(path)
        self.params = {"file": self.path.name, "message": message}
        super().__init__(f"{self.path.name}: {message}")


@dataclass(frozen=True)
class Check:
    """One expected quantity of a case and its tolerance (deg unless the quantity says).

    Attributes
    ----------
    quantity : str
        Name of what the case's kind produces (e.g. ``sigma_deg``).
    value : float or None
        Expected value; with `abs_tol` / `rel_tol`.
    abs_tol, rel_tol : float
        Allowed ``|obtained − value| ≤ max(abs_tol, rel_tol·|value|)``.
    min, max : float or None
        Bounds instead of a value (statistical checks): ``min ≤ obtained ≤ max``.
    """

    quantity: str
    value: float | None = None
    abs_tol: float = 0.0
    rel_tol: float = 0.0
    min: float | None = None
    max: float | None = None

    def allowed(self) -> float:
        """The half-width of the accepted interval around `value` (0 for bounds)."""
        if self.value is None:
            return 0.0
        return max(self.abs_tol, self.rel_tol * abs(self.value))

    def passes(self, obtained: float) -> bool:
        """Whether `obtained` is accepted (a NaN never is)."""
        if not math.isfinite(obtained):
            return False
        if self.value is not None:
            return abs(obtained - self.value) <= self.allowed()
        lo = -math.inf if self.min is None else self.min
        hi = math.inf if self.max is None else self.max
        return lo <= obtained <= hi

    def expected_text(self) -> str:
        """``0.3043 ± 1e-06`` or ``[0.88, 1]``: the expectation as a person reads it."""
        if self.value is not None:
            return f"{self.value:.10g} ± {self.allowed():.3g}"
        lo = "−∞" if self.min is None else f"{self.min:.6g}"
        hi = "∞" if self.max is None else f"{self.max:.6g}"
        return f"[{lo}, {hi}]"

    def to_dict(self) -> dict:
        out: dict[str, Any] = {"quantity": self.quantity}
        if self.value is not None:
            out.update(value=self.value, abs_tol=self.abs_tol, rel_tol=self.rel_tol)
        else:
            out.update(min=self.min, max=self.max)
        return out


@dataclass(frozen=True)
class Case:
    """One reference case as read from its file.

    Attributes
    ----------
    id, title, kind : str
        Identifier (unique in a pack), one line saying what is checked, and the kind.
    inputs : dict
        The kind's inputs (full form).
    checks : tuple of Check
        Expected quantities (full form).
    quick_inputs : dict
        Inputs laid over `inputs` for a quick run (fewer Monte Carlo runs or records).
    quick_checks : tuple of Check or None
        Checks of a quick run, when they differ (bounds widen with fewer records).
    truth, provenance : str
        How the expected values are known; where the inputs come from.
    path : Path
        The case file.
    sha256 : str
        SHA-256 of the case file's bytes.
    """

    id: str
    title: str
    kind: str
    inputs: dict
    checks: tuple[Check, ...]
    truth: str
    provenance: str
    path: Path
    sha256: str
    quick_inputs: dict = field(default_factory=dict)
    quick_checks: tuple[Check, ...] | None = None

    def variant(self, *, quick: bool) -> tuple[dict, tuple[Check, ...]]:
        """The inputs and checks of a quick or a full run."""
        if not quick:
            return self.inputs, self.checks
        inputs = {**self.inputs, **self.quick_inputs}
        return inputs, self.checks if self.quick_checks is None else self.quick_checks


def _checks(path: Path, items: Any) -> tuple[Check, ...]:
    if not isinstance(items, list) or not items:
        raise CaseFormatError(path, "'checks' must be a non-empty list")
    out = []
    for i, item in enumerate(items):
        if not isinstance(item, dict) or not isinstance(item.get("quantity"), str):
            raise CaseFormatError(path, f"check {i + 1} needs a 'quantity' name")
        unknown = set(item) - {"quantity", "value", "abs_tol", "rel_tol", "min", "max", "note"}
        if unknown:
            raise CaseFormatError(path, f"check {i + 1} has unknown keys {sorted(unknown)}")
        has_value = "value" in item
        has_bounds = "min" in item or "max" in item
        if has_value == has_bounds:
            raise CaseFormatError(
                path, f"check {i + 1} ({item['quantity']}) needs either 'value' or 'min'/'max'"
            )
        nums = {k: item[k] for k in ("value", "abs_tol", "rel_tol", "min", "max") if k in item}
        for k, v in nums.items():
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise CaseFormatError(path, f"check {i + 1}: '{k}' must be a finite number")
        if nums.get("abs_tol", 0) < 0 or nums.get("rel_tol", 0) < 0:
            raise CaseFormatError(path, f"check {i + 1}: tolerances must be ≥ 0")
        out.append(
            Check(
                quantity=item["quantity"],
                value=None if not has_value else float(item["value"]),
                abs_tol=float(item.get("abs_tol", 0.0)),
                rel_tol=float(item.get("rel_tol", 0.0)),
                min=None if item.get("min") is None else float(item["min"]),
                max=None if item.get("max") is None else float(item["max"]),
            )
        )
    return tuple(out)


def load_case(path: Path | str) -> Case:
    """Read one case file.

    Raises
    ------
    CaseFormatError
        The file is not JSON, states another format, lacks a key or holds an unknown one, or
        a check is malformed.
    """
    import hashlib

    path = Path(path)
    raw = path.read_bytes()
    try:
        data = json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise CaseFormatError(path, f"not JSON ({err})") from None
    if not isinstance(data, dict):
        raise CaseFormatError(path, "the file must hold one JSON object")
    if data.get("format") != CASE_FORMAT:
        raise CaseFormatError(path, f"'format' must be {CASE_FORMAT!r}, not {data.get('format')!r}")
    missing = {"id", "title", "kind", "inputs", "checks", "truth", "provenance"} - set(data)
    if missing:
        raise CaseFormatError(path, f"missing keys {sorted(missing)}")
    unknown = set(data) - _KEYS
    if unknown:
        raise CaseFormatError(path, f"unknown keys {sorted(unknown)}")
    if data["kind"] not in KINDS:
        raise CaseFormatError(path, f"kind {data['kind']!r} is not one of {', '.join(KINDS)}")
    if not isinstance(data["inputs"], dict):
        raise CaseFormatError(path, "'inputs' must be an object")
    quick = data.get("quick") or {}
    if not isinstance(quick, dict) or set(quick) - {"inputs", "checks"}:
        raise CaseFormatError(path, "'quick' may hold only 'inputs' and 'checks'")
    return Case(
        id=str(data["id"]),
        title=str(data["title"]),
        kind=data["kind"],
        inputs=data["inputs"],
        checks=_checks(path, data["checks"]),
        truth=str(data["truth"]),
        provenance=str(data["provenance"]),
        path=path,
        sha256=hashlib.sha256(raw).hexdigest(),
        quick_inputs=dict(quick.get("inputs") or {}),
        quick_checks=None if "checks" not in quick else _checks(path, quick["checks"]),
    )


def load_cases(directory: Path | str = CASES_DIR) -> tuple[Case, ...]:
    """Every ``*.json`` case of `directory`, sorted by file name.

    Raises
    ------
    CaseFormatError
        A file is malformed, two cases share an id, or the folder holds no case.
    """
    directory = Path(directory)
    cases = tuple(load_case(p) for p in sorted(directory.glob("*.json")))
    if not cases:
        raise CaseFormatError(directory, "no *.json reference case in this folder")
    seen: dict[str, Path] = {}
    for c in cases:
        if c.id in seen:
            raise CaseFormatError(c.path, f"id {c.id!r} is also used by {seen[c.id].name}")
        seen[c.id] = c.path
    return cases
