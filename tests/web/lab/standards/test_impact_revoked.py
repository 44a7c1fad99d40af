"""The out-of-tolerance impact review does not ask to review a certificate revoked already
(issue 17 item 9): it is not counted as awaiting review and offers no review form."""

from __future__ import annotations

import datetime as dt

import pytest
from django.urls import reverse
from django.utils import timezone

from dynerr_web.certification import services as cert_services
from dynerr_web.certification.impact import impact_of
from dynerr_web.certification.services import impact as impact_services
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


@pytest.mark.parametrize("lang", ["en", "ru"])
def test_a_revoked_certificate_is_not_awaiting_review(client, lead, lang):
    bench = F.make_bench()
    standard = services.standard_create(
        code="enc-9", name="encoder", serial="E-9", bench=bench, user=lead
    )
    services.standard_calibration_record(
        standard=standard,
        user=lead,
        calibrated_on=TODAY - dt.timedelta(days=100),
        due_on=TODAY + dt.timedelta(days=265),
        certificate_number="C-9",
        uncertainty_deg=0.01,
    )
    model, profile = F.make_device_model(), F.make_profile()
    tolerance = make_tolerance(device_model=model, profile=profile)
    certs = []
    for days in (50, 10):
        run = make_done_run(
            bench=bench,
            device=F.make_device(device_model=model),
            profile=profile,
            tested_at=timezone.now() - dt.timedelta(days=days),
        )
        run_references_freeze(run=run)
        certs.append(make_issued(draft=make_draft(run=run, tolerance=tolerance)))
    cert_services.certificate_revoke(
        certificate=certs[0], actor=lead, password=F.PASSWORD, reason="wrong serial"
    )
    impact_services.standard_mark_out_of_tolerance(
        standard=standard, since=TODAY - dt.timedelta(days=60), reason="drifted", user=lead
    )
    impact = impact_of(standard)
    assert len(impact.certificates) == 2  # both are listed…
    assert impact.to_review == 1  # …only the issued one awaits a review
    client.cookies["django_language"] = lang
    client.force_login(lead)
    page = client.get(reverse("standards:impact", args=[standard.pk])).content.decode()
    assert 'data-to-review="1"' in page
    revoked_row = page.split(f'data-certificate="{certs[0].number}"', 1)[1].split("</tr>", 1)[0]
    issued_row = page.split(f'data-certificate="{certs[1].number}"', 1)[1].split("</tr>", 1)[0]
    assert "data-no-review-needed" in revoked_row and "impact-review" not in revoked_row
    assert 'data-form="impact-review"' in issued_row
