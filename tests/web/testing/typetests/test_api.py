"""The read-only type-test API: every role reads records and results as the pages show them
(statuses, checks with their rate band, raw files' SHA-256); nobody writes through it.
Truths: the rows the selectors give, the SHA-256 of the uploaded bytes computed here."""

from __future__ import annotations

import hashlib

import pytest
from django.urls import reverse
from rest_framework.test import APIClient

from dynerr_web.core import roles
from dynerr_web.testing.typetests import services
from tests.web import factories as F

from .helpers import planned_device, record_files, uploads

pytestmark = pytest.mark.django_db


@pytest.fixture
def made(tmp_path):
    lead = F.make_user(role=roles.QA_LEAD)
    _device, plan, record = planned_device("gyro", lead)
    files = record_files("gyro", tmp_path / "g")
    res = services.type_test_result_upload(
        record=record, item=plan.items.get(test="follow_up"), files=uploads(files["follow_up"]),
        user=lead,
    )  # fmt: skip
    return record, res, files


def test_every_role_reads_a_record_with_its_rows(made):
    record, res, _files = made
    url = reverse("api-type-test-record-detail", args=[record.pk])
    for role in roles.ALL_ROLES:
        c = APIClient()
        c.force_authenticate(F.make_user(role=role))
        r = c.get(url)
        assert r.status_code == 200, role
    d = r.json()
    assert d["device"] == record.device_id and d["record_verdict"] == "incomplete"
    by_test = {row["test"]: row for row in d["rows"]}
    assert by_test["follow_up"]["item_status"] == "passed"
    assert by_test["follow_up"]["result"] == res.pk
    assert by_test["static"]["item_status"] == "missing" and by_test["static"]["result"] is None
    bands = [c["band"] for c in by_test["follow_up"]["checks"]]
    assert bands == ["≤ 10°/s", "10–20°/s"]
    listed = APIClient()
    listed.force_authenticate(F.make_user(role=roles.AUDITOR))
    body = listed.get(reverse("api-type-test-record-list")).json()
    assert [r["id"] for r in body["results"]] == [record.pk]


def test_a_result_states_its_checks_and_raw_files(made):
    _record, res, files = made
    c = APIClient()
    c.force_authenticate(F.make_user(role=roles.MANAGER))
    d = c.get(reverse("api-type-test-result-detail", args=[res.pk])).json()
    assert d["test"] == "follow_up" and d["verdict"] == res.verdict
    assert [ch["value"] for ch in d["checks"]] == [ch["value"] for ch in res.result["checks"]]
    [path] = files["follow_up"]
    assert [f["sha256"] for f in d["raw_files"]] == [hashlib.sha256(path.read_bytes()).hexdigest()]


def test_nobody_writes_and_strangers_read_nothing(made):
    record, res, _files = made
    urls = [
        reverse("api-type-test-record-detail", args=[record.pk]),
        reverse("api-type-test-result-detail", args=[res.pk]),
    ]
    assert APIClient().get(urls[0]).status_code in (401, 403)
    stranger = APIClient()
    stranger.force_authenticate(F.make_user(role=None))
    for url in urls:
        assert stranger.get(url).status_code == 403
    admin = APIClient()
    admin.force_authenticate(F.make_user(role=roles.ADMIN))
    for url in urls:
        assert admin.delete(url).status_code in (403, 405)
        assert admin.put(url, {}).status_code in (403, 405)
    assert admin.post(reverse("api-type-test-result-list"), {}).status_code in (403, 405)
