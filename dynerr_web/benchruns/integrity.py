"""Checking that what certificates rest on is still what was written: results and raw files.

The database triggers (``dbguard.py``) refuse UPDATE and DELETE of raw-file and result rows,
but whoever can drop a trigger, or write the storage, can still change them. So every time a
result is shown or certified, and every time a raw file is shown, downloaded or certified,
its hash is recomputed:

* an :class:`~.models.AnalysisResult`'s ``content_sha256`` is the SHA-256 of the canonical
  JSON of ``{analysis_version, params, summary, curves, motion_check}``
  (:func:`~.services.canonical_sha256`); its scalar columns (σ, mean, interval…) and the run's
  denormalised σ and mean must equal the values in ``summary``;
* a :class:`~.models.RawFile`'s ``sha256`` is recomputed over the stored bytes (a download
  hashes the stream it serves, :class:`VerifiedStream`).

A mismatch is never corrected: it is reported (:class:`IntegrityCheck`, with a ``code``), the
page and the API show it as an error, certifying is refused, and an ``integrity_failure``
event goes into the audit trail (once per object and wrong hash, so reloading a page does not
flood the trail).
"""

from __future__ import annotations

import hashlib
import logging
import math
from collections.abc import Iterator
from dataclasses import asdict, dataclass

from django.core.exceptions import ValidationError
from django.utils.translation import gettext as _

from .models import AnalysisResult, BenchRun, RawFile

__all__ = [
    "CHUNK",
    "RAW_FILE_HASH_MISMATCH",
    "RAW_FILE_MISSING",
    "RESULT_HASH_MISMATCH",
    "RESULT_VALUES_MISMATCH",
    "IntegrityCheck",
    "IntegrityFailure",
    "VerifiedStream",
    "check_raw_file",
    "check_result",
    "check_run",
    "file_sha256",
    "result_content_sha256",
]

log = logging.getLogger(__name__)

CHUNK = 1024 * 1024
RESULT_HASH_MISMATCH = "result_hash_mismatch"
RESULT_VALUES_MISMATCH = "result_values_mismatch"
RAW_FILE_HASH_MISMATCH = "raw_file_hash_mismatch"
RAW_FILE_MISSING = "raw_file_missing"

# Result column -> key of ``summary`` it was copied from (Evaluation.to_dict()).
_RESULT_COLUMNS = {"sigma_deg": "sigma_deg", "mean_deg": "mean_deg", "rms_deg": "rms_deg",
                   "sigma_time_deg": "sigma_time_deg", "dof": "dof", "n": "n",
                   "fs_hz": "fs_hz", "duration_s": "duration_s"}
_REL = 1e-12  # float64 round trip through JSON and the database is exact; this is slack


@dataclass(frozen=True)
class IntegrityCheck:
    """The outcome of recomputing one hash.

    Attributes
    ----------
    ok : bool
    code : str
        ``ok``, ``result_hash_mismatch``, ``result_values_mismatch``,
        ``raw_file_hash_mismatch`` or ``raw_file_missing``.
    model, object_pk : str
        ``benchruns.analysisresult`` or ``benchruns.rawfile`` and the row's key.
    expected, actual : str
        The hash recorded when the row was written and the one recomputed now (for
        ``result_values_mismatch``: the columns that differ from ``summary``).
    text : str
        An English sentence naming the object, for logs and the audit trail.
    """

    ok: bool
    code: str
    model: str
    object_pk: str
    expected: str = ""
    actual: str = ""
    text: str = ""

    def to_dict(self) -> dict:
        return asdict(self)

    def message(self) -> str:
        """The same sentence in the current language (pages, API, refused certification)."""
        if self.ok:
            return _("The stored content matches its SHA-256.")
        if self.code == RESULT_HASH_MISMATCH:
            return (_("Analysis result %(pk)s was changed after it was written: its content "
                      "hashes to %(actual)s, not to the recorded %(expected)s. Do not use "
                      "or certify it; tell the quality manager.")
                    % {"pk": self.object_pk, "actual": self.actual, "expected": self.expected})
        if self.code == RESULT_VALUES_MISMATCH:
            return (_("Analysis result %(pk)s was changed after it was written: %(what)s no "
                      "longer equal the values its hash covers. Do not use or certify it; "
                      "tell the quality manager.")
                    % {"pk": self.object_pk, "what": self.actual})
        if self.code == RAW_FILE_MISSING:
            return (_("Raw file %(pk)s is missing from storage (expected SHA-256 "
                      "%(expected)s).") % {"pk": self.object_pk, "expected": self.expected})
        return (_("Raw file %(pk)s was changed in storage: its bytes hash to %(actual)s, not to "
                  "the recorded %(expected)s. It is not served; tell the quality manager.")
                % {"pk": self.object_pk, "actual": self.actual, "expected": self.expected})


