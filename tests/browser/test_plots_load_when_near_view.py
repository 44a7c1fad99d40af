"""plotly.js is off the critical path (issue 17 item 8): no page names it in a <script> tag;
static/js/plotdraw.js requests it once, when the first figure comes near the viewport, and draws
the figures as they are scrolled to. Until then each figure shows a "Loading plot…" box of its
own size (nothing moves when it is drawn) and the page's numbers are there without plotly.
Without IntersectionObserver every figure is drawn at once; a bundle that cannot be loaded says
so in the figure's box. In English and Russian."""

from __future__ import annotations

import re

import pytest
from django.contrib.auth.models import Group
from django.urls import reverse

from dynerr_web.core import roles
from tests.browser.conftest import signed_in_page
from tests.web import factories as F
from tests.web.certification.factories import make_done_run
from tests.web.insight.stats.world import World, seed_group

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True, reset_sequences=True)]

PLOTS = "[data-plot], [data-stats-plot]"
PLOTLY = re.compile(r"/static/vendor/plotly/plotly-dynerr\.min(\.[0-9a-f]{12})?\.js$")
LOADING = {"en": "Loading plot…", "ru": "Загрузка графика…"}
FAILED = {
    "en": "The plot could not be loaded (plots.load_failed)",
    "ru": "Не удалось загрузить график (plots.load_failed)",
}
# Short enough that the first figure of either page starts below the viewport and its margin.
VIEWPORT = {"width": 1280, "height": 420}


@pytest.fixture
def lab(media_root):
    """A finished run with its analysis, and a statistics world of one group (the dashboard's
    σ histogram, box plot and control chart)."""
    for name in (roles.QA_OPERATOR, roles.MANAGER, roles.AUDITOR):
        Group.objects.get_or_create(name=name)
    run = make_done_run()
    world = World()
    seed_group(world, [0.2 + 0.01 * i for i in range(12)], batch=world.batch("B-LAZY"))
    return {
        "run": run,
        "pages": {
            "dashboard": reverse("stats:dashboard"),
            "run": reverse("benchruns:run_detail", args=[run.pk]),
        },
        # The numbers each page must show without plotly (read from the database).
        "numbers": {
            "dashboard": ('[data-figure="tested"]', None),
            "run": ("[data-sigma]", run.result.sigma_deg),
        },
    }


def _boxes(page):
    """Each figure's top (in the page), height, drawn flag and placeholder text."""
    return page.evaluate(
        """sel => [...document.querySelectorAll(sel)].map(el => {
          const r = el.getBoundingClientRect(), ph = el.querySelector(':scope > .plot-loading');
          return {top: r.top + window.scrollY, height: r.height, drawn: el.dataset.drawn || '',
                  loading: ph && ph.getClientRects().length ? ph.innerText.trim() : null};
        })""",
        PLOTS,
    )


def _margin_px(page) -> float:
    return float(page.evaluate("() => DynerrDraw.ROOT_MARGIN").split("px")[0])


