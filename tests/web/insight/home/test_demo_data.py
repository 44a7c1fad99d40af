"""manage.py demo_data: made through the services, finished runs, idempotent."""

from __future__ import annotations

import io
import ipaddress
import socket
import time

import pytest
from django.contrib.auth.models import User
from django.core.management import call_command

from dynerr_web.certification.models import Certificate, ValidationReport
from dynerr_web.core import roles
from dynerr_web.lab.benches.models import Bench
from dynerr_web.registry.models import Device
from dynerr_web.testing.benchruns.live.models import LiveRun
from dynerr_web.testing.benchruns.models import BenchRun, DeterministicSeries, Status
from dynerr_web.testing.seatrials.models import SeaTrialReference
from dynerr_web.testing.typetests.models import TypeTestRecord, TypeTestResult
from dynerr_web.testing.typetests.selectors import record_rows

LAB_RECORDS = (
    "registry.Customer",
    "lab.ReferenceStandard",
    "lab.StandardCalibration",
    "testing.RunReference",
    "certification.ImpactReview",
    "insight.NonConformance",
    "insight.WebhookSubscriber",
    "insight.WebhookDelivery",
    "insight.WebhookAttempt",
    "certification.Certificate",
)


def _is_ip(host) -> bool:
    try:
        ipaddress.ip_address(host if isinstance(host, str) else host.decode())
    except ValueError:
        return False
    return True


def _counts() -> dict[str, int]:
    from django.apps import apps

    return {label: apps.get_model(label).objects.count() for label in LAB_RECORDS}


def _assert_every_lab_record(password: str) -> None:
    """Every record the lab keeps (issue 17), each made through its service."""
    import hashlib

    from pypdf import PdfReader

    from dynerr_web.certification.models import Certificate, ImpactReview
    from dynerr_web.insight.notifications.models import WebhookDelivery, WebhookSubscriber
    from dynerr_web.insight.stats.models import NonConformance
    from dynerr_web.lab.standards.models import ReferenceStandard
    from dynerr_web.registry.models import Customer, customer_of
    from dynerr_web.testing.benchruns.environment import environment_check

    assert all(_counts().values()), _counts()
    # A customer with an order on a batch.
    customer = Customer.objects.get()
    batch = customer.batches.get()
    assert batch.order_reference
    # Runs with their conditions; one outside its model's limits, so its block shows.
    inc_runs = BenchRun.objects.filter(device__device_model__name="INC-200")
    assert not inc_runs.filter(ambient_temperature_c__isnull=True).exists()
    checks = [environment_check(r) for r in inc_runs]
    outside = [c for c in checks if not c.ok]
    assert len(outside) == 1 and outside[0].limited
    assert [i.status for i in outside[0].items if i.name == "temperature"] == ["out"]
    # Reference standards with their calibration certificates, the file kept byte for byte.
    for standard in ReferenceStandard.objects.all():
        cal = standard.calibrations.get()
        with cal.file.open("rb") as fh:
            data = fh.read()
        assert data.startswith(b"%PDF") and hashlib.sha256(data).hexdigest() == cal.file_sha256
    # One found out of tolerance, with the signed impact review of the certificate it backed.
    oot = ReferenceStandard.objects.get(out_of_tolerance_since__isnull=False)
    review = ImpactReview.objects.get(standard=oot)
    assert review.certificate.run.reference_links.filter(standard=oot).exists()
    assert review.certificate.run.tested_at.date() >= oot.out_of_tolerance_since
    assert NonConformance.objects.exists()
    # A webhook subscriber with its delivery log: each delivery accepted by the demo's
    # receiver, which answers 200 only to a body signed with the subscriber's secret.
    sub = WebhookSubscriber.objects.get()
    assert sub.url.startswith("https://") and sub.url.split("/")[2].endswith(".example.com")
    assert not sub.active  # paused: make run's worker never posts to the outside
    deliveries = WebhookDelivery.objects.filter(subscriber=sub)
    assert {d.state for d in deliveries} == {WebhookDelivery.State.DELIVERED}
    assert {"run.done", "certificate.issued"} <= {d.event for d in deliveries}
    codes = [a.status_code for d in deliveries for a in d.attempt_log.all()]
    assert codes and set(codes) == {200}
    # A certificate issued with all of these on it: customer, conditions, reference standard.
    cert = Certificate.objects.get(
        state=Certificate.State.ISSUED, run__device__batch=batch, run__reference_links__isnull=False
    )
    assert customer_of(cert.run.device)[0] == customer
    with cert.pdf.open("rb") as fh:
        text = " ".join(page.extract_text() for page in PdfReader(fh).pages)
    text = " ".join(text.split())
    assert customer.name in text and batch.order_reference in text
    assert "21.4 °C" in text and "24.1 V" in text
    assert cert.run.bench.reference_sensor.split(",")[0] in text
    assert cert.run.bench.calibration_certificate in text
    assert "not recorded" not in text


