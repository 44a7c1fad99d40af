"""Every plot draws its points in a Chromium without WebGL (lab PCs over remote desktop or in
VMs have none), no "WebGL is not supported" notice covers a chart, a trace too big for SVG is
thinned with its extremes kept; and the plotly bundle is served the way ``make run`` serves it:
a content-hashed name, compressed, cacheable for a year and more."""

from __future__ import annotations

import datetime as dt
import json
import math
import os
import re
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
from django.conf import settings as django_settings
from django.contrib.auth.models import Group
from django.urls import reverse

from dynerr_web.core import roles
from tests.browser.conftest import CHROMIUM, CHROMIUM_ARGS, sign_in
from tests.web import factories as F
from tests.web.certification.factories import make_done_run
from tests.web.insight.stats.world import World, seed_group

pytestmark = [pytest.mark.browser, pytest.mark.django_db(transaction=True, reset_sequences=True)]

NO_WEBGL = [*CHROMIUM_ARGS, "--disable-webgl", "--disable-3d-apis"]
PLOTS = "[data-plot], [data-stats-plot]"
YEAR_S = 365 * 24 * 3600

# Marks plotly drew in SVG inside one plot: line paths with a path, markers, bars, boxes.
MARKS_JS = """el => {
  const lines = [...el.querySelectorAll('.scatterlayer path.js-line')]
    .filter(p => (p.getAttribute('d') || '').length > 4).length;
  const points = el.querySelectorAll('.scatterlayer path.point').length;
  const bars = [...el.querySelectorAll('.barlayer path')]
    .filter(p => (p.getAttribute('d') || '').length > 4).length;
  const boxes = el.querySelectorAll('.boxlayer path.box').length;
  const types = (el._fullData || []).map(t => t.type);
  return {lines, points, bars, boxes, types, canvases: el.querySelectorAll('canvas').length,
          traces: (el.data || []).length};
}"""


def _patient(make):
    def wrapped(*args, **kwargs):
        obj = make(*args, **kwargs)
        obj.set_default_timeout(120_000)
        obj.set_default_navigation_timeout(120_000)
        return obj

    return wrapped


@pytest.fixture
def no_webgl(monkeypatch):
    """Chromium with WebGL off, as conftest's `browser` otherwise."""
    monkeypatch.setenv("DJANGO_ALLOW_ASYNC_UNSAFE", "true")
    if not CHROMIUM.exists():
        if os.environ.get("CI") == "true":
            pytest.fail(f"{CHROMIUM} is missing on CI: apt-get install -y chromium")
        pytest.skip(f"{CHROMIUM} is absent (apt-get install -y chromium)")
    from playwright import sync_api

    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), args=NO_WEBGL)
        # Generous: the test server sends the 1.2 MB bundle uncompressed, the machine is shared.
        b.new_context = _patient(b.new_context)
        b.new_page = _patient(b.new_page)
        try:
            yield b
        finally:
            b.close()


@pytest.fixture
def lab(media_root):
    """A run with its analysis, and a statistics world: 30 devices of one batch (σ drifting
    up, three beyond the limit), certificates, two benches, a sea trial; a profile, a program."""
    for name in (roles.QA_OPERATOR, roles.MANAGER, roles.AUDITOR):
        Group.objects.get_or_create(name=name)
    run = make_done_run()
    world = World()
    batch = world.batch("B-SVG")
    sigmas = [0.20 + 0.01 * i + (0.02 if i % 3 else -0.02) for i in range(27)] + [0.7, 0.75, 0.8]
    runs = seed_group(world, sigmas[:20], batch=batch)
    runs += seed_group(world, sigmas[20:], batch=batch, bench=world.bench2)
    for r in runs[:5]:
        world.certificate(r, "pass")
    world.certificate(runs[-1], "fail")
    # One device tested three times, for the device page's history.
    device = runs[0].device
    for k in (1, 2):
        world.run(device, 0.21 + 0.01 * k, at=runs[0].tested_at + dt.timedelta(days=k))
    world.sea_trial(world.model, world.profile, 0.3)
    program = F.make_program()
    return {
        "run": run,
        "pages": {
            "run": reverse("benchruns:run_detail", args=[run.pk]),
            "dashboard": reverse("stats:dashboard"),
            "batch": reverse("stats:batch", args=[batch.pk]),
            "device": reverse("stats:device", args=[device.pk]),
            "profile": reverse("seastates:profile_detail", args=[program.profile_id]),
            "program": reverse("seastates:program_detail", args=[program.pk]),
        },
    }