class IntegrityFailure(ValidationError):
    """A stored result or raw file fails its hash (``code`` is the check's code)."""

    def __init__(self, check: IntegrityCheck):
        self.check = check
        super().__init__(check.message(), code=check.code)


def result_content_sha256(result: AnalysisResult) -> str:
    """The SHA-256 :func:`~.services.bench_run_analyse` records, recomputed from the row."""
    from .services import canonical_sha256

    return canonical_sha256({"analysis_version": result.analysis_version,
                             "params": result.params, "summary": result.summary,
                             "curves": result.curves, "motion_check": result.motion_check})


def _differs(a, b) -> bool:
    if a is None or b is None:
        return a is not b
    try:
        a, b = float(a), float(b)
    except (TypeError, ValueError):
        return True
    if math.isnan(a) or math.isnan(b):
        return not (math.isnan(a) and math.isnan(b))
    return abs(a - b) > _REL * max(abs(a), abs(b), 1e-300)


def _result_values_differ(result: AnalysisResult, run: BenchRun | None) -> list[str]:
    summary = result.summary if isinstance(result.summary, dict) else {}
    bad = [col for col, key in _RESULT_COLUMNS.items()
           if key in summary and _differs(getattr(result, col), summary[key])]
    ci = summary.get("sigma_ci95_deg")
    if isinstance(ci, (list, tuple)) and len(ci) == 2:
        if _differs(result.sigma_ci_low_deg, ci[0]):
            bad.append("sigma_ci_low_deg")
        if _differs(result.sigma_ci_high_deg, ci[1]):
            bad.append("sigma_ci_high_deg")
    if run is not None and run.status == "done":
        if _differs(run.sigma_deg, result.sigma_deg):
            bad.append("run.sigma_deg")
        if _differs(run.mean_deg, result.mean_deg):
            bad.append("run.mean_deg")
    return bad


def check_result(result: AnalysisResult, *, run: BenchRun | None = None,
                 audit: bool = True) -> IntegrityCheck:
    """Recompute a result's content hash and compare its columns with what the hash covers.

    Parameters
    ----------
    result : AnalysisResult
    run : BenchRun, optional
        Its run (already loaded); its denormalised ``sigma_deg``/``mean_deg`` are compared too.
    audit : bool
        Record a failure in the audit trail (once per result and wrong hash).
    """
    pk = str(result.pk)
    actual = result_content_sha256(result)
    if actual != result.content_sha256:
        check = IntegrityCheck(
            False, RESULT_HASH_MISMATCH, "benchruns.analysisresult", pk,
            expected=result.content_sha256, actual=actual,
            text=f"analysis result {pk} (run {result.run_id}) hashes to {actual}, not to the "
                 f"recorded {result.content_sha256}")
    else:
        bad = _result_values_differ(result, run)
        if not bad:
            return IntegrityCheck(True, "ok", "benchruns.analysisresult", pk,
                                  expected=actual, actual=actual)
        check = IntegrityCheck(
            False, RESULT_VALUES_MISMATCH, "benchruns.analysisresult", pk,
            expected=result.content_sha256, actual=", ".join(bad),
            text=f"analysis result {pk} (run {result.run_id}): {', '.join(bad)} differ from "
                 "the summary its hash covers")
    if audit:
        _audit_failure(result, check)
    return check


