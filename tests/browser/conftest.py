"""Fixtures of the browser tests: Debian's chromium driven by Playwright, and a private
media folder per test."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

CHROMIUM = Path("/usr/bin/chromium")
# No first-run, sync or background networking: this machine's closed network refuses them.
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


# Every wait of a page (navigation, locator, expect_response) is polled by Playwright; its
# deadline is generous so that a verdict never depends on the machine's load (30 s by default
# in Playwright, which a loaded 2-core machine can miss). A wait that should fail still fails.
PAGE_TIMEOUT_MS = 180_000


def _patient(b) -> None:
    """New pages and contexts of `b` wait up to PAGE_TIMEOUT_MS."""
    new_context, new_page = b.new_context, b.new_page

    def _context(*args, **kwargs):
        ctx = new_context(*args, **kwargs)
        ctx.set_default_timeout(PAGE_TIMEOUT_MS)
        ctx.set_default_navigation_timeout(PAGE_TIMEOUT_MS)
        return ctx

    def _page(*args, **kwargs):
        page = new_page(*args, **kwargs)
        page.set_default_timeout(PAGE_TIMEOUT_MS)
        page.set_default_navigation_timeout(PAGE_TIMEOUT_MS)
        return page

    b.new_context, b.new_page = _context, _page


@pytest.fixture
def browser(monkeypatch):
    # Playwright's sync API runs an event loop in this thread; the test's own ORM calls are
    # still synchronous and single-threaded with the live server's requests held or idle.
    monkeypatch.setenv("DJANGO_ALLOW_ASYNC_UNSAFE", "true")
    if not CHROMIUM.exists():
        if os.environ.get("CI") == "true":
            pytest.fail(f"{CHROMIUM} is missing on CI: apt-get install -y chromium")
        pytest.skip(f"{CHROMIUM} is absent (apt-get install -y chromium)")
    from playwright import sync_api

    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        _patient(b)
        try:
            yield b
        finally:
            b.close()


@pytest.fixture
def media_root(settings, tmp_path):
    settings.MEDIA_ROOT = tmp_path / "media"
    settings.MEDIA_ROOT.mkdir()
    return settings.MEDIA_ROOT


def signed_in_page(
    browser,
    base_url: str,
    user,
    *,
    lang: str = "en",
    password: str | None = None,
    viewport: dict | None = None,
):
    """A new context in `lang` (and `viewport`, if given) and its page, signed in as `user` at
    `base_url`: ``(ctx, page)``."""
    from tests.web import factories as F

    ctx = browser.new_context(**({"viewport": viewport} if viewport else {}))
    ctx.add_cookies([{"name": "django_language", "value": lang, "url": base_url}])
    page = ctx.new_page()
    sign_in(page, base_url, user, password=password or F.PASSWORD)
    return ctx, page


def sign_in(page, base_url: str, user, *, password: str | None = None) -> None:
    """Sign `page` in as `user` through the login form and wait for the home page."""
    from tests.web import factories as F

    page.goto(f"{base_url}/login/")
    page.fill("#id_username", user.get_username())
    page.fill("#id_password", password or F.PASSWORD)
    page.click("button[type=submit]")
    page.wait_for_url(f"{base_url}/")
