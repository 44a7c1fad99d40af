"""Reverse traceability end to end: a reference found out of tolerance lists every run and
certificate it supported since its last good calibration; each certificate gets a signed
impact review (password re-entered); "revoke" revokes it; the audit trail shows each step;
leads review, managers and auditors read."""

from __future__ import annotations

import datetime as dt

import pytest
from django.core.exceptions import ValidationError
from django.db import connection
from django.test.utils import CaptureQueriesContext
from django.urls import reverse
from django.utils import timezone

from dynerr_web.certification.models import Certificate, ImpactReview
from dynerr_web.certification.services import impact as impact_services
from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from dynerr_web.lab.standards import services
from dynerr_web.testing.benchruns.references import run_references_freeze
from tests.web import factories as F
from tests.web.certification.factories import (
    make_done_run,
    make_draft,
    make_issued,
    make_tolerance,
)

pytestmark = pytest.mark.django_db

TODAY = timezone.localdate()


def _at(days_ago: int):
    return timezone.now() - dt.timedelta(days=days_ago)


@pytest.fixture
def traced(lead):
    """A bench reference with an old and a current certificate and three certified runs:
    one before the current calibration (120 days ago) and two after it (50 and 10 days)."""
    bench = F.make_bench()
    standard = services.standard_create(
        code="enc-1", name="encoder", serial="E-1", bench=bench, user=lead
    )
    services.standard_calibration_record(
        standard=standard,
        user=lead,
        calibrated_on=TODAY - dt.timedelta(days=465),
        due_on=TODAY - dt.timedelta(days=101),
        certificate_number="C-old",
        uncertainty_deg=0.01,
    )
    services.standard_calibration_record(
        standard=standard,
        user=lead,
        calibrated_on=TODAY - dt.timedelta(days=100),
        due_on=TODAY + dt.timedelta(days=265),
        certificate_number="C-new",
        uncertainty_deg=0.01,
    )
    model, profile = F.make_device_model(), F.make_profile()
    tolerance = make_tolerance(device_model=model, profile=profile)  # chosen before the runs
    certs = []
    for days in (120, 50, 10):
        run = make_done_run(
            bench=bench,
            device=F.make_device(device_model=model),
            profile=profile,
            tested_at=_at(days),
        )
        run_references_freeze(run=run)
        certs.append(make_issued(draft=make_draft(run=run, tolerance=tolerance)))
    return standard, certs


def test_the_impact_page_lists_what_the_reference_supported_since_its_last_good_calibration(
    client, traced, lead
):
    standard, (before, a, b) = traced
    client.force_login(lead)
    resp = client.post(
        reverse("standards:standard_detail", args=[standard.pk]),
        {
            "action": "out_of_tolerance",
            "since": (TODAY - dt.timedelta(days=20)).isoformat(),
            "reason": "found 0.05° off at recalibration",
        },
    )
    assert resp.status_code == 302
    assert resp["Location"] == reverse("standards:impact", args=[standard.pk])
    with CaptureQueriesContext(connection) as few:
        page = client.get(resp["Location"])
    html = page.content.decode()
    # Truth: by construction, the runs of 50 and 10 days ago follow C-new (100 days ago).
    assert f'data-impact-since="{(TODAY - dt.timedelta(days=100)).isoformat()}"' in html
    assert f'data-certificate="{a.number}"' in html and f'data-certificate="{b.number}"' in html
    assert f'data-certificate="{before.number}"' not in html
    assert 'data-to-review="2"' in html
    # Found out of tolerance earlier, inside the old certificate's interval: the period starts
    # at C-old and the run of 120 days ago is affected too; the page costs the same queries.
    impact_services.standard_mark_out_of_tolerance(
        standard=standard,
        since=TODAY - dt.timedelta(days=110),
        reason="the old drift log",
        user=lead,
    )
    with CaptureQueriesContext(connection) as more:
        html = client.get(resp["Location"]).content.decode()
    assert f'data-certificate="{before.number}"' in html and 'data-to-review="3"' in html
    assert len(more) == len(few) <= 15


