"""Running the reference cases and the report of a run (``dynerr-validation-report/1``).

Each case gives a :class:`CaseResult` (``pass``, ``fail``, ``skip`` or ``error``) with one
:class:`CheckResult` per expected quantity; :class:`PackReport` adds the software's identity
(versions, a hash of the analysis source files and of the cases) so the report says which
code on which machine it validated.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import platform
import subprocess
import time
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from analysis.validation.cases import CASES_DIR, Case, CaseFormatError, Check, load_cases
from analysis.validation.kinds import RUNNERS, CaseSkipped

__all__ = [
    "REPORT_FORMAT",
    "CaseResult",
    "CheckResult",
    "PackReport",
    "format_table",
    "run_case",
    "run_pack",
    "software_identity",
    "tree_sha256",
]

#: Format name and version of the JSON report.
REPORT_FORMAT = "dynerr-validation-report/1"
_ANALYSIS_DIR = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class CheckResult:
    """One expected quantity: what the case says, what this installation obtained."""

    check: Check
    obtained: float | None
    passed: bool

    def to_dict(self) -> dict:
        return {
            **self.check.to_dict(),
            "expected": self.check.expected_text(),
            "obtained": self.obtained,
            "pass": self.passed,
        }


@dataclass(frozen=True)
class CaseResult:
    """The outcome of one case.

    Attributes
    ----------
    case : Case
    status : {"pass", "fail", "skip", "error"}
        ``skip``: the case could not run here (``reason``); it is not a pass. ``error``: the
        code raised (``reason`` holds the message); it counts as a failure.
    checks : tuple of CheckResult
    reason : str
    seconds : float
        Wall time of the case, s.
    quick : bool
        Whether the quick variant ran.
    """

    case: Case
    status: str
    checks: tuple[CheckResult, ...]
    reason: str
    seconds: float
    quick: bool

    def to_dict(self) -> dict:
        return {
            "id": self.case.id,
            "title": self.case.title,
            "kind": self.case.kind,
            "file": self.case.path.name,
            "case_sha256": self.case.sha256,
            "variant": "quick" if self.quick else "full",
            "status": self.status,
            "reason": self.reason,
            "seconds": round(self.seconds, 3),
            "truth": self.case.truth,
            "checks": [c.to_dict() for c in self.checks],
        }


def _git_describe() -> str:
    try:
        out = subprocess.run(
            ["git", "describe", "--always", "--dirty", "--tags"],  # noqa: S607
            cwd=_ANALYSIS_DIR,
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return ""
    return out.stdout.strip() if out.returncode == 0 else ""


def tree_sha256(root: Path, pattern: str) -> str:
    """SHA-256 over ``relative path NUL sha256(bytes) LF`` of every file, sorted by path."""
    h = hashlib.sha256()
    for p in sorted(root.rglob(pattern)):
        if p.is_file() and "__pycache__" not in p.parts:
            rel = p.relative_to(root).as_posix()
            h.update(f"{rel}\0{hashlib.sha256(p.read_bytes()).hexdigest()}\n".encode())
    return h.hexdigest()


@cache
def software_identity() -> dict[str, str]:
    """What was validated: versions and hashes of this process's analysis code.

    Returns
    -------
    dict
        ``analysis`` (package version), ``git`` (``git describe``, "" outside a checkout),
        ``analysis_sha256`` (:func:`tree_sha256` of ``analysis/**/*.py``), ``python``,
        ``numpy``, ``scipy``, ``pandas``, ``platform``, ``machine``.
    """
    import numpy
    import pandas
    import scipy

    import analysis

    return {
        "analysis": analysis.__version__,
        "git": _git_describe(),
        "analysis_sha256": tree_sha256(_ANALYSIS_DIR, "*.py"),
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "pandas": pandas.__version__,
        "platform": platform.platform(),
        "machine": platform.machine(),
    }


def run_case(case: Case, *, quick: bool = False, real_data: Path | None = None) -> CaseResult:
    """Run one case and compare each of its quantities with the expectation."""
    inputs, checks = case.variant(quick=quick)
    start = time.perf_counter()
    try:
        obtained = RUNNERS[case.kind](inputs, case_dir=case.path.parent, real_data=real_data)
    except CaseSkipped as skip:
        return CaseResult(case, "skip", (), str(skip), time.perf_counter() - start, quick)
    except Exception as err:  # the report must say what broke, not stop the pack
        return CaseResult(
            case, "error", (), f"{type(err).__name__}: {err}", time.perf_counter() - start, quick
        )
    results = []
    for check in checks:
        value = obtained.get(check.quantity)
        results.append(CheckResult(check, value, value is not None and check.passes(float(value))))
    missing = [r.check.quantity for r in results if r.obtained is None]
    status = "pass" if all(r.passed for r in results) else "fail"
    reason = f"quantities not produced: {', '.join(missing)}" if missing else ""
    return CaseResult(case, status, tuple(results), reason, time.perf_counter() - start, quick)


@dataclass(frozen=True)
class PackReport:
    """A run of the pack.

    Attributes
    ----------
    results : tuple of CaseResult
    identity : dict
        :func:`software_identity`.
    cases_sha256 : str
        SHA-256 over the case files and their inputs (:func:`tree_sha256` of the folder).
    started_at : str
        UTC, ISO 8601.
    seconds : float
        Wall time of the whole run, s.
    quick : bool
    """

    results: tuple[CaseResult, ...]
    identity: dict
    cases_sha256: str
    started_at: str
    seconds: float
    quick: bool

    @property
    def counts(self) -> dict[str, int]:
        out = {"pass": 0, "fail": 0, "skip": 0, "error": 0}
        for r in self.results:
            out[r.status] += 1
        return out

    @property
    def status(self) -> str:
        """``fail`` when a case failed or raised, else ``incomplete`` when one was skipped,
        else ``pass``."""
        c = self.counts
        if c["fail"] or c["error"]:
            return "fail"
        return "incomplete" if c["skip"] else "pass"

    def to_dict(self) -> dict:
        return {
            "format": REPORT_FORMAT,
            "status": self.status,
            "counts": self.counts,
            "variant": "quick" if self.quick else "full",
            "started_at": self.started_at,
            "seconds": round(self.seconds, 3),
            "software": dict(self.identity),
            "cases_sha256": self.cases_sha256,
            "cases": [r.to_dict() for r in self.results],
        }


def run_pack(
    cases_dir: Path | str = CASES_DIR,
    *,
    quick: bool = False,
    real_data: Path | None = None,
    only: tuple[str, ...] = (),
) -> PackReport:
    """Run every case of `cases_dir` (or those whose id is in `only`).

    Raises
    ------
    CaseFormatError
        A case file is malformed, or `only` names an id no case has (nothing runs).
    """
    cases = load_cases(cases_dir)
    if only:
        unknown = sorted(set(only) - {c.id for c in cases})
        if unknown:
            raise CaseFormatError(cases_dir, f"no case with id {', '.join(unknown)}")
        cases = tuple(c for c in cases if c.id in only)
    started = dt.datetime.now(dt.UTC).isoformat(timespec="seconds")
    t0 = time.perf_counter()
    results = tuple(run_case(c, quick=quick, real_data=real_data) for c in cases)
    return PackReport(
        results=results,
        identity=software_identity(),
        cases_sha256=tree_sha256(Path(cases_dir), "*"),
        started_at=started,
        seconds=time.perf_counter() - t0,
        quick=quick,
    )


def format_table(report: PackReport) -> str:
    """The report as a plain-text table: one line per check, one summary line."""
    lines = [f"{'case':<28} {'quantity':<30} {'expected':<28} {'obtained':<16} result"]
    for r in report.results:
        if not r.checks:
            lines.append(f"{r.case.id:<28} {'—':<30} {'':<28} {'':<16} {r.status}: {r.reason}")
        for cr in r.checks:
            got = "—" if cr.obtained is None else f"{cr.obtained:.10g}"
            word = "pass" if cr.passed else "FAIL"
            lines.append(
                f"{r.case.id:<28} {cr.check.quantity:<30} {cr.check.expected_text():<28} "
                f"{got:<16} {word}"
            )
    c = report.counts
    ident = report.identity
    lines.append(
        f"{report.status.upper()}: {c['pass']} passed, {c['fail']} failed, {c['error']} "
        f"errors, {c['skip']} skipped ({'quick' if report.quick else 'full'}, "
        f"{report.seconds:.1f} s); analysis {ident['analysis']} {ident['git']} "
        f"source {ident['analysis_sha256'][:12]}, numpy {ident['numpy']}, scipy {ident['scipy']}"
    )
    return "\n".join(lines)
