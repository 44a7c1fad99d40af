"""axe-core (npm package ``axe-core``, installed into tests/browser/node_modules from
tests/browser/package.json when missing) on the main pages of each role reports no
WCAG 2.0/2.1 A or AA violation. The pages are loaded in Debian's Chromium through Playwright
and ``axe.min.js`` is injected into each; the violations are listed by rule, page and node."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from dynerr_web.core import roles
from tests.browser.conftest import sign_in
from tests.web import factories as F
from tests.web.certification.factories import make_draft

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True)]

HERE = Path(__file__).resolve().parent
AXE = HERE / "node_modules" / "axe-core" / "axe.min.js"
TAGS = ["wcag2a", "wcag2aa", "wcag21a", "wcag21aa"]


@pytest.fixture(scope="session")
def axe_source() -> str:
    if not AXE.exists():
        npm = shutil.which("npm")
        if npm is None:
            pytest.skip("npm is absent: cannot install axe-core")
        subprocess.run(
            [npm, "install", "--prefix", str(HERE), "--no-audit", "--no-fund"],
            check=True,
            capture_output=True,
            timeout=300,
        )
    return AXE.read_text(encoding="utf-8")


def _violations(page, axe_source: str) -> list[dict]:
    page.add_script_tag(content=axe_source)
    result = page.evaluate(
        "tags => axe.run(document, {runOnly: {type: 'tag', values: tags}})"
        ".then(r => r.violations.map(v => ({id: v.id, impact: v.impact, help: v.help,"
        " nodes: v.nodes.slice(0, 3).map(n => n.target.join(' ') + ' :: '"
        " + (n.failureSummary || '').slice(0, 160))})))",
        TAGS,
    )
    return result


def test_main_pages_of_each_role_have_no_wcag_aa_violation(
    live_server, browser, axe_source, lab_key, settings
):
    settings.SITE_URL = live_server.url
    draft = make_draft(
        operator=F.make_user(role=roles.QA_OPERATOR, first_name="Olga", last_name="Petrova")
    )
    run, device = draft.run, draft.run.device
    users = {
        roles.QA_OPERATOR: F.make_user(role=roles.QA_OPERATOR, username="op"),
        roles.QA_LEAD: F.make_user(role=roles.QA_LEAD, username="lead"),
        roles.MANAGER: F.make_user(role=roles.MANAGER, username="mgr"),
        roles.AUDITOR: F.make_user(role=roles.AUDITOR, username="aud"),
    }
    common = [
        "/",
        "/runs/",
        f"/runs/{run.pk}/",
        "/devices/",
        f"/devices/{device.pk}/",
        "/batches/",
        f"/batches/{device.batch_id}/",
        "/device-models/",
        f"/certificates/{draft.pk}/",
        "/no-such-page/",
    ]
    pages = {
        roles.QA_OPERATOR: [*common, "/runs/new/", "/benches/"],
        roles.QA_LEAD: [
            *common,
            f"/devices/{device.pk}/edit/",
            f"/batches/{device.batch_id}/import/",
            "/benches/new/",
        ],
        roles.MANAGER: [*common, "/runs/new/"],  # a 403 page too
        roles.AUDITOR: [*common, "/audit/", "/benches/"],
    }
    base = live_server.url
    found: dict[str, list] = {}
    # bypass_csp: the checker is injected as an inline script, which the app's own
    # Content-Security-Policy (nonce-only script-src) rightly refuses.
    ctx = browser.new_context(viewport={"width": 1280, "height": 900}, bypass_csp=True)
    page = ctx.new_page()
    # The checker itself finds a known violation (the truth: an image without alt text and
    # grey #999 text on white, 2.8:1).
    page.set_content(
        '<html lang="en"><head><title>t</title></head><body><main>'
        '<img src="x.png"><p style="color:#999">faint</p></main></body></html>'
    )
    assert {"image-alt", "color-contrast"} <= {v["id"] for v in _violations(page, axe_source)}
    page.goto(f"{base}/login/")
    if v := _violations(page, axe_source):
        found["anonymous /login/"] = v
    for role, urls in pages.items():
        ctx.clear_cookies()
        sign_in(page, base, users[role])
        for url in urls:
            page.goto(base + url)
            page.wait_for_load_state("networkidle")
            if v := _violations(page, axe_source):
                found[f"{role} {url}"] = v
    ctx.close()
    assert found == {}, json.dumps(found, indent=1, ensure_ascii=False)


def test_a_phone_sees_sigma_and_the_reference_is_drawn_above_the_device(
    live_server, browser, lab_key, settings, tmp_path
):
    draft = make_draft()
    run = draft.run
    auditor = F.make_user(role=roles.AUDITOR, username="aud-phone")
    ctx = browser.new_context(viewport={"width": 390, "height": 844})
    page = ctx.new_page()
    sign_in(page, live_server.url, auditor)
    page.goto(f"{live_server.url}/runs/")
    sigma = page.locator("[data-table=runs] thead a.sort", has_text="σ, °")
    box = sigma.bounding_box()
    # The σ header lies inside the phone's 390 px without scrolling the table.
    page.screenshot(path=str(tmp_path / "phone-runs.png"), full_page=True)
    assert box is not None and box["x"] + box["width"] <= 390
    page.goto(f"{live_server.url}/runs/{run.pk}/")
    page.locator("#plot-series").scroll_into_view_if_needed()  # drawn once in view
    page.wait_for_function(
        "() => { const g = document.getElementById('plot-series');"
        " return g && g.data && g.data.length >= 3; }",
    )
    names = page.evaluate(
        "() => document.getElementById('plot-series').data"
        ".filter(t => t.yaxis !== 'y2').map(t => t.name)"
    )
    # Plotly draws traces in order: the last one is on top.
    assert names[-1].startswith("reference") and names[0] == "device"
    ctx.close()
