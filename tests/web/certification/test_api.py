"""The certificates API: list, read, PDF, and issuing, signing and revoking by the roles
allowed (token authentication, as a LIMS would call it)."""

import hashlib

import pytest
from rest_framework.authtoken.models import Token
from rest_framework.test import APIClient

from dynerr_web.core import roles
from tests.web import factories as F

from .factories import make_done_run, make_issued, make_tolerance

pytestmark = pytest.mark.django_db


def _client(user) -> APIClient:
    c = APIClient()
    c.credentials(HTTP_AUTHORIZATION=f"Token {Token.objects.create(user=user).key}")
    return c


def test_an_operator_prepares_a_lead_signs_and_revokes_through_the_api(operator, lead):
    device, profile = F.make_device(), F.make_profile()
    tol = make_tolerance(device_model=device.device_model, profile=profile)
    run = make_done_run(device=device, profile=profile)
    op, ld = _client(operator), _client(lead)

    resp = op.post(
        "/api/v1/certificates/issue/", {"run": run.pk, "tolerance": tol.pk}, format="json"
    )
    assert resp.status_code == 201, resp.content
    draft = resp.json()
    assert draft["state"] == "draft" and draft["number"] is None
    assert draft["figures"]["device"]["serial"] == device.serial

    bad = ld.post(f"/api/v1/certificates/{draft['id']}/sign/", {"password": "wrong"}, format="json")
    assert bad.status_code == 400 and "password" in str(bad.json())
    signed = ld.post(
        f"/api/v1/certificates/{draft['id']}/sign/", {"password": F.PASSWORD}, format="json"
    )
    assert signed.status_code == 200, signed.content
    number = signed.json()["number"]
    assert signed.json()["state"] == "issued" and signed.json()["signed_by"] == lead.username
    assert signed.json()["verify_url"] == f"https://lab.example/verify/{number}/"

    one = op.get(f"/api/v1/certificates/{number}/").json()
    assert one["pdf_sha256"] == signed.json()["pdf_sha256"]
    pdf = op.get(f"/api/v1/certificates/{number}/pdf")
    body = b"".join(pdf.streaming_content)
    assert pdf.status_code == 200 and pdf["Content-Type"] == "application/pdf"
    assert hashlib.sha256(body).hexdigest() == one["pdf_sha256"] == pdf["X-Content-SHA256"]

    revoked = ld.post(
        f"/api/v1/certificates/{number}/revoke/",
        {"password": F.PASSWORD, "reason": "wrong profile", "prepare_replacement": True},
        format="json",
    )
    assert revoked.status_code == 200, revoked.content
    assert revoked.json()["state"] == "revoked" and revoked.json()["replacement_id"]
    assert revoked.json()["superseded_by"].startswith("draft")


def test_a_condition_that_fails_is_a_400_naming_it(operator):
    device, profile = F.make_device(), F.make_profile()
    tol = make_tolerance(device_model=device.device_model, profile=profile)
    run = make_done_run(device=device, profile=profile, bench=F.make_bench(in_calibration=False))
    resp = _client(operator).post(
        "/api/v1/certificates/issue/", {"run": run.pk, "tolerance": tol.pk}, format="json"
    )
    assert resp.status_code == 400 and "not in calibration" in str(resp.json())


def test_the_list_filters_by_state_verdict_and_serial(lead):
    a = make_issued(lead=lead, sigma_limit_deg=1.0)
    b = make_issued(lead=lead, sigma_limit_deg=0.1)
    c = _client(F.make_user(role=roles.MANAGER))
    numbers = lambda **q: {r["number"] for r in c.get("/api/v1/certificates/", q).json()["results"]}  # noqa: E731
    assert numbers(verdict="pass") == {a.number}
    assert numbers(verdict="fail") == {b.number}
    assert numbers(q=b.run.device.serial) == {b.number}
    assert numbers(state="issued") == {a.number, b.number}
    assert c.get("/api/v1/certificates/DE-1999-000001/").status_code == 404
