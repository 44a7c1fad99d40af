"""Auditors and managers read; no route lets them change anything, whatever the method.

Every route of the URL map (HTML pages and API endpoints, the Django admin aside) is sent
POST, PUT, PATCH and DELETE with real object ids, so a view that looks its object up before
checking the role is reached too. The expected answers come from the roles contract
(docs/ARCHITECTURE.md: "auditors read everything and change nothing"), not from the views.
"""

from __future__ import annotations

import re

import pytest
from django.apps import apps
from django.urls import URLPattern, URLResolver, get_resolver
from rest_framework.authtoken.models import Token
from rest_framework.test import APIClient

from dynerr_web.core import roles
from dynerr_web.core.models import AuditEntry
from tests.web import factories as F

pytestmark = pytest.mark.django_db

# Reached by anyone (their own checks) or the admin site (tested below). A user's own
# e-mail notification preference is personal, like their password (issue 12): readers set
# theirs too (tests/web/insight/notifications).
_SKIP = (
    "admin/",
    "i18n/",
    "login/",
    "logout/",
    "password_",
    "reset/",
    "verify/",
    "healthz",
    "api/schema/",
    "api/docs/",
    "api/v1/notification-preferences/",
)
# The HTML page of the same preference (its webhook sub-pages stay in the walk: leads only).
_OWN_EXACT = ("notifications/",)
_METHODS = ("post", "put", "patch", "delete")


def _walk(patterns, prefix=""):
    for p in patterns:
        route = prefix + str(p.pattern)
        if isinstance(p, URLResolver):
            yield from _walk(p.url_patterns, route)
        elif isinstance(p, URLPattern):
            yield route


def _ids(w) -> list[tuple[str, object]]:
    """(first path segment of a route, the id its first parameter takes)."""
    return [
        ("device-types", w.type.pk),
        ("device-models", w.model.pk),
        ("batches", w.batch.pk),
        ("devices", w.device.pk),
        ("benches", w.bench.pk),
        ("profiles", w.profile.pk),
        ("programs", w.program.pk),
        ("bench-runs", w.run.pk),
        ("runs", w.run.pk),
        ("raw-files", w.raw.pk),
        ("files", w.raw.pk),
        ("deterministic-series", w.series.pk),
        ("series", w.series.pk),
        ("sea-trials", w.trial.pk),
        ("tolerances", w.tolerance.pk),
        ("audit-entries", w.audit.pk),
        ("stats/batches", w.batch.pk),
        ("stats/devices", w.device.pk),
        ("certificates/prepare", w.done.pk),
        ("certificates", w.cert.pk),
    ]


def _url(route: str, w) -> str:
    path = route.replace("^", "").replace("$", "").removeprefix("api/v1/")
    first = next((v for k, v in _ids(w) if path.startswith(k + "/")), 1)
    params = re.findall(r"\(\?P<\w+>[^)]*\)|<[\w:]+>", route)
    values = [first, w.raw.pk]  # a certificate's raw file is its second parameter
    for i, p in enumerate(params):
        value = "csv" if "fmt" in p else values[min(i, 1)]
        route = route.replace(p, str(value), 1)
    return "/" + route.replace("^", "").replace("$", "")


def _counts() -> dict:
    labels = ("rawfiles", "registry", "lab", "testing", "certification", "insight")
    models = [m for label in labels for m in apps.get_app_config(label).get_models()]
    return {m._meta.label: m.objects.count() for m in models} | {
        "audit": AuditEntry.objects.count()
    }


@pytest.mark.slow  # > 10 s (--durations)
@pytest.mark.parametrize("role", [roles.AUDITOR, roles.MANAGER])
@pytest.mark.parametrize("auth", ["session", "token"])
def test_a_reader_cannot_write_through_any_route(everything, role, auth):
    user = F.make_user(role=role)
    client = APIClient()
    if auth == "session":
        client.force_login(user)
    else:
        client.credentials(HTTP_AUTHORIZATION=f"Token {Token.objects.create(user=user).key}")
    routes = [
        r
        for r in _walk(get_resolver().url_patterns)
        if not r.startswith(_SKIP) and r not in _OWN_EXACT
    ]
    before = _counts()
    wrong = []
    for route in routes:
        url = _url(route, everything)
        for method in _METHODS:
            resp = getattr(client, method)(
                url, {"name": "x", "password": F.PASSWORD, "reason": "x"}, format="multipart"
            )
            if resp.status_code not in (403, 405):
                wrong.append((method, url, resp.status_code))
    # The token API client cannot reach the session-only HTML pages at all: 302 to login.
    if auth == "token":
        wrong = [w for w in wrong if not (w[2] == 302 and not w[1].startswith("/api/"))]
    assert wrong == [], wrong
    assert _counts() == before


@pytest.mark.parametrize("role", [r for r in roles.ALL_ROLES if r != roles.ADMIN])
def test_staff_status_without_the_admin_role_does_not_open_the_admin(client, role):
    # Demo and imported users may carry is_staff; the admin site follows the role only.
    user = F.make_user(role=role, is_staff=True)
    client.force_login(user)
    assert client.get("/admin/").status_code == 302
    assert client.get("/admin/auth/user/").status_code == 302
    assert client.post("/admin/auth/group/add/", {"name": "x"}).status_code == 302
