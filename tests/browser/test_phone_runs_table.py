"""On a phone (390 × 844) the runs table keeps σ and status in view, in English and Russian:
the secondary columns give way, and what is left fits the width without scrolling the table."""

from __future__ import annotations

import datetime as dt

import pytest
from django.conf import settings as django_settings
from django.utils import timezone

from dynerr_web.core import roles
from dynerr_web.testing.benchruns.models import BenchRun, Status
from tests.browser.conftest import sign_in
from tests.web import factories as F
from tests.web.certification.factories import make_done_run

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True, reset_sequences=True)]

PHONE = {"width": 390, "height": 844}


def _column(page, key: str) -> int:
    """The 0-based index of the runs table's column whose header sorts by `key`."""
    return page.evaluate(
        """key => [...document.querySelectorAll('[data-table=runs] thead th')]
             .findIndex(th => th.querySelector('a.sort[href*="sort=' + key + '"],'
                                                + 'a.sort[href*="sort=-' + key + '"]'))""",
        key,
    )


def _cells_in_view(page, index: int) -> list[dict]:
    """Header and body cells of column `index` with their box (page coordinates)."""
    return page.evaluate(
        """i => [...document.querySelectorAll('[data-table=runs] tr')].map(tr => {
             const c = tr.children[i]; if (!c) return null;
             const r = c.getBoundingClientRect(), s = getComputedStyle(c);
             return {text: c.innerText.trim(), left: r.left, right: r.right,
                     width: r.width, shown: s.display !== 'none' && s.visibility !== 'hidden'};
           }).filter(Boolean)""",
        index,
    )


@pytest.mark.parametrize("lang", ["en", "ru"])
def test_a_phone_sees_sigma_and_status_of_every_run(
    live_server, browser, media_root, lang, tmp_path
):
    # Long names and every badge the status and checks cells can carry, as a lab's list has.
    model = F.make_device_model(name="Gyrocompass GC-80 Marine Navigator Extended Edition")
    done = make_done_run(device=F.make_device(device_model=model, serial="SN-2024-000123456"))
    flagged = make_done_run(
        device=F.make_device(device_model=model, serial="SN-2024-000123457"), motion_valid=False
    )
    queued = make_done_run(device=F.make_device(device_model=model, serial="SN-2024-000123458"))
    # One still waiting for a worker (its "waiting" badge beside the status).
    BenchRun.objects.filter(pk=queued.pk).update(
        status=Status.QUEUED, queued_at=timezone.now() - dt.timedelta(hours=1)
    )
    auditor = F.make_user(role=roles.AUDITOR, username=f"aud-phone-{lang}")
    ctx = browser.new_context(viewport=PHONE)
    ctx.add_cookies(
        [{"name": django_settings.LANGUAGE_COOKIE_NAME, "value": lang, "url": live_server.url}]
    )
    page = ctx.new_page()
    sign_in(page, live_server.url, auditor)
    page.goto(f"{live_server.url}/runs/")
    assert page.evaluate("() => document.documentElement.lang") == lang
    page.screenshot(path=str(tmp_path / f"phone-runs-{lang}.png"), full_page=True)
    for key in ("sigma", "status"):
        index = _column(page, key)
        assert index >= 0, key
        cells = _cells_in_view(page, index)
        assert len(cells) == 4, cells  # the header and three runs
        for cell in cells:
            # Shown, not squeezed to nothing, and inside the 390 px without scrolling.
            assert cell["shown"] and cell["width"] >= 20, (key, cell)
            assert cell["left"] >= 0 and cell["right"] <= PHONE["width"], (key, cell)
    # The whole page keeps to the phone's width.
    width = page.evaluate("() => [document.documentElement.scrollWidth, window.innerWidth]")
    assert width[0] <= width[1], width
    ctx.close()
    assert done.pk and flagged.pk
