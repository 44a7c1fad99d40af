"""The certificate pages drive the services: prepare from the run, sign, revoke, tolerances."""

import pytest
from django.db import connection
from django.test.utils import CaptureQueriesContext
from django.urls import reverse

from dynerr_web.certification.models import Certificate, Tolerance
from dynerr_web.core import roles
from tests.web import factories as F

from .factories import make_done_run, make_draft, make_issued, make_tolerance

pytestmark = pytest.mark.django_db


def test_the_run_page_lists_the_issued_one_and_offers_no_second(client, operator):
    # Issue 11 item 5: "Prepare a certificate" only for a run that can pass, else the reason.
    cert = make_issued()
    client.force_login(operator)
    page = client.get(reverse("benchruns:run_detail", args=[cert.run_id])).content.decode()
    assert cert.number in page
    assert 'data-action="prepare-certificate"' not in page and "data-prepare-blocked" in page
    assert f"The run already holds certificate {cert.number}" in page


def test_the_run_page_offers_a_certificate_for_a_run_that_can_pass(client, operator):
    device, profile = F.make_device(), F.make_profile()
    make_tolerance(device_model=device.device_model, profile=profile)
    run = make_done_run(device=device, profile=profile)
    client.force_login(operator)
    page = client.get(reverse("benchruns:run_detail", args=[run.pk])).content.decode()
    assert 'data-action="prepare-certificate"' in page


def test_an_operator_prepares_from_the_page_and_a_lead_signs_from_the_page(client, operator, lead):
    device, profile = F.make_device(), F.make_profile()
    tol = make_tolerance(device_model=device.device_model, profile=profile)
    run = make_done_run(device=device, profile=profile)
    client.force_login(operator)
    listing = client.get(reverse("certificates:list")).content.decode()
    assert reverse("certificates:prepare", args=[run.pk]) in listing
    resp = client.post(
        reverse("certificates:prepare", args=[run.pk]),
        {"tolerance": tol.pk, "remarks": "please review"},
    )
    draft = Certificate.objects.get(run=run)
    assert resp.status_code == 302 and resp["Location"] == reverse(
        "certificates:certificate_detail", args=[draft.pk]
    )
    client.force_login(lead)
    bad = client.post(
        reverse("certificates:sign", args=[draft.pk]),
        {"password": "nope", "confirm": "on"},
        follow=True,
    )
    assert "password is not correct" in bad.content.decode()
    client.post(
        reverse("certificates:sign", args=[draft.pk]), {"password": F.PASSWORD, "confirm": "on"}
    )
    draft.refresh_from_db()
    assert draft.state == Certificate.State.ISSUED and draft.number


def test_a_lead_revokes_from_the_page_and_lands_on_the_replacement(client, lead):
    cert = make_issued()
    client.force_login(lead)
    resp = client.post(
        reverse("certificates:revoke", args=[cert.pk]),
        {"reason": "wrong firmware", "password": F.PASSWORD, "prepare_replacement": "on"},
    )
    replacement = Certificate.objects.get(supersedes=cert)
    assert resp["Location"] == reverse("certificates:certificate_detail", args=[replacement.pk])
    cert.refresh_from_db()
    assert cert.state == Certificate.State.REVOKED


def test_the_preparer_is_told_another_lead_must_sign(client):
    lead = F.make_user(role=roles.QA_LEAD)
    draft = make_draft(operator=lead)
    client.force_login(lead)
    page = client.get(reverse("certificates:certificate_detail", args=[draft.pk])).content
    assert b"another QA lead reviews and signs it" in page and b'data-form="sign"' not in page


def test_a_lead_defines_a_tolerance_from_a_preset_on_the_page(client, lead):
    model = F.make_device_model(kind="gyrocompass")
    profile = F.make_profile(axis="yaw")
    client.force_login(lead)
    resp = client.post(
        reverse("certificates:tolerance_new"),
        {
            "device_model": model.pk,
            "profile": profile.pk,
            "preset": "iso-22090-1-gyro",
            "error_model": "gaussian",
            "latitude_deg": "60",
            "decision_rule": "guarded",
        },
    )
    assert resp.status_code == 302, resp.content.decode()[:2000]
    tol = Tolerance.objects.get(device_model=model)
    assert tol.sigma_limit_deg == pytest.approx(3.0) and tol.sigma_factor == 2.0  # 1.5·sec 60°
    missing = client.post(
        reverse("certificates:tolerance_new"),
        {
            "device_model": model.pk,
            "profile": profile.pk,
            "preset": "iso-22090-1-gyro",
            "decision_rule": "guarded",
        },
    )
    assert missing.status_code == 400 and "latitude" in missing.content.decode()


def test_the_list_page_costs_the_same_queries_for_one_or_many_certificates(client, lead):
    auditor = F.make_user(role=roles.AUDITOR)
    client.force_login(auditor)
    make_issued(lead=lead)
    url = reverse("certificates:list")
    client.get(url)  # warm the session and the role cache
    with CaptureQueriesContext(connection) as one:
        client.get(url)
    make_issued(lead=lead)
    make_issued(lead=lead)
    with CaptureQueriesContext(connection) as three:
        client.get(url)
    assert len(three.captured_queries) == len(one.captured_queries)
