"""How soon the main pages are ready after their HTML, in a fresh Chromium (cold cache).

Run against a running dynerr, e.g. ``make run`` in one shell, then::

    .venv/bin/python benchmarks/bench_pages.py [--base http://127.0.0.1:8000] [--repeat 3]

or ``--quick`` (CI's smoke: it starts the app itself, one load per page and mode).

It signs in as the demo ``auditor`` (password ``DYNERR_DEMO_PASSWORD`` or the demo default),
then for the home page, the dashboard (``/stats/``) and the run page of the newest finished
run, each time in a new browser context (empty cache, the session cookie kept), prints in ms
after the HTML's responseEnd (``html`` itself is responseEnd after the navigation started, the
server's share):

- ``ready``: the page's main numbers shown: the first animation frame at which every element
  of the page's READY selector has a box (that frame paints them), and not before the first
  contentful paint — issue 17's "ready" (target ≤ 1000 ms);
- ``cpu``: CPU ms of the page's main thread from the navigation until ``ready`` was seen
  (Chromium's ThreadTime, read as soon as ``ready`` is set): what the page itself costs, much
  less sensitive than the wall-clock figures to other work on a shared machine;
- ``dcl``: DOMContentLoaded (after the deferred scripts ran);
- ``load``: the load event (it waits for plotly.js when a plot is near the first screen);
- ``plotly@``: when the plotly bundle was requested (``-``: not before the page was scrolled);
- ``1st plot``: the first plot drawn; on a page whose first screen has no plot the bench scrolls
  to the first plot after ``ready`` and the time is counted from that scroll (marked ``s``);
- ``all``: every plot drawn after scrolling to each in turn (they are drawn when near view);
- ``plotly kB``: bytes of the plotly bundle on the wire, and ``enc``: its Content-Encoding.

Each page is also loaded the way it was before issue 17 (``eager``: plotly's ``<script>`` tag
put back before static/js/plotdraw.js, so it blocks DOMContentLoaded) in the same browser, and
the ratio lazy/eager of ``ready`` is printed (< 1: the lazy loading is faster; the same
machine load for both). It times only; nothing is asserted (timings depend on the machine's
load, printed with the figures). Chromium is Debian's /usr/bin/chromium, headless, with WebGL
off as on many lab PCs (``--webgl`` keeps it).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import statistics
import sys
from pathlib import Path

CHROMIUM = Path("/usr/bin/chromium")
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
NO_WEBGL = ["--disable-webgl", "--disable-3d-apis"]
PLOTS = "[data-plot], [data-stats-plot]"
TARGET_MS = 1000.0
# The main numbers of each page: the title of home, the summary figures and tables of the
# dashboard, σ and the last table (raw files) of the run page.
READY = {
    "home": "main h1",
    "dashboard": "#summary [data-figure], table.data",
    "run": "[data-sigma], [data-table=raw-files]",
}

# Runs before the page's own scripts: records when the READY elements are first laid out at
# an animation frame (that frame paints them; not before the first contentful paint) and when
# the first plot is drawn. DOMContentLoaded is not waited for: deferred scripts may still run.
PROBE = """(() => {
  const sel = %s;
  window.__bench = {ready: null, firstPlot: null};
  document.addEventListener('dynerr:plotted', () => {
    if (window.__bench.firstPlot === null) window.__bench.firstPlot = performance.now();
  }, true);
  const laidOut = () => {
    const els = [...document.querySelectorAll(sel)];
    return els.length > 0 && els.every(e => e.getClientRects().length > 0);
  };
  const fcp = () => {
    const e = performance.getEntriesByName('first-contentful-paint')[0];
    return e ? e.startTime : null;
  };
  let framed = null;
  const tick = () => {
    if (framed === null && laidOut()) framed = performance.now();
    if (framed !== null && fcp() !== null) window.__bench.ready = Math.max(framed, fcp());
    else requestAnimationFrame(tick);
  };
  requestAnimationFrame(tick);
})();"""

# Resolves once every plot now intersecting the viewport is drawn (or has nothing to draw).
IN_VIEW_DRAWN = """sel => new Promise(resolve => {
  const tick = () => {
    const h = window.innerHeight, w = window.innerWidth;
    const inView = [...document.querySelectorAll(sel)].filter(el => {
      const r = el.getBoundingClientRect();
      return r.height > 0 && r.bottom > 0 && r.top < h && r.right > 0 && r.left < w;
    });
    if (window.__bench.ready !== null && inView.every(el => el.dataset.drawn === '1'
        || !el.closest('body') || el.classList.contains('muted'))) resolve(inView.length);
    else requestAnimationFrame(tick);
  };
  tick();
})"""

NAV = """() => { const n = performance.getEntriesByType('navigation')[0];
  return {start: n.startTime, responseEnd: n.responseEnd,
          dcl: n.domContentLoadedEventEnd, load: n.loadEventEnd}; }"""

PLOTLY = """() => performance.getEntriesByType('resource')
  .filter(r => /plotly/.test(r.name))
  .map(r => ({name: r.name, start: r.startTime, transfer: r.transferSize,
              body: r.encodedBodySize}))"""

DRAWN = "el => el.dataset.drawn === '1' || el.classList.contains('muted')"


def _login(browser, base: str, user: str, password: str):
    ctx = browser.new_context()
    page = ctx.new_page()
    page.goto(f"{base}/login/")
    page.fill("#id_username", user)
    page.fill("#id_password", password)
    page.click("button[type=submit]")
    page.wait_for_url(f"{base}/", timeout=60_000)
    state = ctx.storage_state()
    page.goto(f"{base}/runs/?status=done")
    link = page.locator("[data-table=runs] tbody a[href^='/runs/']").first
    run_url = link.get_attribute("href") if link.count() else None
    ctx.close()
    return state, run_url


def _eager(route) -> None:
    """The page as before issue 17: plotly's <script> tag (blocking) before plotdraw.js."""
    resp = route.fetch()
    html = resp.text()
    m = re.search(r'<script src="([^"]+)" data-plotly="([^"]+)"', html)
    if m:
        html = html.replace(m.group(0), f'<script src="{m.group(2)}"></script>' + m.group(0), 1)
    route.fulfill(response=resp, body=html)


