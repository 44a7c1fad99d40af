"""Each role reaches only what it may: pages and API endpoints of certificates and the trail.

Writes are sent empty: a role that is let in gets 400 (or a redirect back with a message),
one that is not gets 403 before anything is validated, so the matrix changes nothing.
"""

import pytest
from django.test import Client
from django.urls import reverse
from rest_framework.authtoken.models import Token
from rest_framework.test import APIClient

from dynerr_web.core.roles import ADMIN, ALL_ROLES, AUDITOR, EVERYONE, LEADS, QA, QA_LEAD
from tests.web import factories as F

from .factories import make_draft, make_issued

pytestmark = pytest.mark.django_db

RAW = ("qa_operator", QA_LEAD, AUDITOR, ADMIN)
TRAIL = (QA_LEAD, AUDITOR, ADMIN)  # the lead answers for the records (issue 17)
SIGNERS = (QA_LEAD,)


@pytest.fixture
def world(db):
    cert = make_issued()
    draft = make_draft()
    return {
        "cert": cert,
        "draft": draft,
        "raw": cert.figures["raw_files"][0]["id"],
        "run": draft.run,
    }


def _html(world):
    c, d = world["cert"], world["draft"]
    return [
        ("get", reverse("certificates:list"), EVERYONE, {200}),
        ("get", reverse("certificates:certificate_detail", args=[c.pk]), EVERYONE, {200}),
        ("get", reverse("certificates:certificate_detail", args=[d.pk]), EVERYONE, {200}),
        ("get", reverse("certificates:pdf", args=[c.pk]), EVERYONE, {200}),
        ("get", reverse("certificates:dcc", args=[c.pk]), EVERYONE, {200}),
        ("get", reverse("certificates:raw", args=[c.pk, world["raw"]]), RAW, {200}),
        ("get", reverse("certificates:prepare", args=[world["run"].pk]), QA, {200}),
        ("post", reverse("certificates:prepare", args=[world["run"].pk]), QA, {400}),
        ("post", reverse("certificates:sign", args=[d.pk]), SIGNERS, {400}),
        ("post", reverse("certificates:revoke", args=[c.pk]), SIGNERS, {400}),
        ("post", reverse("certificates:discard", args=[d.pk]), QA, {302}),
        ("get", reverse("certificates:tolerance_list"), EVERYONE, {200}),
        ("get", reverse("certificates:tolerance_new"), LEADS, {200}),
        ("post", reverse("certificates:tolerance_new"), LEADS, {400}),
        ("get", reverse("certificates:audit"), TRAIL, {200}),
        ("get", reverse("certificates:audit_export", args=["csv"]), TRAIL, {200}),
    ]


def test_each_role_on_each_page(world):
    users = {r: F.make_user(role=r) for r in ALL_ROLES}
    users["none"] = F.make_user(role=None)
    for method, url, allowed, ok in _html(world):
        for who, user in users.items():
            client = Client()
            client.force_login(user)
            resp = getattr(client, method)(url, {})
            if who in allowed:
                assert resp.status_code in ok, (who, method, url, resp.status_code)
            else:
                assert resp.status_code == 403, (who, method, url, resp.status_code)
        anon = getattr(Client(), method)(url, {})
        assert anon.status_code in (302, 403), (url, anon.status_code)
        if anon.status_code == 302:
            assert reverse("login") in anon["Location"]


def test_the_verification_page_is_public(world):
    resp = Client().get(reverse("certificates:verify", args=[world["cert"].number]))
    assert resp.status_code == 200


def _api(world):
    c, d = world["cert"], world["draft"]
    return [
        ("get", "/api/v1/certificates/", EVERYONE, {200}),
        ("get", f"/api/v1/certificates/{c.number}/", EVERYONE, {200}),
        ("get", f"/api/v1/certificates/{d.pk}/", EVERYONE, {200}),
        ("get", f"/api/v1/certificates/{c.number}/pdf", EVERYONE, {200}),
        ("get", f"/api/v1/certificates/{c.number}/pdf/", EVERYONE, {200}),
        ("post", "/api/v1/certificates/issue/", QA, {400}),
        ("post", f"/api/v1/certificates/{d.pk}/sign/", SIGNERS, {400}),
        ("post", f"/api/v1/certificates/{c.number}/revoke/", SIGNERS, {400}),
        ("get", "/api/v1/tolerances/", EVERYONE, {200}),
    ]


def test_each_role_on_each_api_endpoint(world):
    clients = {}
    for role in (*ALL_ROLES, None):
        user = F.make_user(role=role)
        cl = APIClient()
        cl.credentials(HTTP_AUTHORIZATION=f"Token {Token.objects.create(user=user).key}")
        clients[role or "none"] = cl
    for method, url, allowed, ok in _api(world):
        for who, cl in clients.items():
            resp = getattr(cl, method)(url, {}, format="json") if method == "post" else cl.get(url)
            if who in allowed:
                assert resp.status_code in ok, (who, url, resp.status_code)
            else:
                assert resp.status_code == 403, (who, url, resp.status_code)
        assert getattr(APIClient(), method)(url).status_code in (401, 403)


def test_auditors_may_write_nothing():
    for table in (_html, _api):
        for method, _url, allowed, _ok in table(
            {"cert": _Stub(), "draft": _Stub(), "raw": 1, "run": _Stub()}
        ):
            if method != "get":
                assert AUDITOR not in allowed


class _Stub:
    pk = 1
    number = "DE-2026-000001"
