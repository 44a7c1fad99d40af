"""Every API error names its stable code beside the message (core/api.py exception_handler).

The bodies clients already read keep their keys and messages; ``"errors"`` (per field) and
``"code"`` (a ``{"detail": ...}`` body) are added.
"""

from __future__ import annotations

import pytest

from tests.web import factories as F

pytestmark = pytest.mark.django_db


def _post_run(client, world, **extra):
    data = {
        "device": world["device"].serial,
        "bench": world["bench"].code,
        "program": world["program"].code,
        "method": "spectral",
        "log": F.simulated_csv(world["sim"]),
        **extra,
    }
    return client.post("/api/v1/bench-runs/", data, format="multipart")


def test_a_service_refusal_keeps_its_message_and_adds_its_code(world, clients):
    resp = _post_run(clients["qa_operator"], world, band_lo_hz=2.0, band_hi_hz=1.0)
    assert resp.status_code == 400, resp.content
    body = resp.json()
    assert body["params"] == ["The band must satisfy 0 ≤ f1 < f2."]  # as before
    assert body["errors"] == {
        "params": [{"message": "The band must satisfy 0 ≤ f1 < f2.", "code": "band_order"}]
    }


def test_a_reader_refusal_keeps_its_codes_key_and_is_coded_per_field(world, clients):
    bad = F.csv_bytes([[0.0, 1.0, 1.0], [0.05, 1.0, 1.1]]) + b"0.04,1.0,1.2\n"
    resp = _post_run(clients["qa_operator"], world, log=F.uploaded("backwards.csv", bad))
    assert resp.status_code == 400
    body = resp.json()
    assert body["codes"] == {"log": ["time_backwards"]}
    assert [e["code"] for e in body["errors"]["log"]] == ["time_backwards"]
    assert [e["message"] for e in body["errors"]["log"]] == body["log"]
    assert "codes" not in body["errors"]


def test_a_serializer_error_carries_drf_codes(world, clients):
    resp = clients["qa_operator"].post(
        "/api/v1/bench-runs/", {"method": "spectral"}, format="multipart"
    )
    assert resp.status_code == 400
    body = resp.json()
    assert body["device"] == ["This field is required."]
    assert body["errors"]["device"] == [{"message": "This field is required.", "code": "required"}]


def test_a_detail_body_adds_its_code(world, clients):
    missing = clients["qa_operator"].get("/api/v1/bench-runs/999999/")
    assert missing.status_code == 404
    assert missing.json()["code"] == "not_found" and missing.json()["detail"]
    anon = clients["anon"].get("/api/v1/bench-runs/")
    assert anon.status_code == 401
    assert anon.json()["code"] == "not_authenticated"
    denied = clients["none"].get("/api/v1/bench-runs/")
    assert denied.status_code == 403
    assert denied.json()["code"] == "permission_denied"
