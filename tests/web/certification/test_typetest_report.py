"""The signed type-test report: every planned test with its clause, result, U and verdict,
signed with the laboratory's key, audited at each download, for the certificate readers."""

from __future__ import annotations

import hashlib
import io

import pytest
from django.urls import reverse
from pypdf import PdfReader

from dynerr_web.certification import signing
from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from dynerr_web.testing.typetests import services
from tests.web import factories as F
from tests.web.testing.typetests.helpers import planned_device, record_files, uploads

pytestmark = pytest.mark.django_db


@pytest.fixture
def record(tmp_path):
    lead = F.make_user(role=roles.QA_LEAD)
    _device, plan, record = planned_device("compass", lead)
    files = record_files("compass", tmp_path / "c")
    for test in ("follow_up", "static", "swirl"):  # card settling left out: "not made"
        services.type_test_result_upload(
            record=record, item=plan.items.get(test=test), files=uploads(files[test]), user=lead
        )
    return record


def _text(data: bytes) -> str:
    return " ".join(" ".join(p.extract_text() for p in PdfReader(io.BytesIO(data)).pages).split())


def test_the_report_prints_every_test_and_is_signed_by_the_lab(client, record):
    auditor = F.make_user(role=roles.AUDITOR)
    client.force_login(auditor)
    r = client.get(reverse("certificates:typetest_report", args=[record.pk]))
    assert r.status_code == 200 and r["Content-Type"] == "application/pdf"
    data = r.content
    assert hashlib.sha256(data).hexdigest() == r["X-Content-SHA256"]
    check = signing.verify_pdf(data)
    assert check.present and check.intact and check.valid and check.trusted
    text = _text(data)
    assert f"TT-{record.pk:06d}" in text and record.device.serial in text
    # every planned test, with its clause; the swirl limit 108/H at H = 18 µT is 6°
    for row in ("погрешность слежения", "swirl error", "card settling", "не проведено"):
        assert row in text, row
    assert "ISO 22090-2 (2014)" in text and "ISO/DIS 25862" in text
    assert "≤ 6.000" in text
    assert "Испытания не завершены" in text
    [entry] = AuditEntry.objects.filter(
        model="testing.typetestrecord", object_pk=str(record.pk), action="event"
    )
    assert entry.actor_id == auditor.pk
    assert entry.changes["sha256"] == r["X-Content-SHA256"]


def test_the_report_is_for_the_certificate_readers_only(client, record):
    url = reverse("certificates:typetest_report", args=[record.pk])
    assert client.get(url).status_code == 302
    for role in roles.ALL_ROLES:
        client.force_login(F.make_user(role=role))
        assert client.get(url).status_code == 200, role
        client.logout()
    client.force_login(F.make_user(role=None))
    assert client.get(url).status_code == 403


def test_the_record_page_links_the_report(client, record):
    client.force_login(F.make_user(role=roles.MANAGER))
    html = client.get(reverse("typetests:record", args=[record.device_id])).content.decode()
    assert reverse("certificates:typetest_report", args=[record.pk]) in html
