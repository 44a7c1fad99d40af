"""Keyed MACs of stored content hashes (results, raw files, certificates).

A content hash (``AnalysisResult.content_sha256``, ``RawFile.sha256``, a certificate's
``record_sha256``) proves a row unchanged only against whoever cannot recompute it — and
anyone who can write the table can. So beside each hash the row carries
``content_mac = HMAC-SHA256(K, "dynerr-content-mac/1:<kind>:<part>:…")``, where ``K`` is
derived from ``settings.AUDIT_HMAC_KEY`` (the audit chain's key, which the database never
holds): ``K = HMAC-SHA256(AUDIT_HMAC_KEY, "dynerr-content-mac-key/1")``. Whoever rewrites
a row and recomputes its plain hash without the key leaves a MAC that does not match; the
integrity checks (``rawfiles.integrity``, ``benchruns.integrity``, the certificate
verification) refuse it.

The parts bind the MAC to its row's identity where it is known before the row is written
(a result's run, a raw file's size, a certificate's number), so a MAC cannot be copied from
one row to another with other content.
"""

from __future__ import annotations

import hashlib
import hmac

from django.conf import settings

__all__ = ["content_mac", "content_mac_ok"]

_PREFIX = "dynerr-content-mac/1:"


def _key(key: str | bytes | None) -> bytes:
    base = settings.AUDIT_HMAC_KEY if key is None else key
    if isinstance(base, str):
        base = base.encode()
    return hmac.new(base, b"dynerr-content-mac-key/1", hashlib.sha256).digest()


def content_mac(kind: str, *parts: object, key: str | bytes | None = None) -> str:
    """``HMAC-SHA256(K, "dynerr-content-mac/1:" + kind + ":" + ":".join(parts))``, hex.

    Parameters
    ----------
    kind : str
        What is MAC'd (``benchruns.analysisresult``, ``benchruns.rawfile``,
        ``certificates.certificate``).
    *parts : object
        The hash and the row's identity, each written with ``str()``.
    key : str or bytes, optional
        The base key (default ``settings.AUDIT_HMAC_KEY``).
    """
    text = _PREFIX + ":".join([kind, *(str(p) for p in parts)])
    return hmac.new(_key(key), text.encode(), hashlib.sha256).hexdigest()


def content_mac_ok(mac: str, kind: str, *parts: object, key: str | bytes | None = None) -> bool:
    """Whether ``mac`` is the MAC of ``parts`` (an empty MAC never is)."""
    return bool(mac) and hmac.compare_digest(content_mac(kind, *parts, key=key), mac)
