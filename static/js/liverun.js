/* The live run page: follow the state (Server-Sent Events from data-live-events, twice a
 * second; where the browser has no EventSource or the stream fails, poll the state JSON
 * twice a second) and show σ, its interval, ν, the motion check, the sequential state, what
 * the transport lost and the error PSD as it grows (plotly, loaded once). The section's
 * data-transport says which ("sse" or "poll").
 *
 * <section data-live-url="/runs/live/7/state.json" data-live-events="/runs/live/7/events/"
 *          data-plotly="…/plotly-dynerr.min.js">
 * holds [data-live=sigma|interval|dof|mean|n|motion|sequential|estimate|message] and the
 * figure [data-live-psd]. When the run stops recording the page reloads once (the link to the
 * run and its analysis then shows). Plain ES2017.
 */
(function () {
  "use strict";

  // Twice a second: a sample's σ is on the page within a second of its arrival
  // (benchmarks/bench_live.py measures the server's part).
  var INTERVAL_MS = 500;

  function fmt(v, digits) {
    return typeof v === "number" && isFinite(v) ? v.toPrecision(digits || 4) : "—";
  }

  function loadPlotly(url, done) {
    if (window.Plotly) { done(); return; }
    if (!url) return;
    var s = document.createElement("script");
    s.src = url;
    s.async = true;
    s.onload = done;
    document.head.appendChild(s);
  }

  function start(box) {
    var url = box.dataset.liveUrl;
    var fig = box.querySelector("[data-live-psd]");
    var plotted = false;
    var wanted = null;

    function set(name, text) {
      var el = box.querySelector('[data-live="' + name + '"]');
      if (el) el.textContent = text;
    }

    function draw(psd) {
      wanted = psd;
      if (!window.Plotly) {
        loadPlotly(box.dataset.plotly, function () { if (wanted) draw(wanted); });
        return;
      }
      var trace = { x: psd.f_hz, y: psd.psd_deg2_per_hz, type: "scatter", mode: "lines", name: "G(f)" };
      var layout = {
        margin: { t: 20, r: 10, b: 40, l: 60 },
        xaxis: { type: "log", title: { text: "f, Hz" } },
        yaxis: { type: "log", title: { text: "deg²/Hz" } },
      };
      if (plotted) window.Plotly.react(fig, [trace], layout, { displaylogo: false });
      else { window.Plotly.newPlot(fig, [trace], layout, { displaylogo: false }); plotted = true; }
      fig.dataset.points = String(psd.f_hz.length);
    }

    function findings(list) {
      var ul = box.querySelector("[data-live-findings]");
      if (!ul || !list) return;
      ul.textContent = "";
      list.forEach(function (f) {
        var li = document.createElement("li");
        li.dataset.code = f.code;
        li.textContent = f.text;
        ul.appendChild(li);
      });
    }

    function show(body) {
      box.dataset.liveState = body.state;
      var tr = body.transport;
      if (tr) {
        set("lost", String(tr.lines_lost));
        set("duplicates", String(tr.duplicates_dropped));
        set("reordered", String(tr.lines_reordered));
      }
      findings(body.findings);
      var badge = document.querySelector("[data-live-badge]");
      if (badge) { badge.textContent = body.state_display; badge.className = "badge " + body.state; }
      var s = body.live;
      if (!s) return;
      set("sigma", fmt(s.sigma_deg) + " °");
      var ci = s.sigma_ci95_deg || [];
      set("interval", "[" + fmt(ci[0]) + ", " + fmt(ci[1]) + "] °");
      set("dof", fmt(s.dof_sigma, 3));
      set("mean", fmt(s.mean_deg) + " °");
      set("n", String(s.n));
      set("estimate", s.estimate);
      set("message", s.message || "");
      var m = s.motion;
      set("motion", m ? (m.status + (m.message ? " — " + m.message : "")) : "—");
      var q = s.sequential || {};
      set("sequential", q.label || q.verdict || "continue");
      box.dataset.sequential = q.verdict || "continue";
      box.dataset.n = String(s.n);
      if (s.psd && s.psd.f_hz && s.psd.f_hz.length > 1) draw(s.psd);
    }

    function done(body) {
      if (body.state !== "recording") {
        if (box.dataset.initialState === "recording") window.location.reload();
        return true;
      }
      return false;
    }

    function listen() {
      var es = new window.EventSource(box.dataset.liveEvents);
      var got = false;
      box.dataset.transport = "sse";
      es.addEventListener("state", function (e) {
        got = true;
        var body = JSON.parse(e.data);
        show(body);
        if (done(body)) es.close();
      });
      es.addEventListener("end", function () { es.close(); });
      es.onerror = function () {
        // the server ends each stream after a while: EventSource reconnects by itself; a
        // stream that never gave a state (refused, no SSE through a proxy) falls back to polling
        if (!got || es.readyState === window.EventSource.CLOSED) {
          es.close();
          box.dataset.transport = "poll";
          poll();
        }
      };
    }

    function poll() {
      fetch(url, { credentials: "same-origin", headers: { Accept: "application/json" }, cache: "no-store" })
        .then(function (r) { if (!r.ok) throw new Error("HTTP " + r.status); return r.json(); })
        .then(function (body) {
          show(body);
          if (body.state !== "recording") {
            if (box.dataset.initialState === "recording") window.location.reload();
            return;
          }
          window.setTimeout(poll, INTERVAL_MS);
        })
        .catch(function () { window.setTimeout(poll, 2 * INTERVAL_MS); });
    }

    box.dataset.initialState = box.dataset.liveState;
    if (window.EventSource && box.dataset.liveEvents) listen();
    else { box.dataset.transport = "poll"; poll(); }
  }

  document.querySelectorAll("[data-live-url]").forEach(start);
})();
