"""Canonical JSON: the one definition of the bytes that are hashed, signed or compared.

``canonical_json(obj)`` is ``json.dumps(obj, sort_keys=True, separators=(",", ":"))`` encoded
as UTF-8. The hashes stored so far were made with different ``json.dumps`` options, and a
stored hash must keep reproducing, so each departure from :mod:`json`'s defaults is a named
argument, and the presets below name what each hash was made with:

* :data:`RESULT` — an analysis result's ``content_sha256``: ASCII escapes, NaN refused,
  ``str`` for other types;
* :data:`RECORD` — a certificate's record and figures hashes: UTF-8 text, ``str`` fallback;
* :data:`WEBHOOK` — a webhook body (the signed bytes): UTF-8 text;
* :data:`AUDIT` — the audit chain's links and idempotency fingerprints: ASCII, ``str``
  fallback;
* no options — the parsed-log cache key and the audit head's MAC.

``analysis/program.py`` keeps its own ``json.dumps(..., sort_keys=True)`` for a bench
program's id (``analysis`` imports no Django, so not this module); its default separators
are part of the ids already printed.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from typing import Any

__all__ = ["AUDIT", "RECORD", "RESULT", "WEBHOOK", "canonical_json", "sha256_of"]

#: An analysis result's ``content_sha256``: non-finite numbers refused, unknown types as str.
RESULT: dict[str, Any] = {"allow_nan": False, "default": str}
#: A certificate's ``record_sha256`` and figures hash: non-ASCII kept as UTF-8.
RECORD: dict[str, Any] = {"ensure_ascii": False, "default": str}
#: A webhook delivery's body, the bytes that are signed and sent.
WEBHOOK: dict[str, Any] = {"ensure_ascii": False}
#: The audit chain's links and idempotency fingerprints: dates and decimals as str.
AUDIT: dict[str, Any] = {"default": str}


def canonical_json(
    obj: Any,
    *,
    ensure_ascii: bool = True,
    allow_nan: bool = True,
    default: Callable[[Any], Any] | None = None,
) -> bytes:
    """Sorted keys, no spaces, UTF-8.

    Parameters
    ----------
    obj
        Anything :func:`json.dumps` takes.
    ensure_ascii
        True: non-ASCII characters as ``\\u`` escapes (σ as ``\\u03c3``); False: as UTF-8 bytes.
    allow_nan
        False: NaN and ±inf raise ``ValueError`` instead of writing non-JSON ``NaN``.
    default
        Called for objects JSON cannot represent (``str`` turns datetimes into text);
        None raises ``TypeError`` for them.
    """
    text = json.dumps(
        obj,
        sort_keys=True,
        separators=(",", ":"),
        ensure_ascii=ensure_ascii,
        allow_nan=allow_nan,
        default=default,
    )
    return text.encode()


def sha256_of(obj: Any, **options: Any) -> str:
    """SHA-256 (hex) of :func:`canonical_json` of ``obj`` with the same options."""
    return hashlib.sha256(canonical_json(obj, **options)).hexdigest()