def _webgl_banner_visible(page) -> list[str]:
    """Visible elements whose own text names WebGL (plotly's notice is such a <div>)."""
    return page.evaluate(
        """() => [...document.querySelectorAll('body *')].filter(e =>
             e.children.length === 0 && /webgl/i.test(e.textContent || '')
             && e.getClientRects().length > 0
             && getComputedStyle(e).visibility !== 'hidden')
             .map(e => e.outerHTML.slice(0, 200))"""
    )


@pytest.mark.parametrize("lang", ["en", "ru"])
def test_every_plot_draws_its_points_without_webgl(live_server, no_webgl, lab, lang):
    auditor = F.make_user(role=roles.AUDITOR, username=f"aud-nogl-{lang}")
    ctx = no_webgl.new_context(viewport={"width": 1280, "height": 900})
    ctx.add_cookies(
        [{"name": django_settings.LANGUAGE_COOKIE_NAME, "value": lang, "url": live_server.url}]
    )
    page = ctx.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    sign_in(page, live_server.url, auditor)
    # The truth that this browser really has no WebGL.
    assert (
        page.evaluate(
            "() => { const c = document.createElement('canvas');"
            " return !!(c.getContext('webgl') || c.getContext('experimental-webgl')); }"
        )
        is False
    )
    seen: dict[str, list[str]] = {}
    for name, url in lab["pages"].items():
        page.goto(live_server.url + url)
        plots = page.locator(PLOTS)
        n = plots.count()
        assert n >= 1, name
        ids = []
        for i in range(n):
            el = plots.nth(i)
            el.scroll_into_view_if_needed()
            # Drawn when scrolled into view (static/js/plotdraw.js marks it).
            page.wait_for_function(
                "el => el.dataset.drawn === '1'", arg=el.element_handle(), timeout=120_000
            )
            marks = el.evaluate(MARKS_JS)
            key = el.get_attribute("id") or el.get_attribute("data-stats-plot") or str(i)
            ids.append(key)
            assert "scattergl" not in marks["types"], (name, key, marks)
            assert marks["canvases"] == 0, (name, key, marks)
            drawn = marks["lines"] + marks["points"] + marks["bars"] + marks["boxes"]
            assert marks["traces"] >= 1 and drawn >= 1, (name, key, marks)
            if any(t == "scatter" for t in marks["types"]):
                assert marks["lines"] + marks["points"] >= 1, (name, key, marks)
        assert _webgl_banner_visible(page) == [], name
        seen[name] = ids
    # The control chart (scattergl before) draws a marker per run in SVG.
    page.goto(live_server.url + lab["pages"]["dashboard"])
    control = page.locator('[data-stats-plot="control"]')
    control.scroll_into_view_if_needed()
    page.wait_for_function(
        "el => el.dataset.drawn === '1'", arg=control.element_handle(), timeout=120_000
    )
    n_points = control.evaluate(
        "el => el.querySelectorAll('.subplot.xy .scatterlayer .trace:first-child path.point')"
        ".length"
    )
    sent = page.evaluate(
        "() => JSON.parse(document.getElementById('stats-data').textContent).control.seq.length"
    )
    assert n_points == sent >= 30, (n_points, sent)  # one marker per run of the focus group
    assert "control" in seen["dashboard"] and "histogram" in seen["dashboard"]
    assert errors == [], errors
    ctx.close()