def _thread_time(cdp) -> float:
    """CPU seconds of the page's main thread so far (Chromium's ThreadTime metric)."""
    metrics = cdp.send("Performance.getMetrics")["metrics"]
    return next(m["value"] for m in metrics if m["name"] == "ThreadTime")


def _measure(browser, state, url: str, ready_sel: str, eager: bool) -> dict:
    ctx = browser.new_context(storage_state=state, viewport={"width": 1400, "height": 900})
    page = ctx.new_page()
    page.set_default_timeout(120_000)
    page.add_init_script(script=PROBE % json.dumps(ready_sel))
    if eager:
        page.route(url, _eager)
    encodings: list[str] = []
    page.on(
        "response",
        lambda r: (
            encodings.append(r.headers.get("content-encoding", "identity"))
            if "plotly" in r.url
            else None
        ),
    )
    cdp = ctx.new_cdp_session(page)
    cdp.send("Performance.enable")
    cpu0 = _thread_time(cdp)
    page.goto(url, wait_until="commit")
    page.wait_for_function("() => window.__bench && window.__bench.ready !== null", polling="raf")
    cpu_ready = (_thread_time(cdp) - cpu0) * 1000
    page.wait_for_load_state("load")
    n_in_view = page.evaluate(IN_VIEW_DRAWN, PLOTS)
    nav = page.evaluate(NAV)
    bench = page.evaluate("() => window.__bench")
    requested = page.evaluate(PLOTLY)
    plots = page.locator(PLOTS)
    n_plots = plots.count()
    end = nav["responseEnd"]
    first, scrolled = None, False
    if bench["firstPlot"] is not None:
        first = bench["firstPlot"] - end
    elif n_plots:
        scrolled = True
        t0 = page.evaluate("() => performance.now()")
        el = plots.first
        el.scroll_into_view_if_needed()
        page.wait_for_function(DRAWN, arg=el.element_handle())
        first = page.evaluate("() => window.__bench.firstPlot || performance.now()") - t0
    t0 = page.evaluate("() => performance.now()")
    for i in range(n_plots):
        el = plots.nth(i)
        el.scroll_into_view_if_needed()
        page.wait_for_function(DRAWN, arg=el.element_handle())
    t_all = page.evaluate("() => performance.now()") - t0
    res = page.evaluate(PLOTLY)
    ctx.close()
    return {
        "html": end - nav["start"],
        "dcl": nav["dcl"] - end,
        "ready": bench["ready"] - end,
        "cpu": cpu_ready,
        "load": nav["load"] - end,
        "plotly@": (requested[0]["start"] - end) if requested else None,
        "1st plot": first,
        "scrolled": scrolled,
        "all": t_all,
        "plots": n_plots,
        "in view": n_in_view,
        "plotly kB": sum(r["transfer"] for r in res) / 1000,
        "enc": ",".join(sorted(set(encodings))) or "-",
    }


