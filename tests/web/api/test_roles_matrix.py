"""Each role on each endpoint: the roles declared are let in, every other one gets 403.

Writes are sent with an empty body: a role that is let in gets 400 (validation), one that is
not gets 403 before any validation, so the matrix never creates anything.
"""

from __future__ import annotations

import pytest

from dynerr_web.core.roles import ALL_ROLES, EVERYONE, LEADS, QA
from dynerr_web.testing.benchruns.api import RAW_FILE_READERS

AUDIT_READERS = ("qa_lead", "auditor", "admin")  # the lead reads the trail too (issue 17)

# (method, url template, roles let in)
MATRIX = [
    ("get", "/api/v1/me/", EVERYONE),
    ("get", "/api/v1/audit-entries/", AUDIT_READERS),
    ("get", "/api/v1/device-types/", EVERYONE),
    ("post", "/api/v1/device-types/", LEADS),
    ("get", "/api/v1/device-types/{type}/", EVERYONE),
    ("get", "/api/v1/device-models/", EVERYONE),
    ("post", "/api/v1/device-models/", LEADS),
    ("get", "/api/v1/device-models/{model}/", EVERYONE),
    ("get", "/api/v1/batches/", EVERYONE),
    ("post", "/api/v1/batches/", LEADS),
    ("get", "/api/v1/batches/{batch}/", EVERYONE),
    ("get", "/api/v1/devices/", EVERYONE),
    ("post", "/api/v1/devices/", LEADS),
    ("get", "/api/v1/devices/{device}/", EVERYONE),
    ("patch", "/api/v1/devices/{device}/", LEADS),
    ("get", "/api/v1/benches/", EVERYONE),
    ("post", "/api/v1/benches/", LEADS),
    ("get", "/api/v1/benches/{bench}/", EVERYONE),
    ("patch", "/api/v1/benches/{bench}/", LEADS),
    ("get", "/api/v1/profiles/", EVERYONE),
    ("post", "/api/v1/profiles/", LEADS),
    ("get", "/api/v1/profiles/{profile}/", EVERYONE),
    ("post", "/api/v1/profiles/{profile}/versions/", LEADS),
    ("get", "/api/v1/programs/", EVERYONE),
    ("post", "/api/v1/programs/", LEADS),
    ("get", "/api/v1/programs/{program}/", EVERYONE),
    ("get", "/api/v1/programs/{program}/file/", EVERYONE),
    ("get", "/api/v1/sea-trials/", EVERYONE),
    ("post", "/api/v1/sea-trials/", QA),
    ("get", "/api/v1/sea-trials/{trial}/", EVERYONE),
    ("post", "/api/v1/sea-trials/{trial}/derive-profile/", LEADS),
    ("get", "/api/v1/bench-runs/", EVERYONE),
    ("post", "/api/v1/bench-runs/", QA),
    ("get", "/api/v1/bench-runs/{run}/", EVERYONE),
    ("get", "/api/v1/bench-runs/{run}/curves/", EVERYONE),
    ("get", "/api/v1/deterministic-series/", EVERYONE),
    ("post", "/api/v1/deterministic-series/", QA),
    ("get", "/api/v1/standards/", EVERYONE),
    ("get", "/api/v1/standards/{standard}/", EVERYONE),
    ("get", "/api/v1/standards/{standard}/calibrations/", EVERYONE),
    ("post", "/api/v1/standards/{standard}/import-dcc/", LEADS),
    ("get", "/api/v1/calibrations/", EVERYONE),
    ("get", "/api/v1/calibrations/{calibration}/", EVERYONE),
    ("get", "/api/v1/raw-files/{raw}/", RAW_FILE_READERS),
    ("get", "/api/v1/raw-files/{raw}/download/", RAW_FILE_READERS),
]


@pytest.mark.parametrize(
    ("method", "url", "allowed"), MATRIX, ids=[f"{m} {u}" for m, u, _ in MATRIX]
)
def test_each_role_on_each_endpoint(world, clients, method, url, allowed):
    url = url.format(**{k: getattr(v, "pk", v) for k, v in world.items()})
    expected_ok = {"get": {200}, "patch": {200, 400}}.get(method, {400})
    for who, client in clients.items():
        resp = (
            getattr(client, method)(url, {}, format="multipart")
            if method != "get"
            else client.get(url)
        )
        if who in allowed:
            assert resp.status_code in expected_ok, (who, resp.status_code, resp.content[:300])
        elif who == "anon":
            assert resp.status_code in (401, 403), (who, resp.status_code)
        else:
            assert resp.status_code == 403, (who, resp.status_code)


def test_auditors_may_write_nothing():
    for _method, _url, allowed in MATRIX:
        if _method != "get":
            assert "auditor" not in allowed
    assert set(ALL_ROLES) >= set(EVERYONE)