def test_a_trace_of_more_than_ten_thousand_points_is_thinned_to_svg_with_its_extremes(
    live_server, no_webgl, lab
):
    auditor = F.make_user(role=roles.AUDITOR, username="aud-thin")
    page = no_webgl.new_page(viewport={"width": 1280, "height": 900})
    sign_in(page, live_server.url, auditor)
    page.goto(live_server.url + lab["pages"]["run"])
    page.wait_for_function("() => !!window.DynerrDraw")
    n = 25_000
    # The truth, computed here: a sine with one spike up, one down and one highlighted point.
    y = [math.sin(i / 300.0) for i in range(n)]
    y[7_777], y[15_555] = 5.0, -4.0
    colours = ["blue"] * n
    colours[12_345] = "red"
    out = page.evaluate(
        """([y, colours]) => {
          const t = {type: 'scatter', mode: 'lines+markers', x: y.map((_, i) => i), y: y,
                     text: y.map((_, i) => 'p' + i), marker: {color: colours}};
          const svg = DynerrDraw.prepare([t], {webgl: false})[0];
          const gl = DynerrDraw.prepare([t], {webgl: true})[0];
          const small = DynerrDraw.prepare([{type: 'scattergl', x: [1, 2], y: [3, 4]}])[0];
          return {type: svg.type, n: svg.x.length, x: svg.x, y: svg.y, text: svg.text,
                  colour: svg.marker.color, gl: gl.type, glN: gl.x.length, small: small.type,
                  usable: DynerrDraw.webglUsable(), limit: DynerrDraw.LIMIT};
        }""",
        [y, colours],
    )
    assert out["limit"] == 10_000 and out["usable"] is False
    assert out["type"] == "scatter" and out["n"] <= 10_000 + 3
    assert out["gl"] == "scattergl" and out["glN"] == n  # where WebGL works: all points
    assert out["small"] == "scatter"  # a small trace is never WebGL
    xs = out["x"]
    assert xs == sorted(xs) and xs[0] == 0 and xs[-1] == n - 1
    assert max(out["y"]) == 5.0 and min(out["y"]) == -4.0
    assert {7_777, 15_555, 12_345} <= set(xs)
    # Every per-point array is cut alike: the text and colour still belong to their x.
    assert all(t == f"p{x}" for t, x in zip(out["text"], xs, strict=True))
    assert [x for x, c in zip(xs, out["colour"], strict=True) if c == "red"] == [12_345]
    # Drawn by plotly in this WebGL-less browser: an SVG line, no notice.
    page.evaluate(
        """y => { const d = document.createElement('div'); d.id = 'big';
          d.style.width = '800px'; d.style.height = '300px'; document.body.prepend(d);
          DynerrDraw.newPlot(d, [{type: 'scatter', mode: 'lines', x: y.map((_, i) => i), y: y}],
                             {}, {}); }""",
        y,
    )
    page.locator("#big").scroll_into_view_if_needed()
    page.wait_for_function("() => document.getElementById('big').dataset.drawn === '1'")
    marks = page.locator("#big").evaluate(MARKS_JS)
    assert marks["lines"] == 1 and marks["types"] == ["scatter"], marks
    assert _webgl_banner_visible(page) == []


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_make_run_serves_the_plotly_bundle_hashed_compressed_and_cached_for_a_year(
    tmp_path, no_webgl, settings
):
    """collectstatic and the server as ``make run`` runs them (DYNERR_ENV=dev, DEBUG off)."""
    root = Path(django_settings.BASE_DIR)
    env = {
        **os.environ,
        "DYNERR_ENV": "dev",
        "DEBUG": "false",
        "STATIC_ROOT": str(tmp_path / "static"),
        "DATABASE_URL": f"sqlite:///{tmp_path / 'db.sqlite3'}",
    }
    env.pop("PYTEST_VERSION", None)
    env.pop("DJANGO_SETTINGS_MODULE", None)
    manage = [sys.executable, str(root / "manage.py")]
    subprocess.run(
        [*manage, "collectstatic", "--noinput", "-v0"],
        env=env,
        cwd=tmp_path,
        check=True,
        timeout=600,
    )
    manifest = json.loads((tmp_path / "static" / "staticfiles.json").read_text())["paths"]
    hashed = manifest["vendor/plotly/plotly-dynerr.min.js"]
    assert re.fullmatch(r"vendor/plotly/plotly-dynerr\.min\.[0-9a-f]{12}\.js", hashed), hashed
    assert (tmp_path / "static" / (hashed + ".gz")).exists()
    # The pages name the hashed file (the same storage renders {% static %}).
    settings.STORAGES = {
        **settings.STORAGES,
        "staticfiles": {"BACKEND": "whitenoise.storage.CompressedManifestStaticFilesStorage"},
    }
    settings.STATIC_ROOT = tmp_path / "static"
    from django.templatetags.static import static

    assert static("vendor/plotly/plotly-dynerr.min.js") == "/static/" + hashed

    port = _free_port()
    server = subprocess.Popen(
        [*manage, "runserver", f"127.0.0.1:{port}", "--noreload"],
        env=env,
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        base = f"http://127.0.0.1:{port}"
        deadline = time.monotonic() + 120
        while True:
            try:
                urllib.request.urlopen(f"{base}/static/{hashed}", timeout=5).close()
                break
            except OSError:
                assert server.poll() is None, "the server stopped"
                assert time.monotonic() < deadline, "the server did not answer in 120 s"
                time.sleep(0.5)
        page = no_webgl.new_page()
        resp = page.goto(f"{base}/static/{hashed}")
        assert resp is not None and resp.status == 200
        headers = resp.headers
        assert headers.get("content-encoding") in {"gzip", "br"}, headers
        age = re.search(r"max-age=(\d+)", headers.get("cache-control", ""))
        assert age and int(age.group(1)) >= YEAR_S, headers
        assert "immutable" in headers.get("cache-control", ""), headers
        # What arrives is the bundle itself (the browser decoded it).
        assert "plotly.js (dynerr: scatter, bar, box - minified) v3.7.0" in page.evaluate(
            "() => document.body.innerText.slice(0, 200)"
        )
    finally:
        server.terminate()
        server.wait(timeout=30)
