"""Bench services: limits checked, calibration interval, changes audited."""

from __future__ import annotations

import datetime as dt

import pytest
from django.core.exceptions import ValidationError

from dynerr_web.core.models import AuditEntry
from dynerr_web.lab.benches import services
from dynerr_web.lab.benches.selectors import bench_list
from tests.web import factories as F

pytestmark = pytest.mark.django_db


def test_inconsistent_limits_are_refused():
    with pytest.raises(ValidationError) as exc:
        F.make_bench(f_min_hz=1.0, f_max_hz=0.5, max_rate_dps=-1)
    assert set(exc.value.message_dict) == {"f_max_hz", "max_rate_dps"}


def test_a_calibration_update_is_audited_with_its_reason():
    bench = F.make_bench(in_calibration=False)
    lead = F.make_user(role="qa_lead")
    due = dt.date.today() + dt.timedelta(days=365)
    services.bench_update(
        bench=bench,
        user=lead,
        reason="recalibrated, cert 77",
        calibration_due=due,
        calibration_certificate="77",
    )
    entry = AuditEntry.objects.filter(model="benches.bench", action="update").last()
    assert entry.actor_username == lead.username and entry.reason == "recalibrated, cert 77"
    assert entry.changes["calibration_due"][1] == due.isoformat()
    assert list(bench_list(filters={"in_calibration": True})) == [bench]


def test_the_axis_and_code_are_fixed():
    with pytest.raises(ValidationError, match="cannot be changed"):
        services.bench_update(bench=F.make_bench(), axis="yaw")