pytestmark = pytest.mark.django_db


@pytest.mark.slow  # > 10 s (--durations)
# Committed as make run commits: webhook deliveries are dispatched when a transaction commits.
@pytest.mark.django_db(transaction=True)
def test_demo_data_loads_finished_runs_once(monkeypatch):
    monkeypatch.setenv("DYNERR_DEMO_PASSWORD", "pw-for-the-test-1")
    # A lab PC without DNS (or network): no host name is looked up, so nothing is sent out.
    real_getaddrinfo = socket.getaddrinfo
    looked_up: list[str] = []

    def no_dns(host, *args, **kwargs):
        if host not in {"localhost", None} and not _is_ip(host):
            looked_up.append(str(host))
            raise socket.gaierror(socket.EAI_NONAME, "no DNS in this test")
        return real_getaddrinfo(host, *args, **kwargs)

    monkeypatch.setattr(socket, "getaddrinfo", no_dns)
    out = io.StringIO()
    # "Reasonably fast" in this process's CPU time (about 15 s): wall-clock time would
    # measure the machine's load, not the demo.
    t0 = time.process_time()
    call_command("demo_data", stdout=out)
    elapsed = time.process_time() - t0
    assert elapsed < 60, f"demo data took {elapsed:.0f} s of CPU"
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
    _assert_every_lab_record("pw-for-the-test-1")
    # a complete type test of one gyro-compass and one magnetic compass, every test passed
    records = TypeTestRecord.objects.select_related("device__device_model__device_type")
    assert {r.device.device_model.device_type.kind for r in records} == {
        "gyrocompass",
        "magnetic_compass",
    }
    for record in records:
        assert {row.status for row in record_rows(record)} == {"passed"}
    # a live run that stopped itself once its verdict was certain, before the planned end,
    # on a design fixed before its first sample; its stored log analysed like an upload
    live = LiveRun.objects.get()
    assert live.state == "finished" and live.verdict == "pass" and live.run.status == "done"
    assert live.sequential["t_s"] < live.decision["duration_s"]
    assert live.run.result.duration_s == pytest.approx(live.sequential["t_s"], abs=20.0)
    # a passing software validation report, named by every demo certificate
    report = ValidationReport.objects.get()
    assert report.status == "pass"
    assert {c.figures["validation"]["number"] for c in Certificate.objects.all()} == {report.number}
    counts = (
        Device.objects.count(),
        BenchRun.objects.count(),
        SeaTrialReference.objects.count(),
        TypeTestResult.objects.count(),
    )
    lab = _counts()
    call_command("demo_data", stdout=io.StringIO())
    assert (
        Device.objects.count(),
        BenchRun.objects.count(),
        SeaTrialReference.objects.count(),
        TypeTestResult.objects.count(),
    ) == counts
    assert _counts() == lab
    assert looked_up == []


def test_requeue_command_reports_what_it_did():
    out = io.StringIO()
    call_command("requeue_stale_runs", "--older-than", "60", stdout=out)
    assert out.getvalue().strip() == "0 analyses re-queued"
