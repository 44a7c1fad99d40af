"""Issue 11 item 1: the language is chosen before logging in (login and verification pages)."""

import pytest
from django.conf import settings
from django.urls import reverse

pytestmark = pytest.mark.django_db


def test_an_anonymous_visitor_switches_to_russian_on_the_login_page(client):
    resp = client.post(reverse("set_language"), {"language": "ru", "next": "/login/"})
    assert resp.status_code == 302 and resp["Location"] == "/login/"
    assert resp.cookies[settings.LANGUAGE_COOKIE_NAME].value == "ru"
    page = client.get("/login/").content.decode()
    assert '<html lang="ru">' in page


def test_an_anonymous_visitor_switches_language_on_the_public_verify_page(client):
    url = reverse("certificates:verify_lookup")
    resp = client.post(reverse("set_language"), {"language": "ru", "next": url})
    assert resp.status_code == 302 and resp["Location"] == url


def test_the_switch_never_redirects_off_site(client):
    resp = client.post(reverse("set_language"), {"language": "ru", "next": "https://evil.example/"})
    assert resp.status_code == 302 and not resp["Location"].startswith("https://evil")


def test_the_selector_has_no_inline_handler(client):
    page = client.get("/login/").content.decode()
    assert "onchange=" not in page and "js/base.js" in page  # select[data-autosubmit]
