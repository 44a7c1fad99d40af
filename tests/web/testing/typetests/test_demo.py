"""The demo's type tests (what ``manage.py demo_data`` adds): a complete, passed record of one
gyro-compass and one magnetic compass, and nothing more when run again."""

from __future__ import annotations

import pytest

from dynerr_web.certification.models import TypeTestReport
from dynerr_web.insight.home.demo_typetests import DEMO_TYPE_TESTS, demo_type_tests
from dynerr_web.registry.models import DeviceType
from dynerr_web.testing.typetests.models import TypeTestRecord, TypeTestResult
from dynerr_web.testing.typetests.selectors import record_rows, record_verdict
from tests.web import factories as F
from tests.web.certification.factories import make_key

pytestmark = pytest.mark.django_db


def test_the_demo_holds_a_complete_type_test_of_each_device(tmp_path, settings):
    settings.CERT_SIGNING_P12 = str(make_key(tmp_path / "key"))
    settings.CERT_SIGNING_P12_PASSWORD = "demo"
    lead, operator = F.make_user(role="qa_lead"), F.make_user(role="qa_operator")
    models = {
        "gyro": F.make_device(kind=DeviceType.Kind.GYROCOMPASS).device_model,
        "compass": F.make_device(kind=DeviceType.Kind.MAGNETIC_COMPASS).device_model,
    }
    added = demo_type_tests(models=models, folder=tmp_path, lead=lead, operator=operator)
    assert added == sum(len(s["files"]) for s in DEMO_TYPE_TESTS.values()) == 11
    for record in TypeTestRecord.objects.all():
        rows = record_rows(record)
        assert record_verdict(rows) == "pass", [(r.item.test, r.status) for r in rows]
        assert all(r.result.created_by == operator for r in rows)
        # and its signed report, issued once by the lead
        [report] = TypeTestReport.objects.filter(record=record)
        assert report.issued_by == lead and report.verdict == "pass" and report.mac_ok()
    assert demo_type_tests(models=models, folder=tmp_path, lead=lead, operator=operator) == 0
    assert TypeTestResult.objects.count() == 11
    assert TypeTestReport.objects.count() == 2
