"""Every page and API endpoint declares which roles reach it; only a short list is public."""

import pytest
from django.urls import URLPattern, URLResolver, get_resolver

# Public or handled by their own framework checks (admin: is_staff; auth views: the login flow).
PUBLIC_PREFIXES = (
    "admin/",
    "i18n/",
    "login/",
    "logout/",
    "password_",
    "reset/",
    "healthz",
    "verify/",
    "api/schema/",
    "api/docs/",
)


def _walk(patterns, prefix=""):
    for p in patterns:
        route = prefix + str(p.pattern)
        if isinstance(p, URLResolver):
            yield from _walk(p.url_patterns, route)
        elif isinstance(p, URLPattern):
            yield route, p.callback


def _declares_roles(callback) -> bool:
    cls = getattr(callback, "view_class", None) or getattr(callback, "cls", None)
    for holder in (callback, cls):
        if holder is not None and (
            getattr(holder, "read_roles", None) or getattr(holder, "write_roles", None)
        ):
            return True
    return False


def test_every_non_public_route_declares_roles():
    missing = [
        route
        for route, cb in _walk(get_resolver().url_patterns)
        if not route.startswith(PUBLIC_PREFIXES) and not _declares_roles(cb)
    ]
    assert not missing, f"routes without read_roles/write_roles: {missing}"


@pytest.mark.django_db
def test_anonymous_requests_never_reach_a_non_public_page(client):
    for route, _cb in _walk(get_resolver().url_patterns):
        if route.startswith(PUBLIC_PREFIXES) or "<" in route or "(?P" in route:
            continue
        url = "/" + route.lstrip("^").rstrip("$")
        resp = client.get(url)
        assert resp.status_code in {301, 302, 401, 403, 404, 405}, (url, resp.status_code)
