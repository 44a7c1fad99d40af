"""Checking that what certificates rest on is still what was written: results and raw files.

The raw files' half (their hash over the stored bytes, :class:`VerifiedStream`, the check
type) is :mod:`dynerr_web.rawfiles.integrity`; this module checks the analysis results and a
run as a whole.

The database triggers (``dbguard.py``) refuse UPDATE and DELETE of raw-file and result rows,
but whoever can drop a trigger, or write the storage, can still change them. So every time a
result is shown or certified, and every time a raw file is shown, downloaded or certified,
its hash is recomputed:

* an :class:`~.models.AnalysisResult`'s ``content_sha256`` is the SHA-256 of the canonical
  JSON of ``{analysis_version, params, summary, curves, motion_check}``
  (:data:`dynerr_web.core.canonical.RESULT`); its scalar columns (σ, mean, interval…) and the
  run's denormalised σ and mean must equal the values in ``summary``; and ``content_mac``
  must be the HMAC of the run and that hash under a key the database never holds
  (:mod:`dynerr_web.core.contentmac`), so a row rewritten with a recomputed plain hash is
  caught (``result_mac_mismatch``);
* a raw file's ``sha256`` is recomputed over the stored bytes (a download hashes the stream
  it serves, :class:`~dynerr_web.rawfiles.integrity.VerifiedStream`).

A mismatch is never corrected: it is reported (an ``IntegrityCheck``, with a ``code``), the
page and the API show it as an error, certifying is refused, and an ``integrity_failure``
event goes into the audit trail (once per object and wrong hash, so reloading a page does not
flood the trail).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, cast

from django.utils.translation import gettext as _

from dynerr_web.core import canonical
from dynerr_web.core.canonical import sha256_of
from dynerr_web.core.contentmac import content_mac_ok
from dynerr_web.rawfiles.integrity import (
    MESSAGES,
    IntegrityCheck,
    audit_failure,
    check_raw_file,
)

from .models import AnalysisResult, BenchRun
from .summary import ResultSummary

if TYPE_CHECKING:
    from django.db.models import QuerySet

    from dynerr_web.rawfiles.models import RawFile

__all__ = [
    "RESULT_HASH_MISMATCH",
    "RESULT_MAC_MISMATCH",
    "RESULT_VALUES_MISMATCH",
    "check_result",
    "check_run",
    "result_content_sha256",
]

RESULT_HASH_MISMATCH = "result_hash_mismatch"
RESULT_VALUES_MISMATCH = "result_values_mismatch"
RESULT_MAC_MISMATCH = "result_mac_mismatch"

# Result column -> attribute of its ResultSummary it was copied from (Evaluation.to_dict()).
_RESULT_COLUMNS = {
    "sigma_deg": "sigma_deg",
    "mean_deg": "mean_deg",
    "rms_deg": "rms_deg",
    "sigma_time_deg": "sigma_time_deg",
    "dof": "dof",
    "n": "n",
    "fs_hz": "fs_hz",
    "duration_s": "duration_s",
}
_REL = 1e-12  # float64 round trip through JSON and the database is exact; this is slack


def _result_changed(check: IntegrityCheck) -> str:
    return _(
        "Analysis result %(pk)s was changed after it was written: its content "
        "hashes to %(actual)s, not to the recorded %(expected)s. Do not use "
        "or certify it; tell the quality manager."
    ) % {"pk": check.object_pk, "actual": check.actual, "expected": check.expected}


def _result_values_changed(check: IntegrityCheck) -> str:
    return _(
        "Analysis result %(pk)s was changed after it was written: %(what)s no "
        "longer equal the values its hash covers. Do not use or certify it; "
        "tell the quality manager."
    ) % {"pk": check.object_pk, "what": check.actual}


def _result_mac_changed(check: IntegrityCheck) -> str:
    return _(
        "Analysis result %(pk)s was changed after it was written: its content hash "
        "%(expected)s does not carry the lab's key (the row was rewritten with a "
        "recomputed hash). Do not use or certify it; tell the quality manager."
    ) % {"pk": check.object_pk, "expected": check.expected}


MESSAGES[RESULT_HASH_MISMATCH] = _result_changed
MESSAGES[RESULT_MAC_MISMATCH] = _result_mac_changed
MESSAGES[RESULT_VALUES_MISMATCH] = _result_values_changed


def result_content_sha256(result: AnalysisResult) -> str:
    """The SHA-256 :func:`~.services.bench_run_analyse` records, recomputed from the row."""
    return sha256_of(
        {
            "analysis_version": result.analysis_version,
            "params": result.params,
            "summary": result.summary,
            "curves": result.curves,
            "motion_check": result.motion_check,
        },
        **canonical.RESULT,
    )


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
    summary = ResultSummary.of(result)  # a summary that is no dict reads as empty
    bad = [
        col
        for col, key in _RESULT_COLUMNS.items()
        if summary.stated(key) and _differs(getattr(result, col), getattr(summary, key))
    ]
    ci = summary.sigma_ci95_deg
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


def check_result(
    result: AnalysisResult, *, run: BenchRun | None = None, audit: bool = True
) -> IntegrityCheck:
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
            False,
            RESULT_HASH_MISMATCH,
            "benchruns.analysisresult",
            pk,
            expected=result.content_sha256,
            actual=actual,
            text=f"analysis result {pk} (run {result.run_id}) hashes to {actual}, not to the "
            f"recorded {result.content_sha256}",
        )
    elif not content_mac_ok(
        result.content_mac, AnalysisResult.MAC_KIND, f"run={result.run_id}", result.content_sha256
    ):
        check = IntegrityCheck(
            False,
            RESULT_MAC_MISMATCH,
            "benchruns.analysisresult",
            pk,
            expected=result.content_sha256,
            actual=result.content_mac or "(no MAC)",
            text=f"analysis result {pk} (run {result.run_id}): its content hash "
            f"{result.content_sha256} does not match its MAC (rewritten without the key)",
        )
    else:
        bad = _result_values_differ(result, run)
        if not bad:
            return IntegrityCheck(
                True, "ok", "benchruns.analysisresult", pk, expected=actual, actual=actual
            )
        check = IntegrityCheck(
            False,
            RESULT_VALUES_MISMATCH,
            "benchruns.analysisresult",
            pk,
            expected=result.content_sha256,
            actual=", ".join(bad),
            text=f"analysis result {pk} (run {result.run_id}): {', '.join(bad)} differ from "
            "the summary its hash covers",
        )
    if audit:
        audit_failure(result, check)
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
    # django-stubs leave the rows of a many-to-many with a ``through`` named by string untyped
    raws = cast("QuerySet[RawFile]", run.raw_files.all())
    out.extend(check_raw_file(raw, audit=audit) for raw in raws)
    return [c for c in out if not c.ok]
