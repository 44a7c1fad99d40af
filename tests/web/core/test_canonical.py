"""One canonical JSON (dynerr_web.core.canonical): byte for byte what each stored hash was
made with, so results' content_sha256, certificate record hashes, the audit chain, webhook
signatures and idempotency fingerprints keep reproducing."""

from __future__ import annotations

import datetime as dt
import decimal
import hashlib
import json
import math
import uuid

import pytest

from dynerr_web.core import canonical
from dynerr_web.core.canonical import canonical_json, sha256_of

PAYLOADS = [
    {"b": 1, "a": [3, 2, 1], "z": None, "t": True},
    {"name": "Гирокомпас ГК-2 № 17 — ±0,5°", "unit": "°", "emoji": "\U0001f6a2"},
    {
        "sigma_deg": 0.1 + 0.2,
        "tiny": 5e-324,
        "big": 1.7976931348623157e308,
        "neg": -0.0,
        "int": 10**20,
        "exp": 1e-7,
    },
    {"outer": {"inner": {"deep": [{"y": 2, "x": 1}, {"b": [1.5, {"a": "é"}]}]}}, "k": {}},
    [{"at": "2026-12-21T16:55:47+00:00"}, "tab\tnew\nline", 'quote"back\\slash', "\u2028"],
]
WITH_OBJECTS = [
    {
        "at": dt.datetime(2026, 12, 21, 16, 55, 47, 123456, tzinfo=dt.UTC),
        "on": dt.date(2026, 1, 2),
        "amount": decimal.Decimal("1.10"),
        "id": uuid.UUID("12345678-1234-5678-1234-567812345678"),
        "who": "Пётр",
    },
    [dt.datetime(2020, 2, 29, 0, 0), {"nested": {"when": dt.time(12, 30)}}],
]


def _old_result(payload) -> str:  # benchruns.services.canonical_sha256 before
    body = json.dumps(payload, sort_keys=True, separators=(",", ":"), allow_nan=False, default=str)
    return hashlib.sha256(body.encode()).hexdigest()


def _old_record(payload) -> str:  # certificates.services._canonical before
    return json.dumps(
        payload, sort_keys=True, separators=(",", ":"), ensure_ascii=False, default=str
    )


def _old_webhook(payload) -> bytes:  # notifications.delivery.body_of before
    return json.dumps(payload, sort_keys=True, separators=(",", ":"), ensure_ascii=False).encode()


def _old_audit_link(prev: str, payload) -> str:  # core.models.AuditEntry.hash_of before
    body = json.dumps(payload, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256((prev + body).encode()).hexdigest()


def _old_plain(payload) -> str:  # parsecache.cache_key, core.audit._head_signature before
    return json.dumps(payload, sort_keys=True, separators=(",", ":"))


@pytest.mark.parametrize("payload", PAYLOADS + WITH_OBJECTS)
def test_the_presets_with_a_str_fallback_give_the_old_bytes(payload):
    assert sha256_of(payload, **canonical.RESULT) == _old_result(payload)
    assert canonical_json(payload, **canonical.RECORD).decode() == _old_record(payload)
    assert canonical_json(payload, **canonical.RECORD) == _old_record(payload).encode("utf-8")
    from dynerr_web.core.models import AuditEntry

    prev = "0" * 64
    assert AuditEntry.hash_of(prev, payload) == _old_audit_link(prev, payload)
    from dynerr_web.core.idempotency import fingerprint

    parts = ("bench_run", 7, payload)
    old = hashlib.sha256(
        json.dumps(parts, sort_keys=True, separators=(",", ":"), default=str).encode()
    ).hexdigest()
    assert fingerprint(*parts) == old


@pytest.mark.parametrize("payload", PAYLOADS)
def test_the_presets_without_a_fallback_give_the_old_bytes(payload):
    from dynerr_web.insight.notifications.delivery import body_of

    if isinstance(payload, dict):
        assert body_of(payload) == _old_webhook(payload)
    assert canonical_json(payload, **canonical.WEBHOOK) == _old_webhook(payload)
    assert canonical_json(payload) == _old_plain(payload).encode()
    assert sha256_of(payload) == hashlib.sha256(_old_plain(payload).encode()).hexdigest()


def test_non_ascii_is_escaped_unless_asked_for_as_utf8():
    assert canonical_json({"u": "°"}) == b'{"u":"\\u00b0"}'
    assert canonical_json({"u": "°"}, ensure_ascii=False) == '{"u":"°"}'.encode()


def test_the_result_preset_refuses_non_finite_numbers_as_before():
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(ValueError):
            _old_result({"x": bad})
        with pytest.raises(ValueError):
            sha256_of({"x": bad}, **canonical.RESULT)
    # the other presets write NaN as before
    assert (
        canonical_json({"x": math.nan}, **canonical.RECORD) == _old_record({"x": math.nan}).encode()
    )


def test_objects_json_cannot_hold_are_refused_without_a_fallback():
    with pytest.raises(TypeError):
        canonical_json({"at": dt.date(2026, 1, 1)}, **canonical.WEBHOOK)
    assert canonical_json({"at": dt.date(2026, 1, 1)}, **canonical.AUDIT) == b'{"at":"2026-01-01"}'


def test_the_result_hash_of_the_services_uses_it():
    from dynerr_web.testing.benchruns.services import canonical_sha256

    for payload in PAYLOADS + WITH_OBJECTS:
        assert canonical_sha256(payload) == _old_result(payload)
