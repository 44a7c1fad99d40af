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


class _SharedChromium:
    """One Playwright and one Chromium for a run of consecutive browser tests.

    Starting Playwright and launching Chromium costs seconds a test; each test still gets a
    browser with no context (no page, cookie or storage) of another test's: its contexts are
    closed when it ends. While they live, Playwright's event loop runs in this thread, and
    Django refuses ORM calls there unless DJANGO_ALLOW_ASYNC_UNSAFE is set (as every browser
    test sets it for its own body); so the browser is closed, and the variable restored, as
    soon as the next test is not a browser test (``pytest_runtest_teardown``), before any
    other test's fixtures run.
    """

    def __init__(self) -> None:
        self._pw = None
        self._manager = None
        self._browser = None
        self._env: str | None = None

    def get(self):
        if self._browser is not None and not self._browser.is_connected():
            self.close()  # a test crashed it: the next one starts afresh
        if self._browser is None:
            from playwright import sync_api

            self._env = os.environ.get("DJANGO_ALLOW_ASYNC_UNSAFE")
            os.environ["DJANGO_ALLOW_ASYNC_UNSAFE"] = "true"
            self._manager = sync_api.sync_playwright()
            self._pw = self._manager.__enter__()
            b = self._pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            _patient(b)
            self._browser = b
        return self._browser

    def reset(self) -> None:
        """Close every context a test left open (its pages, cookies and storage)."""
        if self._browser is not None and self._browser.is_connected():
            for ctx in list(self._browser.contexts):
                ctx.close()

    def close(self) -> None:
        if self._manager is None:
            return
        try:
            if self._browser is not None and self._browser.is_connected():
                self._browser.close()
        finally:
            self._manager.__exit__(None, None, None)
            self._manager = self._pw = self._browser = None
            if self._env is None:
                os.environ.pop("DJANGO_ALLOW_ASYNC_UNSAFE", None)
            else:
                os.environ["DJANGO_ALLOW_ASYNC_UNSAFE"] = self._env


_CHROMIUM = _SharedChromium()


@pytest.fixture
def browser(monkeypatch):
    # Playwright's sync API runs an event loop in this thread; the test's own ORM calls are
    # still synchronous and single-threaded with the live server's requests held or idle.
    if not CHROMIUM.exists():
        if os.environ.get("CI") == "true":
            pytest.fail(f"{CHROMIUM} is missing on CI: apt-get install -y chromium")
        pytest.skip(f"{CHROMIUM} is absent (apt-get install -y chromium)")
    b = _CHROMIUM.get()  # first: the variable stays set while the shared browser lives
    monkeypatch.setenv("DJANGO_ALLOW_ASYNC_UNSAFE", "true")
    try:
        yield b
    finally:
        _CHROMIUM.reset()


@pytest.hookimpl(trylast=True)
def pytest_runtest_teardown(item, nextitem):
    """After a test's fixtures are torn down: close the shared Chromium unless the next test
    uses it too (see :class:`_SharedChromium`)."""
    if nextitem is None or "browser" not in getattr(nextitem, "fixturenames", ()):
        _CHROMIUM.close()


def pytest_sessionfinish(session):
    _CHROMIUM.close()


@pytest.fixture(scope="session")
def _signing_key(tmp_path_factory):
    """One self-signed demo key for the browser tests (RSA key generation is the slow part)."""
    from tests.web.certification.factories import make_key

    return make_key(tmp_path_factory.mktemp("signing"))


@pytest.fixture
def lab_key(settings, media_root, _signing_key):
    """The laboratory's signing key in the settings, and an empty cache (the throttles)."""
    from django.core.cache import cache

    settings.CERT_SIGNING_P12 = str(_signing_key)
    settings.CERT_SIGNING_P12_PASSWORD = "demo"
    cache.clear()
    return settings.CERT_SIGNING_P12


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
