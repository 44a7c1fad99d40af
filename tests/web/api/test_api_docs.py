"""The API documentation page works on a network with no route to a CDN."""

from __future__ import annotations

import re

import pytest
from django.contrib.staticfiles import finders
from django.urls import reverse

pytestmark = pytest.mark.django_db


def test_the_swagger_ui_is_served_from_our_own_static_files(clients, settings):
    resp = clients["qa_operator"].get(reverse("api-docs"))
    assert resp.status_code == 200
    html = resp.content.decode()
    assets = re.findall(r'(?:src|href)="([^"]+)"', html)
    assert any(a.endswith("swagger-ui-bundle.js") for a in assets), assets
    start = [a for a in assets if a.startswith(reverse("api-docs") + "?script")]
    # The start-up script is served by the docs view itself (no inline script under the CSP).
    assert len(start) == 1
    assert "SwaggerUIBundle" in clients["qa_operator"].get(start[0]).content.decode()
    for url in set(assets) - set(start):
        # Every script, style and icon is ours: no host, under STATIC_URL, and on disk.
        assert "://" not in url, url
        assert url.startswith("/" + settings.STATIC_URL.lstrip("/")), url
        path = url.split("?")[0][len("/" + settings.STATIC_URL.lstrip("/")) :]
        assert finders.find(path), f"{path} is not a static file"
