"""HTTP responses serving a stored raw file after checking, and while hashing, its bytes.

Shared by the run pages (``/files/<id>/download/``), the certificate pages and the API. A
file whose stored bytes no longer hash to the recorded SHA-256 is never served: the page
answers 409 with the reason, the API 409 with ``{"code": "raw_file_hash_mismatch", …}``, and
the failure is in the audit trail (:mod:`.integrity`).
"""

from __future__ import annotations

from django.http import Http404, JsonResponse, StreamingHttpResponse
from django.shortcuts import render
from django.utils.http import content_disposition_header
from django.utils.translation import gettext as _

from . import services
from .integrity import RAW_FILE_MISSING, IntegrityCheck, IntegrityFailure
from .models import RawFile

__all__ = ["integrity_error_json", "integrity_error_page", "raw_file_response"]


def raw_file_response(*, raw: RawFile, user, via: str) -> StreamingHttpResponse:
    """The attachment response of ``raw`` (its bytes hashed again while streamed).

    Raises
    ------
    IntegrityFailure
        The stored bytes do not hash to ``raw.sha256`` (or the file is missing).
    """
    stream = services.raw_file_open(raw_file=raw, user=user, via=via)
    resp = StreamingHttpResponse(stream, content_type="application/octet-stream")
    resp["Content-Length"] = str(raw.size)
    resp["Content-Disposition"] = content_disposition_header(True, raw.original_name)
    resp["X-Content-SHA256"] = raw.sha256
    return resp


def integrity_error_page(request, checks: list[IntegrityCheck]):
    """The page of a refused download (409; 404 when the file is gone from storage)."""
    missing = all(c.code == RAW_FILE_MISSING for c in checks)
    if missing and checks:
        raise Http404(_("The stored file is missing."))
    return render(request, "benchruns/integrity_error.html",
                  {"checks": [{"code": c.code, "message": c.message()} for c in checks]},
                  status=409)


def integrity_error_json(failed: IntegrityFailure | list[IntegrityCheck]) -> JsonResponse:
    """The API's answer to a failed check: 409 with a ``code`` a client can branch on.

    ``{"code": <first failure's code>, "detail": <sentence>, "failures": [{"code", "model",
    "id", "expected_sha256", "actual", "detail"}, ...]}``; 404 when a raw file is missing.
    """
    checks = [failed.check] if isinstance(failed, IntegrityFailure) else list(failed)
    first = checks[0]
    status = 404 if all(c.code == RAW_FILE_MISSING for c in checks) else 409
    return JsonResponse({
        "code": first.code, "detail": " ".join(c.message() for c in checks),
        "failures": [{"code": c.code, "model": c.model, "id": c.object_pk,
                      "expected_sha256": c.expected, "actual": c.actual,
                      "detail": c.message()} for c in checks]}, status=status)
