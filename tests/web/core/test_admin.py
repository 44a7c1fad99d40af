"""The Django admin is the admin role's: every model registered, immutable ones read-only."""

from __future__ import annotations

import pytest
from django.apps import apps
from django.contrib import admin

from dynerr_web.core import roles
from tests.web import factories as F

pytestmark = pytest.mark.django_db

DOMAIN = ("rawfiles", "registry", "lab", "testing", "core")
READ_ONLY = (
    "rawfiles.rawfile",
    "testing.analysisresult",
    "testing.benchrunrawfile",
    "testing.seatrialrawfile",
    "testing.runreference",
    "core.auditentry",
    "core.auditcapture",
)


def test_every_domain_model_is_registered():
    missing = [
        m._meta.label
        for label in DOMAIN
        for m in apps.get_app_config(label).get_models()
        if not admin.site.is_registered(m)
    ]
    assert not missing


def test_only_the_admin_role_reaches_the_admin(client):
    for role in roles.ALL_ROLES:
        user = F.make_user(role=role)
        client.force_login(user)
        status = client.get("/admin/").status_code
        assert status == (200 if role == roles.ADMIN else 302), role
        client.logout()


def test_immutable_records_are_read_only_in_the_admin(client, rf):
    user = F.make_user(role=roles.ADMIN)
    request = rf.get("/admin/")
    request.user = user
    for label in READ_ONLY:
        model_admin = admin.site._registry[apps.get_model(label)]
        assert model_admin.has_view_permission(request)
        assert not model_admin.has_add_permission(request)
        assert not model_admin.has_change_permission(request)
        assert not model_admin.has_delete_permission(request)
    client.force_login(user)
    assert client.get("/admin/rawfiles/rawfile/").status_code == 200
    assert client.get("/admin/testing/benchrun/").status_code == 200
    assert client.get("/admin/auth/user/").status_code == 200


def test_the_old_raw_file_admin_address_redirects_to_the_rawfiles_app(admin_client):
    response = admin_client.get("/admin/benchruns/rawfile/12/change/?x=1")
    assert response.status_code == 301
    assert response["Location"] == "/admin/rawfiles/rawfile/12/change/?x=1"


def test_the_old_raw_file_admin_list_address_redirects_too(admin_client):
    response = admin_client.get("/admin/benchruns/rawfile/")
    assert response.status_code == 301
    assert response["Location"] == "/admin/rawfiles/rawfile/"


@pytest.mark.parametrize(
    ("old", "new"),
    [
        ("/admin/benchruns/benchrun/7/change/", "/admin/testing/benchrun/7/change/"),
        ("/admin/devices/device/", "/admin/registry/device/"),
        ("/admin/standards/impactreview/?q=x", "/admin/certification/impactreview/?q=x"),
        ("/admin/stats/nonconformance/", "/admin/insight/nonconformance/"),
    ],
)
def test_an_admin_address_from_before_the_contexts_redirects(admin_client, old, new):
    response = admin_client.get(old)
    assert response.status_code == 301
    assert response["Location"] == new