@pytest.mark.parametrize("lang", ["en", "ru"])
def test_plotly_is_requested_only_when_a_figure_nears_the_viewport(live_server, browser, lab, lang):
    user = F.make_user(role=roles.AUDITOR, username=f"aud-lazy-{lang}")
    base = live_server.url
    ctx, page = signed_in_page(browser, base, user, lang=lang, viewport=VIEWPORT)
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    requested: list[str] = []
    page.on("request", lambda r: requested.append(r.url) if "plotly" in r.url else None)
    for name, url in lab["pages"].items():
        requested.clear()
        page.goto(base + url)
        page.wait_for_load_state("networkidle")
        assert page.evaluate("() => document.documentElement.lang") == lang
        boxes = _boxes(page)
        assert len(boxes) >= 2, name
        # The precondition that makes this test mean something: no figure is near the first
        # screen (the observer's margin included), so nothing may ask for plotly yet.
        margin = _margin_px(page)
        assert margin > 0
        assert min(b["top"] for b in boxes) > VIEWPORT["height"] + margin, (name, boxes)
        assert requested == [], (name, requested)
        assert page.evaluate("() => typeof window.Plotly") == "undefined", name
        # Every figure shows its placeholder, in the page's language, at its final size.
        assert all(b["loading"] == LOADING[lang] and b["drawn"] == "" for b in boxes), boxes
        assert all(b["height"] >= 300 for b in boxes), boxes

        # The page's numbers are there without plotly (the truth: the database).
        sel, value = lab["numbers"][name]
        number = page.locator(sel).first
        assert number.is_visible(), (name, sel)
        if value is not None:
            assert float(number.get_attribute("data-sigma")) == pytest.approx(value, rel=1e-12)
        else:
            assert re.fullmatch(r"\d+", number.inner_text().strip()), number.inner_text()

        # Scrolled to the first figure: plotly is asked for (held here a moment: the figure
        # still shows its placeholder, the numbers are still there), then the figure is drawn.
        held: list = []
        page.route(PLOTLY, held.append)
        first = page.locator(PLOTS).first
        with page.expect_request(lambda r: bool(PLOTLY.search(r.url))):
            first.scroll_into_view_if_needed()
        while not held:  # the route's handler runs after the request event
            page.wait_for_timeout(50)
        assert len(held) == 1 and len(requested) == 1, requested
        assert PLOTLY.search(requested[0])
        assert _boxes(page)[0]["loading"] == LOADING[lang]
        assert page.evaluate("() => typeof window.Plotly") == "undefined"
        held[0].continue_()
        page.unroute(PLOTLY)
        page.wait_for_function("el => el.dataset.drawn === '1'", arg=first.element_handle())
        after = _boxes(page)
        assert after[0]["loading"] is None  # the placeholder is gone
        # Nothing moved: the drawn figure has its placeholder's height.
        assert after[0]["height"] == pytest.approx(boxes[0]["height"], abs=1), (boxes, after)
        assert first.locator(".main-svg").count() >= 1

        # Every other figure is drawn as it is scrolled to, with the same (one) bundle.
        plots = page.locator(PLOTS)
        for i in range(plots.count()):
            el = plots.nth(i)
            el.scroll_into_view_if_needed()
            page.wait_for_function("el => el.dataset.drawn === '1'", arg=el.element_handle())
        assert len(requested) == 1, requested
        drawn = _boxes(page)
        for b0, b1 in zip(boxes, drawn, strict=True):
            assert b1["height"] == pytest.approx(b0["height"], abs=1), (name, boxes, drawn)
    assert errors == [], errors
    ctx.close()


def test_without_intersection_observer_every_figure_is_drawn_at_once(live_server, browser, lab):
    user = F.make_user(role=roles.AUDITOR, username="aud-no-io")
    base = live_server.url
    ctx, page = signed_in_page(browser, base, user, viewport=VIEWPORT)
    ctx.add_init_script("delete window.IntersectionObserver;")
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    requested: list[str] = []
    page.on("request", lambda r: requested.append(r.url) if PLOTLY.search(r.url) else None)
    page.goto(base + lab["pages"]["run"])
    assert page.evaluate("() => 'IntersectionObserver' in window") is False
    # No scrolling at all: every figure, far below the first screen, is drawn.
    page.wait_for_function(
        "sel => [...document.querySelectorAll(sel)].every(el => el.dataset.drawn === '1')",
        arg=PLOTS,
    )
    assert page.evaluate("() => window.scrollY") == 0
    assert len(requested) == 1, requested
    assert errors == [], errors
    ctx.close()


@pytest.mark.parametrize("lang", ["en", "ru"])
def test_a_bundle_that_cannot_be_loaded_is_said_in_the_figure(live_server, browser, lab, lang):
    user = F.make_user(role=roles.AUDITOR, username=f"aud-nobundle-{lang}")
    base = live_server.url
    ctx, page = signed_in_page(browser, base, user, lang=lang, viewport=VIEWPORT)
    page.route(PLOTLY, lambda route: route.abort())
    page.goto(base + lab["pages"]["dashboard"])
    first = page.locator(PLOTS).first
    first.scroll_into_view_if_needed()
    page.wait_for_function("el => el.dataset.drawn === 'error'", arg=first.element_handle())
    text = first.locator(".plot-loading").inner_text()
    assert text.startswith(FAILED[lang]), text
    # The numbers stay.
    assert page.locator('[data-figure="tested"]').is_visible()
    ctx.close()
