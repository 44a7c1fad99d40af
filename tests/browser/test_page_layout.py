"""Pages keep to the window's width whatever the files they show (Chromium via Playwright)."""

from __future__ import annotations

import pytest

from dynerr_web.core import roles
from tests.web import factories as F

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True, reset_sequences=True)]


def test_the_preview_of_a_log_with_long_lines_does_not_widen_the_page(
    live_server, browser, real_data, media_root
):
    # The Seapath 330 log's GGA/RMC lines are ~90 characters; shown as "first rows" beside the
    # device log's preview they used to push the page 150 px past a 1400 px window.
    s330 = real_data / "openrvdas-nbp1406" / "NBP1406_s330-2014-08-01.log"
    qa = F.make_user(role=roles.QA_OPERATOR, username="qa-layout")
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    page.goto(f"{live_server.url}/login/")
    page.fill("#id_username", qa.username)
    page.fill("#id_password", F.PASSWORD)
    page.click("button[type=submit]")
    page.wait_for_url(f"{live_server.url}/")

    page.goto(f"{live_server.url}/runs/new/")
    page.set_input_files("#id_bench_log", str(s330))
    page.locator(f'[data-preview-file="{s330.name}"]').wait_for()
    width = page.evaluate("() => [document.documentElement.scrollWidth, window.innerWidth]")
    assert width[0] <= width[1], width
