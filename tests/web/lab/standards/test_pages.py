"""Reference-standard pages by role: everyone reads the list and a standard; QA leads and
admins register standards, record certificates (with the file) and mark one out of tolerance;
the list costs the same queries whatever the number of standards."""

from __future__ import annotations

import datetime as dt
import hashlib

import pytest
from django.db import connection
from django.test.utils import CaptureQueriesContext
from django.urls import reverse
from django.utils import timezone

from dynerr_web.core import roles
from dynerr_web.lab.standards import services
from dynerr_web.lab.standards.models import ReferenceStandard, StandardCalibration
from tests.web import factories as F

pytestmark = pytest.mark.django_db

TODAY = timezone.localdate()
WRITERS = {roles.QA_LEAD, roles.ADMIN}


@pytest.fixture
def standard(lead):
    s = services.standard_create(
        code="enc-9", name="encoder", serial="E-9", bench=F.make_bench(), user=lead
    )
    services.standard_calibration_record(
        standard=s,
        user=lead,
        calibrated_on=TODAY - dt.timedelta(days=10),
        due_on=TODAY + dt.timedelta(days=355),
    )
    return s


@pytest.mark.parametrize("role", roles.ALL_ROLES)
def test_each_role_reaches_exactly_its_standard_pages(client, standard, role):
    client.force_login(F.make_user(role=role))
    expected = {
        reverse("standards:standard_list"): True,
        reverse("standards:due"): True,
        reverse("standards:standard_detail", args=[standard.pk]): True,
        reverse("standards:standard_create"): role in WRITERS,
        reverse("standards:impact", args=[standard.pk]): role != roles.QA_OPERATOR,
    }
    got = {url: client.get(url).status_code for url in expected}
    assert got == {url: 200 if ok else 403 for url, ok in expected.items()}


@pytest.mark.parametrize("role", [roles.QA_OPERATOR, roles.MANAGER, roles.AUDITOR])
def test_non_leads_cannot_record_or_mark(client, standard, role):
    client.force_login(F.make_user(role=role))
    url = reverse("standards:standard_detail", args=[standard.pk])
    r1 = client.post(url, {"action": "out_of_tolerance", "since": TODAY.isoformat(), "reason": "x"})
    r2 = client.post(
        reverse("standards:standard_create"), {"code": "x", "name": "x", "kind": "instrument"}
    )
    assert (r1.status_code, r2.status_code) == (403, 403)
    standard.refresh_from_db()
    assert standard.out_of_tolerance_since is None and ReferenceStandard.objects.count() == 1
    assert 'data-form="calibration"' not in client.get(url).content.decode()


def test_a_lead_registers_a_standard_and_uploads_its_certificate(client, lead):
    client.force_login(lead)
    bench = F.make_bench()
    resp = client.post(
        reverse("standards:standard_create"),
        {
            "code": "tilt-3",
            "name": "reference inclinometer",
            "serial": "T-3",
            "kind": "bench_reference",
            "bench": bench.pk,
        },
    )
    standard = ReferenceStandard.objects.get(code="tilt-3")
    assert resp["Location"] == reverse("standards:standard_detail", args=[standard.pk])
    body = b"certificate scan"
    resp = client.post(
        resp["Location"],
        {
            "action": "calibration",
            "certificate_number": "VN-12",
            "issuer": "VNIIM",
            "calibrated_on": TODAY.isoformat(),
            "due_on": (TODAY + dt.timedelta(days=365)).isoformat(),
            "uncertainty_deg": "0.01",
            "uncertainty_k": "2",
            "file": F.uploaded("VN-12.pdf", body),
        },
    )
    assert resp.status_code == 302
    cal = StandardCalibration.objects.get(standard=standard)
    # Truth: hashlib of the uploaded bytes.
    assert cal.file_sha256 == hashlib.sha256(body).hexdigest()
    page = client.get(resp["Location"]).content.decode()
    assert "VN-12" in page and cal.file_sha256[:12] in page
    # A certificate that falls due before it was done is refused on the form.
    bad = client.post(
        resp["Location"],
        {
            "action": "calibration",
            "calibrated_on": TODAY.isoformat(),
            "due_on": (TODAY - dt.timedelta(days=1)).isoformat(),
            "uncertainty_k": "2",
        },
    )
    assert bad.status_code == 400 and StandardCalibration.objects.count() == 1


@pytest.mark.parametrize("name", ["standards:standard_list", "standards:due"])
def test_the_lists_cost_the_same_queries_with_more_standards(client, standard, lead, name):
    client.force_login(lead)
    url = reverse(name)
    with CaptureQueriesContext(connection) as one:
        assert client.get(url).status_code == 200
    for i in range(3):
        more = services.standard_create(code=f"more-{i}", name="x", kind="instrument", user=lead)
        services.standard_calibration_record(
            standard=more, user=lead, due_on=TODAY + dt.timedelta(days=3)
        )
    with CaptureQueriesContext(connection) as four:
        html = client.get(url).content.decode()
    assert "more-2" in html
    assert len(four) == len(one)


def test_the_run_and_bench_pages_show_the_frozen_reference(
    client, lead, django_capture_on_commit_callbacks
):
    bench = F.make_bench()
    standard = services.standard_create(
        code="enc-7", name="encoder", serial="E-7", bench=bench, user=lead
    )
    services.standard_calibration_record(
        standard=standard,
        user=lead,
        calibrated_on=TODAY - dt.timedelta(days=10),
        due_on=TODAY + dt.timedelta(days=355),
        certificate_number="VN-7",
    )
    with django_capture_on_commit_callbacks(execute=True):
        run, _ = F.make_run(program=F.make_program(bench=bench))
    client.force_login(F.make_user(role=roles.AUDITOR))
    run_page = client.get(reverse("benchruns:run_detail", args=[run.pk])).content.decode()
    assert "data-run-references" in run_page and "VN-7" in run_page and "E-7" in run_page
    bench_page = client.get(reverse("benches:bench_detail", args=[bench.pk])).content.decode()
    assert "data-bench-standards" in bench_page and "enc-7" in bench_page
