"""Reverse traceability in a real browser: the QA lead marks a reference out of tolerance on
its page, lands on the impact page, opens a certificate's review, signs it with the password,
and sees it recorded; no CSP violation on the way."""

from __future__ import annotations

import datetime as dt
import os

import pytest
from django.utils import timezone

from dynerr_web.certification.models import ImpactReview
from dynerr_web.core import roles
from dynerr_web.lab.standards import services
from dynerr_web.testing.benchruns.references import run_references_freeze
from tests.web import factories as F
from tests.web.certification.factories import (
    make_done_run,
    make_draft,
    make_issued,
    make_tolerance,
)

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]


def test_a_lead_marks_a_reference_and_signs_an_impact_review(live_server, browser, lab_key):
    today = timezone.localdate()
    lead = F.make_user(role=roles.QA_LEAD, username="lead-b", first_name="Lev", last_name="Lead")
    bench = F.make_bench()
    standard = services.standard_create(
        code="enc-b", name="optical encoder", serial="E-77", bench=bench, user=lead
    )
    services.standard_calibration_record(
        standard=standard,
        user=lead,
        calibrated_on=today - dt.timedelta(days=100),
        due_on=today + dt.timedelta(days=265),
        certificate_number="VN-1",
        issuer="VNIIM",
        uncertainty_deg=0.01,
    )
    model, profile = F.make_device_model(), F.make_profile()
    tolerance = make_tolerance(device_model=model, profile=profile)
    run = make_done_run(
        bench=bench,
        device=F.make_device(device_model=model),
        profile=profile,
        tested_at=timezone.now() - dt.timedelta(days=5),
    )
    run_references_freeze(run=run)
    cert = make_issued(draft=make_draft(run=run, tolerance=tolerance))

    page = browser.new_page()
    errors = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    base = live_server.url
    page.goto(f"{base}/login/")
    page.fill("#id_username", lead.username)
    page.fill("#id_password", F.PASSWORD)
    page.click("button[type=submit]")
    page.goto(f"{base}/standards/{standard.pk}/")
    page.click("text=Found out of tolerance")
    page.fill("[data-form=out-of-tolerance] #id_since", (today - dt.timedelta(days=20)).isoformat())
    page.fill("[data-form=out-of-tolerance] #id_reason", "0.05° off at recalibration")
    page.click("[data-form=out-of-tolerance] button[type=submit]")
    page.wait_for_url(f"**/standards/{standard.pk}/impact/")
    page.click(f"[data-certificate='{cert.number}'] summary")
    form = f"[data-certificate='{cert.number}'] [data-form=impact-review]"
    page.select_option(f"{form} #id_decision", "no_effect")
    page.fill(f"{form} #id_reason", "σ far inside the limit")
    page.fill(f"{form} #id_password", F.PASSWORD)
    if os.environ.get("DYNERR_SCREENSHOTS"):
        page.screenshot(
            path=os.path.join(os.environ["DYNERR_SCREENSHOTS"], "impact-form.png"), full_page=True
        )
    page.click(f"{form} button[type=submit]")
    page.wait_for_selector("[data-decision=no_effect]")
    if os.environ.get("DYNERR_SCREENSHOTS"):
        page.screenshot(
            path=os.path.join(os.environ["DYNERR_SCREENSHOTS"], "impact-done.png"), full_page=True
        )
    assert page.inner_text("[data-to-review]") == "0"
    for name, path in (
        ("standard", f"/standards/{standard.pk}/"),
        ("due", "/standards/due/"),
        ("run", f"/runs/{run.pk}/"),
    ):
        page.goto(base + path)
        if os.environ.get("DYNERR_SCREENSHOTS"):
            page.screenshot(
                path=os.path.join(os.environ["DYNERR_SCREENSHOTS"], f"{name}.png"), full_page=True
            )
    assert "VN-1" in page.inner_text("[data-run-references]")
    assert not [e for e in errors if "Content Security Policy" in e], errors
    review = ImpactReview.objects.get()
    assert (review.certificate_id, review.reviewer_id, review.decision) == (
        cert.pk,
        lead.pk,
        "no_effect",
    )
