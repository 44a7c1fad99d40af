"""A batch's labels carry each certified device's calibration date and the date its next
test is due (issue 17 item 9): the latest issued certificate's date and that date plus the
model's retest interval — the same due date the customer's page states."""

from __future__ import annotations

import datetime as dt
import io

import pytest
from django.urls import reverse
from django.utils import timezone
from pypdf import PdfReader

from dynerr_web.registry.selectors import next_test_due
from tests.web import factories as F

from .factories import make_done_run, make_draft, make_issued, make_tolerance

pytestmark = pytest.mark.django_db


def test_the_label_of_a_certified_device_shows_its_calibration_and_due_dates(client, lead):
    model, profile = F.make_device_model(), F.make_profile()
    model.retest_interval_months = 12
    model.save()
    batch = F.make_batch(device_model=model)
    certified = F.make_device(device_model=model, batch=batch, serial="LC-1")
    bare = F.make_device(device_model=model, batch=batch, serial="LC-2")
    tol = make_tolerance(device_model=model, profile=profile)
    run = make_done_run(device=certified, profile=profile)
    cert = make_issued(draft=make_draft(run=run, tolerance=tol))
    issued = timezone.localdate(cert.issued_at)
    # Truth by hand: twelve calendar months later (clamped to the month's end).
    month = issued.month
    try:
        due = issued.replace(year=issued.year + 1)
    except ValueError:  # 29 February
        due = dt.date(issued.year + 1, month, 28)
    client.force_login(lead)
    resp = client.get(reverse("devices:batch_labels", args=[batch.pk]))
    text = " ".join(
        " ".join(p.extract_text() for p in PdfReader(io.BytesIO(resp.content)).pages).split()
    )
    label = text.split("LC-1", 1)[1].split("LC-2", 1)[0]
    assert cert.number in label
    assert f"Cal.: {issued.isoformat()}" in label
    assert f"Due: {due.isoformat()}" in label
    rest = text.split("LC-2", 1)[1]
    assert "Cal.:" not in rest  # a device without a certificate carries no dates
    # The customer's page computes the same due date (one rule: next_test_due).
    assert next_test_due(issued, model.retest_interval_months) == due
    assert bare.pk
