"""manage.py demo_data: made through the services, finished runs, idempotent."""

from __future__ import annotations

import io
import time

import pytest
from django.contrib.auth.models import User
from django.core.management import call_command

from dynerr_web.benches.models import Bench
from dynerr_web.benchruns.models import BenchRun, DeterministicSeries, Status
from dynerr_web.core import roles
from dynerr_web.devices.models import Device
from dynerr_web.references.models import SeaTrialReference

pytestmark = pytest.mark.django_db


@pytest.mark.slow  # > 10 s (--durations)
def test_demo_data_loads_finished_runs_once(monkeypatch):
    monkeypatch.setenv("DYNERR_DEMO_PASSWORD", "pw-for-the-test-1")
    out = io.StringIO()
    t0 = time.monotonic()
    call_command("demo_data", stdout=out)
    elapsed = time.monotonic() - t0
    assert elapsed < 60, f"demo data took {elapsed:.0f} s"
    text = out.getvalue()
    assert "pw-for-the-test-1" in text and "operator" in text
    assert Device.objects.filter(device_model__device_type__kind="inclinometer").count() == 12
    assert Device.objects.filter(device_model__device_type__kind="magnetic_compass").count() == 6
    runs = BenchRun.objects.all()
    assert runs.count() >= 18
    assert set(runs.values_list("status", flat=True)) == {Status.DONE}
    assert runs.filter(bench_in_calibration=False).exists()
    assert not Bench.objects.get(code="roll-2").in_calibration(runs.first().tested_at.date())
    assert DeterministicSeries.objects.get().status == Status.DONE
    assert SeaTrialReference.objects.filter(status=Status.DONE).count() >= 1
    for username, role, *_ in (
        ("operator", roles.QA_OPERATOR),
        ("auditor", roles.AUDITOR),
        ("admin", roles.ADMIN),
    ):
        user = User.objects.get(username=username)
        assert user.check_password("pw-for-the-test-1") and roles.has_role(user, [role])
    counts = (Device.objects.count(), BenchRun.objects.count(), SeaTrialReference.objects.count())
    call_command("demo_data", stdout=io.StringIO())
    assert (
        Device.objects.count(),
        BenchRun.objects.count(),
        SeaTrialReference.objects.count(),
    ) == counts


def test_requeue_command_reports_what_it_did():
    out = io.StringIO()
    call_command("requeue_stale_runs", "--older-than", "60", stdout=out)
    assert out.getvalue().strip() == "0 analyses re-queued"
