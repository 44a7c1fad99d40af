"""Every response carries a Content-Security-Policy without inline scripts and a
Permissions-Policy; the session cookie is a browser-session cookie; the API says 401."""

from __future__ import annotations

import re

import pytest
from django.urls import reverse

from dynerr_web.core import roles
from tests.web import factories as F

pytestmark = pytest.mark.django_db


def _csp(resp) -> dict[str, list[str]]:
    out = {}
    for part in resp["Content-Security-Policy"].split(";"):
        name, *values = part.split()
        out[name] = values
    return out


@pytest.mark.parametrize("url", ["/login/", "/verify/", "/healthz", "/api/v1/me/"])
def test_every_response_has_a_strict_script_policy(client, url):
    resp = client.get(url)
    csp = _csp(resp)
    assert "'unsafe-inline'" not in csp["script-src"] and "'unsafe-eval'" not in csp["script-src"]
    assert csp["object-src"] == ["'none'"] and csp["frame-ancestors"] == ["'none'"]
    assert "camera=()" in resp["Permissions-Policy"]
    assert "geolocation=()" in resp["Permissions-Policy"]


def test_the_nonce_is_new_for_every_request(client):
    a = _csp(client.get("/login/"))["script-src"]
    b = _csp(client.get("/login/"))["script-src"]
    assert a != b and all(n.startswith("'nonce-") for n in (a[-1], b[-1]))


def test_pages_carry_no_inline_script_or_handler(client):
    client.force_login(F.make_user(role=roles.ADMIN))
    for url in ("/", "/login/", reverse("certificates:verify_lookup"), "/runs/", "/stats/"):
        html = client.get(url, follow=True).content.decode()
        # Only data blocks (json_script) and script files; no on…= handler attributes.
        inline = re.findall(r"<script(?![^>]*\bsrc=)(?![^>]*application/json)[^>]*>", html)
        assert inline == [], url
        assert not re.search(r"\son[a-z]+\s*=\s*\"", html), url


def test_the_session_cookie_dies_with_the_browser(client):
    user = F.make_user(role=roles.QA_OPERATOR, username="op")
    resp = client.post("/login/", {"username": "op", "password": F.PASSWORD})
    assert resp.status_code == 302, user
    morsel = resp.cookies["sessionid"]
    assert morsel["expires"] == "" and morsel["max-age"] == ""  # no persistent cookie


def test_an_idle_session_expires(client, settings):
    settings.SESSION_COOKIE_AGE = 60
    client.force_login(F.make_user(role=roles.QA_OPERATOR))
    assert client.get("/runs/").status_code == 200
    from datetime import timedelta

    from django.contrib.sessions.models import Session
    from django.utils import timezone

    Session.objects.update(expire_date=timezone.now() - timedelta(seconds=1))
    resp = client.get("/runs/")
    assert resp.status_code == 302 and "/login/" in resp["Location"]


@pytest.mark.parametrize("url", ["/api/v1/bench-runs/", "/api/v1/me/", "/api/v1/certificates/"])
def test_the_api_answers_401_with_www_authenticate_to_a_stranger(client, url):
    resp = client.get(url)
    assert resp.status_code == 401
    assert resp["WWW-Authenticate"] == "Token"


def test_a_bad_token_is_a_401_too(client):
    resp = client.get("/api/v1/me/", HTTP_AUTHORIZATION="Token nope")
    assert resp.status_code == 401 and resp["WWW-Authenticate"] == "Token"


def test_healthz_answers_any_host_over_plain_http(client, settings):
    # Production: a strict host list and an HTTPS redirect; the healthcheck has neither.
    settings.ALLOWED_HOSTS = ["dynerr.example.com"]
    settings.SECURE_SSL_REDIRECT = True
    resp = client.get("/healthz", HTTP_HOST="127.0.0.1:8000")
    assert resp.status_code == 200 and resp.json() == {"status": "ok"}
    assert client.get("/login/", HTTP_HOST="127.0.0.1:8000").status_code == 400
