"""The answers to a failed integrity check of a raw file or result (pages and API).

The download itself is :func:`dynerr_web.rawfiles.downloads.raw_file_response`. A file whose
stored bytes no longer hash to the recorded SHA-256 is never served: the page answers 409 with
the reason, the API 409 with ``{"code": "raw_file_hash_mismatch", …}``, and the failure is in
the audit trail (:mod:`dynerr_web.rawfiles.integrity`).
"""

from __future__ import annotations

from django.http import Http404, JsonResponse
from django.shortcuts import render
from django.utils.translation import gettext as _

from dynerr_web.rawfiles.integrity import RAW_FILE_MISSING, IntegrityCheck, IntegrityFailure

__all__ = ["integrity_error_json", "integrity_error_page", "integrity_error_payload"]


def integrity_error_page(request, checks: list[IntegrityCheck]):
    """The page of a refused download (409; 404 when the file is gone from storage)."""
    missing = all(c.code == RAW_FILE_MISSING for c in checks)
    if missing and checks:
        raise Http404(_("The stored file is missing."))
    return render(
        request,
        "benchruns/integrity_error.html",
        {"checks": [{"code": c.code, "message": c.message()} for c in checks]},
        status=409,
    )


def integrity_error_payload(failed: IntegrityFailure | list[IntegrityCheck]) -> tuple[dict, int]:
    """The API's answer to a failed check as ``(body, status)``: 409 with a ``code`` a client
    can branch on.

    ``{"code": <first failure's code>, "detail": <sentence>, "failures": [{"code", "model",
    "id", "expected_sha256", "actual", "detail"}, ...]}``; 404 when a raw file is missing.
    """
    checks = [failed.check] if isinstance(failed, IntegrityFailure) else list(failed)
    first = checks[0]
    status = 404 if all(c.code == RAW_FILE_MISSING for c in checks) else 409
    body = {
        "code": first.code,
        "detail": " ".join(c.message() for c in checks),
        "failures": [
            {
                "code": c.code,
                "model": c.model,
                "id": c.object_pk,
                "expected_sha256": c.expected,
                "actual": c.actual,
                "detail": c.message(),
            }
            for c in checks
        ],
    }
    return body, status


def integrity_error_json(failed: IntegrityFailure | list[IntegrityCheck]) -> JsonResponse:
    """:func:`integrity_error_payload` as a JSON response."""
    body, status = integrity_error_payload(failed)
    return JsonResponse(body, status=status)
