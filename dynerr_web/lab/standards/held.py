"""A DCC upload held between the two steps of an import at several points.

A calibration DCC that states several angle results is refused (``dcc_ambiguous``) with the
list of results; the page then asks which one the bench uses. The uploaded bytes are held in
the cache (the one every process shares) for :data:`HOLD_SECONDS`, under the user and the
bytes' SHA-256, so the standards officer picks the result without choosing the file again.
Nothing is recorded until the second step, which imports the held bytes exactly as uploaded
(their SHA-256 is checked on the way out): the import itself, its checks and its refusals are
the service's (``services.standard_calibration_import_dcc``).
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass

from django.core.cache import cache
from django.core.files.uploadedfile import SimpleUploadedFile, UploadedFile

__all__ = ["HOLD_SECONDS", "HeldUpload", "held_upload", "hold_upload"]

HOLD_SECONDS = 3600
_SHA256 = re.compile(r"^[0-9a-f]{64}$")


@dataclass(frozen=True)
class HeldUpload:
    """A held upload: its file name, bytes and SHA-256."""

    name: str
    data: bytes
    sha256: str

    def as_upload(self) -> UploadedFile:
        return SimpleUploadedFile(self.name, self.data, content_type="application/xml")


def _key(user, sha256: str) -> str:
    return f"dynerr:dcc-held:{user.pk}:{sha256}"


def hold_upload(user, upload: UploadedFile) -> HeldUpload:
    """Hold ``upload``'s bytes for ``user``; the service has already read it (size limits)."""
    upload.seek(0)
    data = b"".join(upload.chunks())
    held = HeldUpload(upload.name or "dcc.xml", data, hashlib.sha256(data).hexdigest())
    cache.set(_key(user, held.sha256), {"name": held.name, "data": data}, HOLD_SECONDS)
    return held


def held_upload(user, sha256: str) -> HeldUpload | None:
    """The upload ``user`` left held under ``sha256``; None when there is none (expired, held
    by another user, or its bytes no longer have that SHA-256)."""
    if not _SHA256.match(sha256 or ""):
        return None
    got = cache.get(_key(user, sha256))
    if not isinstance(got, dict) or hashlib.sha256(got["data"]).hexdigest() != sha256:
        return None
    return HeldUpload(got["name"], got["data"], sha256)