def test_a_review_is_signed_with_the_password_and_revoke_revokes_the_certificate(
    client, traced, lead
):
    standard, (_before, a, b) = traced
    impact_services.standard_mark_out_of_tolerance(
        standard=standard, since=TODAY - dt.timedelta(days=20), reason="drift", user=lead
    )
    client.force_login(lead)
    url = reverse("standards:impact", args=[standard.pk])

    wrong = client.post(
        url,
        {
            "certificate": a.pk,
            "decision": "no_effect",
            "reason": "error well inside the margin",
            "password": "nope",
        },
    )
    assert wrong.status_code == 400
    assert not ImpactReview.objects.exists()
    assert AuditEntry.objects.filter(changes__event="impact review refused").exists()

    ok = client.post(
        url,
        {
            "certificate": a.pk,
            "decision": "no_effect",
            "reason": "error well inside the margin",
            "password": F.PASSWORD,
        },
    )
    assert ok.status_code == 302
    review = ImpactReview.objects.get(certificate=a)
    assert (review.decision, review.reviewer, review.signed_name) == ("no_effect", lead, "Lev Lead")
    a.refresh_from_db()
    assert a.state == Certificate.State.ISSUED

    client.post(
        url,
        {
            "certificate": b.pk,
            "decision": "revoke",
            "reason": "σ near the limit",
            "password": F.PASSWORD,
        },
    )
    b.refresh_from_db()
    assert b.state == Certificate.State.REVOKED
    assert "enc-1" in b.revoke_reason and "σ near the limit" in b.revoke_reason

    again = client.post(
        url,
        {
            "certificate": a.pk,
            "decision": "retest",
            "reason": "second thoughts",
            "password": F.PASSWORD,
        },
    )
    assert again.status_code == 400 and ImpactReview.objects.count() == 2

    page = client.get(url).content.decode()
    assert 'data-to-review="0"' in page and 'data-decision="revoke"' in page
    events = set(
        AuditEntry.objects.filter(action=AuditEntry.Action.EVENT).values_list(
            "changes__event", flat=True
        )
    )
    assert {"found out of tolerance", "impact review signed", "revoked"} <= events
    assert AuditEntry.objects.filter(model="standards.impactreview").count() == 2


def test_a_certificate_outside_the_affected_period_cannot_be_reviewed(traced, lead):
    standard, (before, _a, _b) = traced
    impact_services.standard_mark_out_of_tolerance(
        standard=standard, since=TODAY - dt.timedelta(days=20), reason="drift", user=lead
    )
    with pytest.raises(ValidationError) as exc:
        impact_services.impact_review_record(
            standard=standard,
            certificate=before,
            decision="retest",
            reason="x",
            reviewer=lead,
            password=F.PASSWORD,
        )
    assert exc.value.code == "not_affected"


@pytest.mark.parametrize("role", [roles.AUDITOR, roles.MANAGER])
def test_auditors_and_managers_read_the_review_and_cannot_sign(client, traced, lead, role):
    standard, (_before, a, _b) = traced
    impact_services.standard_mark_out_of_tolerance(
        standard=standard, since=TODAY - dt.timedelta(days=20), reason="drift", user=lead
    )
    client.force_login(F.make_user(role=role))
    url = reverse("standards:impact", args=[standard.pk])
    page = client.get(url)
    assert page.status_code == 200 and 'data-form="impact-review"' not in page.content.decode()
    resp = client.post(
        url, {"certificate": a.pk, "decision": "no_effect", "reason": "x", "password": F.PASSWORD}
    )
    assert resp.status_code == 403 and not ImpactReview.objects.exists()


def test_operators_do_not_reach_the_impact_page(client, traced, operator):
    standard, _ = traced
    client.force_login(operator)
    assert client.get(reverse("standards:impact", args=[standard.pk])).status_code == 403


def test_a_run_in_the_affected_period_cannot_be_certified_again(traced, lead):
    from dynerr_web.certification.selectors import certification_conditions

    standard, (_before, a, _b) = traced
    ok = {c.code: c.ok for c in certification_conditions(run=a.run, tolerance=a.tolerance)}
    assert ok["reference_standard"] is True
    impact_services.standard_mark_out_of_tolerance(
        standard=standard, since=TODAY - dt.timedelta(days=20), reason="drift", user=lead
    )
    bad = [
        c
        for c in certification_conditions(run=a.run, tolerance=a.tolerance)
        if c.code == "reference_standard"
    ]
    assert [c.ok for c in bad] == [False] and "enc-1" in bad[0].message
