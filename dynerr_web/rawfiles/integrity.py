"""Checking that a stored raw file is still what was uploaded: its bytes against its SHA-256.

The database triggers (``benchruns/dbguard.py``) refuse UPDATE and DELETE of raw-file rows,
but whoever can write the storage can still change a file. So every time a raw file is shown,
downloaded or certified its ``sha256`` is recomputed over the stored bytes
(:func:`check_raw_file`), and a download hashes the stream it serves (:class:`VerifiedStream`).
Whoever can also drop the triggers could rewrite the recorded ``sha256`` to match: the row's
``content_mac`` (an HMAC of ``sha256`` and ``size`` under a key the database never holds,
:mod:`dynerr_web.core.contentmac`) is checked first (``raw_file_mac_mismatch``).

A mismatch is never corrected: it is reported (:class:`IntegrityCheck`, with a ``code``), the
page and the API show it as an error, certifying is refused, and an ``integrity_failure``
event goes into the audit trail (once per object and wrong hash, so reloading a page does not
flood the trail). The same check type carries the analysis results' checks
(``benchruns.integrity``, which adds their messages to :data:`MESSAGES`).
"""

from __future__ import annotations

import hashlib
import logging
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass

from django.core.exceptions import ValidationError
from django.utils.translation import gettext as _

from dynerr_web.core.audit import audit_event
from dynerr_web.core.contentmac import content_mac_ok
from dynerr_web.core.models import AuditEntry

from .models import RawFile

__all__ = [
    "CHUNK",
    "MESSAGES",
    "RAW_FILE_HASH_MISMATCH",
    "RAW_FILE_MAC_MISMATCH",
    "RAW_FILE_MISSING",
    "IntegrityCheck",
    "IntegrityFailure",
    "VerifiedStream",
    "audit_failure",
    "check_raw_file",
    "file_sha256",
]

log = logging.getLogger(__name__)

CHUNK = 1024 * 1024
RAW_FILE_HASH_MISMATCH = "raw_file_hash_mismatch"
RAW_FILE_MISSING = "raw_file_missing"
RAW_FILE_MAC_MISMATCH = "raw_file_mac_mismatch"
_MODEL = RawFile.audit_label  # "benchruns.rawfile", as the checks have always named it


@dataclass(frozen=True)
class IntegrityCheck:
    """The outcome of recomputing one hash.

    Attributes
    ----------
    ok : bool
    code : str
        ``ok``, ``raw_file_hash_mismatch``, ``raw_file_missing``, or a result check's code
        (``result_hash_mismatch``, ``result_values_mismatch``: ``benchruns.integrity``).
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
        return MESSAGES.get(self.code, _raw_file_changed)(self)


def _raw_file_missing(check: IntegrityCheck) -> str:
    return _("Raw file %(pk)s is missing from storage (expected SHA-256 %(expected)s).") % {
        "pk": check.object_pk,
        "expected": check.expected,
    }


def _raw_file_changed(check: IntegrityCheck) -> str:
    return _(
        "Raw file %(pk)s was changed in storage: its bytes hash to %(actual)s, not to "
        "the recorded %(expected)s. It is not served; tell the quality manager."
    ) % {"pk": check.object_pk, "actual": check.actual, "expected": check.expected}


def _raw_file_mac_changed(check: IntegrityCheck) -> str:
    return _(
        "Raw file %(pk)s was changed in the database: its recorded SHA-256 %(expected)s "
        "does not carry the lab's key (the record was rewritten with a recomputed "
        "hash). It is not served; tell the quality manager."
    ) % {"pk": check.object_pk, "expected": check.expected}


#: A failed check's code -> the sentence naming it in the current language. The apps whose
#: rows are checked add their codes (``benchruns.integrity`` adds the results').
MESSAGES: dict[str, Callable[[IntegrityCheck], str]] = {
    RAW_FILE_MISSING: _raw_file_missing,
    RAW_FILE_HASH_MISMATCH: _raw_file_changed,
    RAW_FILE_MAC_MISMATCH: _raw_file_mac_changed,
}


class IntegrityFailure(ValidationError):
    """A stored result or raw file fails its hash (``code`` is the check's code)."""

    def __init__(self, check: IntegrityCheck):
        self.check = check
        super().__init__(check.message(), code=check.code)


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
    """Check a stored raw file's record against its MAC (``core.contentmac``), then
    recompute its SHA-256 over its bytes in storage."""
    pk = str(raw.pk)
    if not content_mac_ok(raw.content_mac, raw.audit_label, raw.sha256, f"size={raw.size}"):
        check = IntegrityCheck(
            False,
            RAW_FILE_MAC_MISMATCH,
            _MODEL,
            pk,
            expected=raw.sha256,
            actual=raw.content_mac or "(no MAC)",
            text=f"raw file {pk} ({raw.file.name}): its recorded SHA-256 {raw.sha256} and "
            f"size {raw.size} do not match its MAC (rewritten without the key)",
        )
        if audit:
            audit_failure(raw, check)
        return check
    try:
        with raw.file.open("rb") as fh:
            actual, size = file_sha256(fh)
    except (FileNotFoundError, OSError, ValueError) as exc:
        check = IntegrityCheck(
            False,
            RAW_FILE_MISSING,
            _MODEL,
            pk,
            expected=raw.sha256,
            actual="",
            text=f"raw file {pk} ({raw.file.name}) cannot be read: {exc}",
        )
    else:
        if actual == raw.sha256 and size == raw.size:
            return IntegrityCheck(True, "ok", _MODEL, pk, expected=raw.sha256, actual=actual)
        check = IntegrityCheck(
            False,
            RAW_FILE_HASH_MISMATCH,
            _MODEL,
            pk,
            expected=raw.sha256,
            actual=actual,
            text=f"raw file {pk} ({raw.file.name}) hashes to {actual} "
            f"({size} bytes), not to the recorded {raw.sha256} "
            f"({raw.size} bytes)",
        )
    if audit:
        audit_failure(raw, check)
    return check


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
            check = IntegrityCheck(
                False,
                RAW_FILE_HASH_MISMATCH,
                _MODEL,
                str(self.raw.pk),
                expected=self.raw.sha256,
                actual=actual,
                text=f"raw file {self.raw.pk} changed while it was served: "
                f"{actual} ({self.size} bytes) sent, {self.raw.sha256} "
                "recorded",
            )
            log.error("%s", check.text)
            audit_failure(self.raw, check)
            raise IntegrityFailure(check)

    def close(self) -> None:
        self.fh.close()


def audit_failure(obj, check: IntegrityCheck) -> None:
    """Log a failed check and record it in the audit trail, once per object, code and hash."""
    log.error("integrity failure: %s", check.text)
    seen = AuditEntry.objects.filter(
        model=check.model,
        object_pk=check.object_pk,
        action=AuditEntry.Action.EVENT,
        changes__event="integrity_failure",
        changes__code=check.code,
        changes__actual=check.actual,
    ).exists()
    if not seen:
        audit_event(
            obj,
            "integrity_failure",
            code=check.code,
            expected=check.expected,
            actual=check.actual,
            text=check.text,
        )
