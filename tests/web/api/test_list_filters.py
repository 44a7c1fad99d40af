"""Every list filter of the API is validated: a bad value is a 400 naming it, a good one filters.

Truth: the world fixture holds exactly one run, device, program… so a filter on its id gives one
row and a filter on another id gives none; a bad value must name the parameter in the 400.
"""

from __future__ import annotations

import pytest

from dynerr_web.core import roles
from tests.web import factories as F

# (endpoint, parameter, bad value) — each of these was a 500 before the filters were validated.
BAD = [
    ("/api/v1/bench-runs/", "device", "abc"),
    ("/api/v1/bench-runs/", "tested_from", "notadate"),
    ("/api/v1/bench-runs/", "tested_to", "2025-13-40"),
    ("/api/v1/bench-runs/", "bench", "1.5"),
    ("/api/v1/bench-runs/", "status", "exploded"),
    ("/api/v1/bench-runs/", "motion_valid", "perhaps"),
    ("/api/v1/bench-runs/", "operator", "99999999999999999999999"),
    ("/api/v1/deterministic-series/", "device", "abc"),
    ("/api/v1/certificates/", "run", "x"),
    ("/api/v1/certificates/", "year", "MMXXV"),
    ("/api/v1/certificates/", "issued_from", "yesterday"),
    ("/api/v1/certificates/", "state", "lost"),
    ("/api/v1/tolerances/", "device_model", "x"),
    ("/api/v1/tolerances/", "active", "maybe"),
    ("/api/v1/programs/", "profile", "x"),
    ("/api/v1/programs/", "axis", "sideways"),
    ("/api/v1/sea-trials/", "device", "x"),
    ("/api/v1/sea-trials/", "status", "x"),
    ("/api/v1/profiles/", "source", "dream"),
    ("/api/v1/benches/", "axis", "sideways"),
    ("/api/v1/devices/", "device_model", "abc"),
    ("/api/v1/devices/", "batch", "-3"),
    ("/api/v1/device-models/", "device_type", "abc"),
    ("/api/v1/batches/", "device_model", "abc"),
    ("/api/v1/audit-entries/", "object_pk", "x" * 65),
]


@pytest.mark.parametrize(("url", "param", "value"), BAD)
def test_a_bad_filter_value_is_a_400_naming_the_parameter(clients, world, url, param, value):
    client = clients[roles.ADMIN]
    r = client.get(url, {param: value})
    assert r.status_code == 400, r.content
    assert param in r.json()


def test_a_nul_character_in_a_text_filter_is_a_400(clients, world):
    r = clients[roles.ADMIN].get("/api/v1/bench-runs/", {"q": "a\x00b"})
    assert r.status_code == 400
    assert "q" in r.json()


def test_an_empty_filter_value_means_no_filter(clients, world):
    # An HTML form sends every field, empty ones as "": the single run is still listed.
    r = clients[roles.ADMIN].get("/api/v1/bench-runs/", {"device": "", "tested_from": ""})
    assert r.status_code == 200
    assert r.json()["count"] == 1


@pytest.mark.parametrize(
    ("url", "param", "key"),
    [
        ("/api/v1/bench-runs/", "device", "device"),
        ("/api/v1/bench-runs/", "bench", "bench"),
        ("/api/v1/bench-runs/", "program", "program"),
        ("/api/v1/bench-runs/", "device_model", "model"),
        ("/api/v1/programs/", "profile", "profile"),
        ("/api/v1/programs/", "bench", "bench"),
        ("/api/v1/devices/", "device_model", "model"),
        ("/api/v1/devices/", "batch", "batch"),
        ("/api/v1/sea-trials/", "device_model", "model"),
    ],
)
def test_a_valid_id_filter_keeps_its_rows_and_another_id_none(clients, world, url, param, key):
    client = clients[roles.ADMIN]
    mine = client.get(url, {param: world[key].pk})
    other = client.get(url, {param: world[key].pk + 1000})
    assert (mine.status_code, other.status_code) == (200, 200)
    assert mine.json()["count"] == 1
    assert other.json()["count"] == 0


def test_date_filters_bracket_the_run(clients, world):
    client = clients[roles.ADMIN]
    day = world["run"].tested_at.date()
    inside = client.get(
        "/api/v1/bench-runs/", {"tested_from": day.isoformat(), "tested_to": day.isoformat()}
    )
    after = client.get(
        "/api/v1/bench-runs/", {"tested_from": day.replace(year=day.year + 1).isoformat()}
    )
    assert inside.json()["count"] == 1
    assert after.json()["count"] == 0


def test_the_filters_are_documented_as_typed_query_parameters(clients):
    schema = clients[roles.ADMIN].get("/api/schema/", {"format": "json"}).json()
    params = {
        p["name"]: p["schema"] for p in schema["paths"]["/api/v1/bench-runs/"]["get"]["parameters"]
    }
    assert params["device"]["type"] == "integer"
    assert params["tested_from"] == {"type": "string", "format": "date"}
    assert set(params["status"]["enum"]) == {"queued", "running", "done", "failed"}


@pytest.mark.django_db
def test_the_tolerances_page_says_a_bad_filter_was_not_applied(client):
    client.force_login(F.make_user(role=roles.QA_LEAD))
    F.make_tolerance(device_model=F.make_device_model(), profile=F.make_profile())
    r = client.get("/tolerances/", {"device_model": "x", "active": "true"})
    assert r.status_code == 200
    text = r.content.decode()
    assert "device_model=x" in text
    assert r.context["page_obj"].paginator.count == 1  # the good filter (active) still applies
