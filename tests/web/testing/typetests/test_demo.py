"""The demo's type tests (what ``manage.py demo_data`` adds): a complete, passed record of one
gyro-compass and one magnetic compass, and nothing more when run again."""

from __future__ import annotations

import pytest

from dynerr_web.insight.home.demo_typetests import DEMO_TYPE_TESTS, demo_type_tests
from dynerr_web.registry.models import DeviceType
from dynerr_web.testing.typetests.models import TypeTestRecord, TypeTestResult
from dynerr_web.testing.typetests.selectors import record_rows, record_verdict
from tests.web import factories as F

pytestmark = pytest.mark.django_db


def test_the_demo_holds_a_complete_type_test_of_each_device(tmp_path):
    lead, operator = F.make_user(role="qa_lead"), F.make_user(role="qa_operator")
    models = {
        "gyro": F.make_device(kind=DeviceType.Kind.GYROCOMPASS).device_model,
        "compass": F.make_device(kind=DeviceType.Kind.MAGNETIC_COMPASS).device_model,
    }
    added = demo_type_tests(models=models, folder=tmp_path, lead=lead, operator=operator)
    assert added == sum(len(s["files"]) for s in DEMO_TYPE_TESTS.values()) == 9
    for record in TypeTestRecord.objects.all():
        rows = record_rows(record)
        assert record_verdict(rows) == "pass", [(r.item.test, r.status) for r in rows]
        assert all(r.result.created_by == operator for r in rows)
    assert demo_type_tests(models=models, folder=tmp_path, lead=lead, operator=operator) == 0
    assert TypeTestResult.objects.count() == 9
