"""How soon the main pages are ready after their HTML, in a fresh Chromium (cold cache).

Run against a running dynerr, e.g. ``make run`` in one shell, then::

    .venv/bin/python benchmarks/bench_pages.py [--base http://127.0.0.1:8000] [--repeat 3]

It signs in as the demo ``auditor`` (password ``DYNERR_DEMO_PASSWORD`` or the demo default),
then for the home page, the dashboard (``/stats/``) and the run page of the newest finished
run, each time in a new browser context (empty cache, the session cookie kept), prints in ms:

- ``html``: the HTML's responseEnd after the navigation started (the server's share);
- ``dcl`` and ``load``: DOMContentLoaded and the load event, after responseEnd;
- ``in view``: the plots in the first screen drawn (``data-drawn``, static/js/plotdraw.js),
  after responseEnd — the "ready" figure of issue 17 (target ≤ 1000 ms);
- ``all``: every plot drawn after scrolling to each in turn (they are drawn when in view);
- ``plotly kB``: bytes of the plotly bundle on the wire, and ``enc``: its Content-Encoding.

It times only; nothing is asserted (timings depend on the machine's load). Chromium is
Debian's /usr/bin/chromium, headless, with WebGL off as on many lab PCs (``--webgl`` keeps it).
"""

from __future__ import annotations

import argparse
import contextlib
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

# Resolves with performance.now() once every plot now intersecting the viewport is drawn.
IN_VIEW_DRAWN = """sel => new Promise(resolve => {
  const tick = () => {
    const h = window.innerHeight, w = window.innerWidth;
    const inView = [...document.querySelectorAll(sel)].filter(el => {
      const r = el.getBoundingClientRect();
      return r.height > 0 && r.bottom > 0 && r.top < h && r.right > 0 && r.left < w;
    });
    if (document.readyState === 'complete' && inView.every(el => el.dataset.drawn === '1'
        || !el.closest('body') || el.classList.contains('muted'))) resolve(performance.now());
    else requestAnimationFrame(tick);
  };
  tick();
})"""

NAV = """() => { const n = performance.getEntriesByType('navigation')[0];
  return {start: n.startTime, responseEnd: n.responseEnd,
          dcl: n.domContentLoadedEventEnd, load: n.loadEventEnd}; }"""

PLOTLY = """() => performance.getEntriesByType('resource')
  .filter(r => /plotly/.test(r.name))
  .map(r => ({name: r.name, transfer: r.transferSize, body: r.encodedBodySize}))"""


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


def _measure(browser, state, url: str) -> dict:
    ctx = browser.new_context(storage_state=state, viewport={"width": 1400, "height": 900})
    page = ctx.new_page()
    page.set_default_timeout(120_000)
    encodings: list[str] = []
    page.on(
        "response",
        lambda r: (
            encodings.append(r.headers.get("content-encoding", "identity"))
            if "plotly" in r.url
            else None
        ),
    )
    page.goto(url, wait_until="load")
    ready = page.evaluate(IN_VIEW_DRAWN, PLOTS)
    nav = page.evaluate(NAV)
    plots = page.locator(PLOTS)
    n_plots = plots.count()
    t0 = page.evaluate("() => performance.now()")
    for i in range(n_plots):
        el = plots.nth(i)
        el.scroll_into_view_if_needed()
        page.wait_for_function(
            "el => el.dataset.drawn === '1' || el.classList.contains('muted')",
            arg=el.element_handle(),
        )
    t_all = page.evaluate("() => performance.now()") - t0
    res = page.evaluate(PLOTLY)
    ctx.close()
    end = nav["responseEnd"]
    return {
        "html": end - nav["start"],
        "dcl": nav["dcl"] - end,
        "load": nav["load"] - end,
        "in view": ready - end,
        "all": t_all,
        "plots": n_plots,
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


def _run(base: str, user: str, password: str, repeat: int, webgl: bool) -> int:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = pw.chromium.launch(
            executable_path=str(CHROMIUM), args=ARGS + ([] if webgl else NO_WEBGL)
        )
        state, run_url = _login(browser, base.rstrip("/"), user, password)
        pages = {"home": "/", "dashboard": "/stats/"}
        if run_url:
            pages["run " + re.sub(r"\D", "", run_url)] = run_url
        else:
            print("no finished run found: the run page is skipped", file=sys.stderr)
        cols = ("html", "dcl", "load", "in view", "all")
        print(f"{'page':<12}" + "".join(f"{c:>9}" for c in cols) + "   plots  plotly kB  enc")
        for name, path in pages.items():
            rows = [_measure(browser, state, base.rstrip("/") + path) for _ in range(repeat)]
            med = {c: statistics.median(r[c] for r in rows) for c in cols}
            print(
                f"{name:<12}"
                + "".join(f"{med[c]:>9.0f}" for c in cols)
                + f"   {rows[0]['plots']:>5}  {rows[0]['plotly kB']:>9.0f}  {rows[0]['enc']}"
            )
        print(f"(ms, median of {repeat} cold-cache loads; in view/dcl/load after responseEnd)")
        browser.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