ROOT = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def _own_server(timeout_s: float = 600.0):
    """``--quick``: the app the README way on this process's DATABASE_URL (migrated, the demo
    loaded, ``runlocal`` on a free port with its local worker); its base URL, stopped after."""
    import subprocess
    import time
    import urllib.request

    env = {**os.environ, "DYNERR_ENV": os.environ.get("DYNERR_ENV", "dev")}
    py = sys.executable
    for cmd in (
        ["migrate", "--noinput", "-v0"],
        ["demo_data"],
        ["collectstatic", "--noinput", "-v0"],
    ):
        subprocess.run(
            [py, "manage.py", *cmd], cwd=ROOT, env=env, check=True, stdout=subprocess.DEVNULL
        )
    port = _free_port()
    env["SITE_URL"] = f"http://127.0.0.1:{port}"
    proc = subprocess.Popen(
        [py, "manage.py", "runlocal", f"127.0.0.1:{port}"],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                with urllib.request.urlopen(base + "/healthz", timeout=10) as r:
                    if r.status == 200:
                        break
            except OSError:
                pass
            if proc.poll() is not None or time.monotonic() > deadline:
                raise SystemExit(f"the server did not answer /healthz (exit {proc.poll()})")
            time.sleep(0.5)
        yield base
    finally:
        import signal

        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--base", default=None, help="a running dynerr (default http://127.0.0.1:8000)")
    p.add_argument(
        "--quick",
        action="store_true",
        help="CI smoke: start the app itself on DATABASE_URL (demo data), one load per page",
    )
    p.add_argument("--user", default="auditor")
    p.add_argument("--password", default=os.environ.get("DYNERR_DEMO_PASSWORD", "dynerr-demo"))
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--webgl", action="store_true", help="leave WebGL on")
    a = p.parse_args(argv)
    if a.quick and a.base is None:
        with _own_server() as base:
            return _run(base, a.user, a.password, 1, a.webgl)
    return _run(a.base or "http://127.0.0.1:8000", a.user, a.password, a.repeat, a.webgl)


def _median(rows: list[dict], col: str) -> float | None:
    vals = [r[col] for r in rows if r[col] is not None]
    return statistics.median(vals) if vals else None


def _fmt(v: float | None, width: int = 9) -> str:
    return f"{'-':>{width}}" if v is None else f"{v:>{width}.0f}"


def _run(base: str, user: str, password: str, repeat: int, webgl: bool) -> int:
    from playwright.sync_api import sync_playwright

    base = base.rstrip("/")
    load = os.getloadavg()
    with sync_playwright() as pw:
        browser = pw.chromium.launch(
            executable_path=str(CHROMIUM), args=ARGS + ([] if webgl else NO_WEBGL)
        )
        state, run_url = _login(browser, base, user, password)
        pages = {"home": ("/", READY["home"]), "dashboard": ("/stats/", READY["dashboard"])}
        if run_url:
            pages["run " + re.sub(r"\D", "", run_url)] = (run_url, READY["run"])
        else:
            print("no finished run found: the run page is skipped", file=sys.stderr)
        cols = ("html", "ready", "cpu", "dcl", "load", "plotly@", "1st plot", "all")
        print(
            f"{'page':<12}{'mode':<7}"
            + "".join(f"{c:>9}" for c in cols)
            + "  plots  plotly kB  enc"
        )
        ratios: dict[str, float] = {}
        cpu_ratios: dict[str, float] = {}
        worst = 0.0
        for name, (path, sel) in pages.items():
            med: dict[str, dict] = {}
            # Interleaved, so both modes see the same machine load.
            rows: dict[str, list[dict]] = {"lazy": [], "eager": []}
            for _ in range(repeat):
                for mode in rows:
                    rows[mode].append(_measure(browser, state, base + path, sel, mode == "eager"))
            for mode, rs in rows.items():
                med[mode] = {c: _median(rs, c) for c in cols}
                mark = "s" if rs[0]["scrolled"] else " "
                print(
                    f"{name:<12}{mode:<7}"
                    + "".join(_fmt(med[mode][c]) for c in cols[:-1])
                    + mark
                    + _fmt(med[mode]["all"], 8)
                    + f"  {rs[0]['plots']:>5}  {rs[0]['plotly kB']:>9.0f}  {rs[0]['enc']}"
                )
            ratios[name] = med["lazy"]["ready"] / med["eager"]["ready"]
            cpu_ratios[name] = med["lazy"]["cpu"] / med["eager"]["cpu"]
            worst = max(worst, med["lazy"]["ready"])
        print(
            f"(ms after responseEnd, median of {repeat} cold-cache loads per mode; "
            "1st plot 's': from the scroll to it; load average "
            + " ".join(f"{v:.2f}" for v in load)
            + " before, "
            + " ".join(f"{v:.2f}" for v in os.getloadavg())
            + " after)"
        )
        print(
            "ratio ready lazy/eager: "
            + ", ".join(f"{k} {v:.2f}" for k, v in ratios.items())
            + "; cpu lazy/eager: "
            + ", ".join(f"{k} {v:.2f}" for k, v in cpu_ratios.items())
            + f"; slowest ready {worst:.0f} ms "
            + ("≤" if worst <= TARGET_MS else ">")
            + f" target {TARGET_MS:.0f} ms"
        )
        browser.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
