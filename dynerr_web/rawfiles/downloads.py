"""The HTTP response serving a stored raw file after checking, and while hashing, its bytes.

Shared by the run pages (``/files/<id>/download/``), the certificate pages and the API. A
file whose stored bytes no longer hash to the recorded SHA-256 is never served
(:func:`~.services.raw_file_open` raises :class:`~.integrity.IntegrityFailure`); the pages
turn that into their 409 answer (``benchruns.downloads``).
"""

from __future__ import annotations

from django.http import StreamingHttpResponse
from django.utils.http import content_disposition_header

from .models import RawFile
from .services import raw_file_open

__all__ = ["raw_file_response"]


def raw_file_response(
    *, raw: RawFile, user, via: str, name: str | None = None
) -> StreamingHttpResponse:
    """The attachment response of ``raw`` (its bytes hashed again while streamed), named
    `name` (the name the run or trial it is downloaded from gave it, see
    :class:`~.models.RawFileLink`) or, without one, the name it was first stored under.

    Raises
    ------
    IntegrityFailure
        The stored bytes do not hash to ``raw.sha256`` (or the file is missing).
    """
    stream = raw_file_open(raw_file=raw, user=user, via=via)
    resp = StreamingHttpResponse(stream, content_type="application/octet-stream")
    resp["Content-Length"] = str(raw.size)
    # as an attachment Django always builds a header (None is only for a nameless inline)
    resp["Content-Disposition"] = (
        content_disposition_header(True, name or raw.original_name) or "attachment"
    )
    resp["X-Content-SHA256"] = raw.sha256
    return resp