def file_sha256(fh, chunk: int = CHUNK) -> tuple[str, int]:
    """SHA-256 (hex) and size of an open binary file, read to its end."""
    h = hashlib.sha256()
    n = 0
    while True:
        block = fh.read(chunk)
        if not block:
            return h.hexdigest(), n
        h.update(block)
        n += len(block)


def check_raw_file(raw: RawFile, *, audit: bool = True) -> IntegrityCheck:
    """Recompute a stored raw file's SHA-256 over its bytes in storage."""
    pk = str(raw.pk)
    try:
        with raw.file.open("rb") as fh:
            actual, size = file_sha256(fh)
    except (FileNotFoundError, OSError, ValueError) as exc:
        check = IntegrityCheck(False, RAW_FILE_MISSING, "benchruns.rawfile", pk,
                               expected=raw.sha256, actual="",
                               text=f"raw file {pk} ({raw.file.name}) cannot be read: {exc}")
    else:
        if actual == raw.sha256 and size == raw.size:
            return IntegrityCheck(True, "ok", "benchruns.rawfile", pk, expected=raw.sha256,
                                  actual=actual)
        check = IntegrityCheck(False, RAW_FILE_HASH_MISMATCH, "benchruns.rawfile", pk,
                               expected=raw.sha256, actual=actual,
                               text=f"raw file {pk} ({raw.file.name}) hashes to {actual} "
                                    f"({size} bytes), not to the recorded {raw.sha256} "
                                    f"({raw.size} bytes)")
    if audit:
        _audit_failure(raw, check)
    return check


def check_run(run: BenchRun, *, audit: bool = True) -> list[IntegrityCheck]:
    """The checks that failed for a run's result and raw files (empty: all intact)."""
    out = []
    try:
        result = run.result  # select_related by the callers that show it
    except AnalysisResult.DoesNotExist:
        result = None
    if result is not None:
        out.append(check_result(result, run=run, audit=audit))
    out.extend(check_raw_file(raw, audit=audit) for raw in run.raw_files.all())
    return [c for c in out if not c.ok]


class VerifiedStream:
    """Iterate over a stored raw file in chunks, hashing what is served.

    The caller has checked the whole file first (:func:`check_raw_file`), so a changed file
    is refused before any byte is sent; this catches a change *while* it is served. When the
    served bytes do not hash to the recorded SHA-256, the failure is logged and audited and
    the iteration raises, so the server aborts the response instead of finishing it: the
    client never receives a complete file under the wrong ``X-Content-SHA256``.
    """

    def __init__(self, raw: RawFile, fh, chunk: int = CHUNK):
        self.raw, self.fh, self.chunk = raw, fh, chunk
        self.sha = hashlib.sha256()
        self.size = 0

    def __iter__(self) -> Iterator[bytes]:
        try:
            while True:
                block = self.fh.read(self.chunk)
                if not block:
                    break
                self.sha.update(block)
                self.size += len(block)
                yield block
        finally:
            self.fh.close()
        actual = self.sha.hexdigest()
        if actual != self.raw.sha256 or self.size != self.raw.size:
            check = IntegrityCheck(False, RAW_FILE_HASH_MISMATCH, "benchruns.rawfile",
                                   str(self.raw.pk), expected=self.raw.sha256, actual=actual,
                                   text=f"raw file {self.raw.pk} changed while it was served: "
                                        f"{actual} ({self.size} bytes) sent, {self.raw.sha256} "
                                        "recorded")
            log.error("%s", check.text)
            _audit_failure(self.raw, check)
            raise IntegrityFailure(check)

    def close(self) -> None:
        self.fh.close()


def _audit_failure(obj, check: IntegrityCheck) -> None:
    from dynerr_web.core.audit import audit_event
    from dynerr_web.core.models import AuditEntry

    log.error("integrity failure: %s", check.text)
    seen = AuditEntry.objects.filter(
        model=check.model, object_pk=check.object_pk, action=AuditEntry.Action.EVENT,
        changes__event="integrity_failure", changes__code=check.code,
        changes__actual=check.actual).exists()
    if not seen:
        audit_event(obj, "integrity_failure", code=check.code, expected=check.expected,
                    actual=check.actual, text=check.text)
