"""Under the Content-Security-Policy the pages still work in Chromium: plots are drawn, the
language switch submits, the API docs load, and the browser reports no CSP violation."""

from __future__ import annotations

import pytest

from dynerr_web.core import roles
from tests.web import factories as F

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True, reset_sequences=True)]


def _watch(page) -> list[str]:
    problems: list[str] = []
    # A resource that failed is reported by URL below (Chromium's console line has none);
    # the browser's own /favicon.ico probe on pages without an icon link is not ours.
    page.on(
        "console",
        lambda m: (
            problems.append(m.text)
            if (m.type == "error" and not m.text.startswith("Failed to load resource"))
            or "Content Security Policy" in m.text
            else None
        ),
    )
    page.on("pageerror", lambda e: problems.append(str(e)))
    page.on(
        "response",
        lambda r: (
            problems.append(f"{r.status} {r.url}")
            if r.status >= 400 and not r.url.endswith("/favicon.ico")
            else None
        ),
    )
    return problems


def test_pages_work_under_the_policy(
    live_server, browser, media_root, django_capture_on_commit_callbacks
):
    with django_capture_on_commit_callbacks(execute=True):
        run, _ = F.make_run(program=F.make_program(duration_s=300))
    admin = F.make_user(role=roles.ADMIN, username="csp-admin")
    admin.is_staff = True
    admin.save()
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    problems = _watch(page)
    page.goto(f"{live_server.url}/login/")
    page.fill("#id_username", admin.username)
    page.fill("#id_password", F.PASSWORD)
    page.click("button[type=submit]")
    page.wait_for_url(f"{live_server.url}/")

    # plotly.js under script-src 'self' (and its run-time styles under style-src).
    page.goto(f"{live_server.url}/runs/{run.pk}/")
    page.locator("#plot-psd").scroll_into_view_if_needed()  # drawn once in view
    page.locator("#plot-psd.js-plotly-plot").wait_for()  # plotly.js is loaded then
    assert page.locator("#plot-psd .main-svg").count() >= 1

    # The language switch: the inline onchange handler moved to static/js/base.js.
    with page.expect_navigation():
        page.select_option("select[name=language]", "ru")
    assert page.evaluate("() => document.documentElement.lang") == "ru"
    with page.expect_navigation():
        page.select_option("select[name=language]", "en")
    assert page.evaluate("() => document.documentElement.lang") == "en"

    # Swagger UI: its start-up script is a file of the split view, not inline.
    page.goto(f"{live_server.url}/api/docs/")
    page.locator(".swagger-ui .info").wait_for()

    page.goto(f"{live_server.url}/stats/")
    page.goto(f"{live_server.url}/admin/")
    page.locator("#content").wait_for()
    page.goto(f"{live_server.url}/verify/")
    assert problems == [], problems
