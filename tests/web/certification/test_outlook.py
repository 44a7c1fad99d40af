"""Issue 11 items 5 and 7: before a draft exists, the run page says how σ stands against the
device's tolerance and what a certificate would say; "Prepare a certificate" is offered only
for a run that can pass, and "Prepare the draft" is disabled while a condition fails."""

import pytest
from django.db import connection
from django.test.utils import CaptureQueriesContext
from django.urls import reverse

from dynerr_web.certification import selectors, services
from tests.web import factories as F

from .factories import make_done_run, make_tolerance

pytestmark = pytest.mark.django_db


def _run_with_tolerance(limit_factor: float, **run_kw):
    device, profile = F.make_device(), F.make_profile()
    run = make_done_run(device=device, profile=profile, **run_kw)
    tol = make_tolerance(
        device_model=device.device_model,
        profile=profile,
        sigma_limit_deg=run.sigma_deg * limit_factor,
    )
    # The tolerance must be fixed before the run was recorded (ILAC-G8): move the run on.
    type(run).objects.filter(pk=run.pk).update(created_at=tol.fixed_at.replace(year=2099))
    run.refresh_from_db()
    return run, tol


def test_the_predicted_verdict_is_the_one_the_draft_then_freezes(operator):
    run, tol = _run_with_tolerance(3.0)
    predicted = selectors.predicted_decision(run=run, tolerance=tol)
    # truth: the decision certificate_prepare computes and freezes into the draft
    draft = services.certificate_prepare(run=run, tolerance=tol, prepared_by=operator)
    assert predicted == draft.decision
    assert predicted["verdict"] == "pass"


def test_the_run_page_says_how_sigma_stands_against_the_tolerance(client, operator):
    run, tol = _run_with_tolerance(3.0)
    client.force_login(operator)
    page = client.get(reverse("benchruns:run_detail", args=[run.pk])).content.decode()
    assert "data-standing" in page and f'data-standing-tolerance="{tol.pk}"' in page
    assert 'data-predicted-verdict="pass"' in page
    # truth: k = 1, so k·σ is σ and L is the limit typed in
    assert "against the limit L =" in page
    # the bench-motion badge no longer reads like the device's verdict
    assert "bench motion within its program's bands" in page
    assert 'data-action="prepare-certificate"' in page


def test_a_run_that_would_fail_is_not_offered_a_certificate_and_says_why(client, operator):
    run, _tol = _run_with_tolerance(0.5)
    client.force_login(operator)
    page = client.get(reverse("benchruns:run_detail", args=[run.pk])).content.decode()
    # truth: k·σ = σ is twice the limit L = σ/2, a fail under simple acceptance
    assert 'data-predicted-verdict="fail"' in page
    assert 'data-action="prepare-certificate"' not in page
    assert "data-prepare-blocked" in page and "the verdict would be a fail" in page


def test_no_tolerance_says_so_on_the_run_page(client, operator):
    run = make_done_run(device=F.make_device(), profile=F.make_profile())
    client.force_login(operator)
    page = client.get(reverse("benchruns:run_detail", args=[run.pk])).content.decode()
    assert "data-standing-none" in page and 'data-action="prepare-certificate"' not in page


def test_prepare_is_disabled_while_a_condition_fails(client, operator):
    run, tol = _run_with_tolerance(3.0, bench=F.make_bench(in_calibration=False))
    client.force_login(operator)
    page = client.get(reverse("certificates:prepare", args=[run.pk])).content.decode()
    assert "data-prepare-blocked" in page
    assert 'disabled aria-disabled="true">Prepare the draft' in page
    assert f'data-tolerance-outlook="{tol.pk}"' in page
    # The run page gives the failing condition as the reason.
    run_page = client.get(reverse("benchruns:run_detail", args=[run.pk])).content.decode()
    assert "No certificate can be prepared: Bench" in run_page


def test_prepare_shows_the_predicted_verdict_and_is_enabled_when_all_hold(client, operator):
    run, _tol = _run_with_tolerance(3.0)
    client.force_login(operator)
    page = client.get(reverse("certificates:prepare", args=[run.pk])).content.decode()
    assert 'data-predicted-verdict="pass"' in page and "data-prepare-blocked" not in page
    assert 'aria-disabled="true"' not in page


def test_the_prepare_page_costs_the_same_queries_with_more_certificates(client, operator):
    run, _tol = _run_with_tolerance(3.0)
    client.force_login(operator)
    url = reverse("certificates:prepare", args=[run.pk])

    def count():
        with CaptureQueriesContext(connection) as ctx:
            assert client.get(url).status_code == 200
        return len(ctx.captured_queries)

    before = count()
    for _ in range(3):
        other, other_tol = _run_with_tolerance(3.0)
        services.certificate_prepare(run=other, tolerance=other_tol, prepared_by=operator)
    assert count() == before


def test_the_list_of_runs_awaiting_a_certificate_does_not_offer_an_invalid_motion(client, operator):
    bad = make_done_run(device=F.make_device(), profile=F.make_profile(), motion_valid=False)
    client.force_login(operator)
    page = client.get(reverse("certificates:list")).content.decode()
    assert reverse("certificates:prepare", args=[bad.pk]) not in page
    assert "cannot be certified: the bench motion is invalid" in page
