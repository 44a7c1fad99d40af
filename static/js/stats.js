/* dynerr statistics: plotly figures of the managers' pages.
 *
 * Data come from <script type="application/json" id="stats-data"> (dynerr_web/stats/plots.py);
 * each figure is a <div data-stats-plot="KIND">. Everything is computed on the server: this
 * file only draws. Plain ES2017 and window.DynerrDraw (static/js/plotdraw.js: plotly.js
 * loaded by it once a figure nears the viewport, drawn when scrolled into view; SVG traces,
 * WebGL only for a trace of more than 10 000 points where the browser has it).
 */
(function () {
  "use strict";

  var C = { pass: "#1f7a46", fail: "#b42318", main: "#1f5f8b", limit: "#b42318",
            centre: "#123a5c", ctl: "#c58a00", sea: "#d9822b", muted: "#9aa8b6" };
  var FONT = { family: "system-ui, -apple-system, Segoe UI, Roboto, sans-serif", size: 12, color: "#1c2430" };
  // Decimal mark and thousands mark of the page's language, set from the data in draw().
  var SEPARATORS = ".,";
  var CONFIG = { responsive: true, displaylogo: false, modeBarButtonsToRemove: ["lasso2d", "select2d"] };

  function layout(extra) {
    return Object.assign({ separators: SEPARATORS,
      font: FONT, margin: { l: 70, r: 25, t: 20, b: 55 }, paper_bgcolor: "#fff",
      plot_bgcolor: "#fff", hovermode: "closest",
      legend: { orientation: "h", x: 0, y: 1.14, bgcolor: "rgba(255,255,255,0)" },
    }, extra || {});
  }

  function axis(title, extra) {
    // automargin: long tick labels and titles widen the margin instead of overlapping.
    return Object.assign({ title: { text: title }, gridcolor: "#e6eaef", zerolinecolor: "#c9d1da",
      linecolor: "#9aa8b6", mirror: true, ticks: "outside", automargin: true, nticks: 8 },
      extra || {});
  }

  // A horizontal or vertical reference line as a shape with a hover-free label.
  function hline(y, color, dash, yref) {
    return { type: "line", xref: "paper", x0: 0, x1: 1, yref: yref || "y", y0: y, y1: y,
             line: { color: color, width: 1.5, dash: dash || "solid" } };
  }
  function vline(x, color, dash) {
    return { type: "line", yref: "paper", y0: 0, y1: 1, x0: x, x1: x,
             line: { color: color, width: 2, dash: dash || "dash" } };
  }
  function note(text, x, xref, y, yref, color) {
    return { text: text, x: x, xref: xref, y: y, yref: yref, showarrow: false,
             font: { color: color, size: 11 }, xanchor: "left", yanchor: "bottom" };
  }

  // A time axis that never ticks in milliseconds: with one run (or runs within a day) plotly
  // zooms to a sub-second range, so the range is widened to ± 3 days around the runs and the
  // ticks are whole days.
  var DAY = 86400000;
  function dateAxis(times) {
    var ms = times.map(function (t) { return Date.parse(t); }).filter(function (v) { return !isNaN(v); });
    var extra = { type: "date", tickformat: "%Y-%m-%d", hoverformat: "%Y-%m-%d %H:%M", tickangle: -30 };
    if (!ms.length) return extra;
    var lo = Math.min.apply(null, ms), hi = Math.max.apply(null, ms);
    if (hi - lo < 2 * DAY) {
      extra.range = [new Date(lo - 3 * DAY).toISOString(), new Date(hi + 3 * DAY).toISOString()];
      extra.dtick = DAY;
    }
    return extra;
  }

  var BUILDERS = {
    // Device σ histogram, passed and failed stacked, with the tolerance line.
    histogram: function (d, L) {
      var h = d.histogram, mids = [];
      for (var i = 0; i < h.counts.length; i++) mids.push((h.edges[i] + h.edges[i + 1]) / 2);
      var other = h.counts.map(function (n, i) { return n - h.passed[i] - h.failed[i]; });
      var traces = [
        { x: mids, y: h.passed, type: "bar", name: L.passed, marker: { color: C.pass }, width: h.width },
        { x: mids, y: h.failed, type: "bar", name: L.failed, marker: { color: C.fail }, width: h.width },
      ];
      if (other.some(function (n) { return n > 0; })) {
        traces.push({ x: mids, y: other, type: "bar", name: "—", marker: { color: C.muted }, width: h.width });
      }
      var shapes = [], ann = [];
      if (d.limit != null) {
        shapes.push(vline(d.limit, C.limit));
        ann.push(note(d.limit_short, d.limit, "x", 1, "paper", C.limit));
      }
      return { traces: traces, layout: layout({ barmode: "stack", bargap: 0.02, shapes: shapes,
        annotations: ann, xaxis: axis(L.sigma), yaxis: axis(L.devices) }) };
    },

    // One box per batch from quartiles computed on the server.
    boxes: function (d, L) {
      var b = d.boxes;
      var trace = { type: "box", name: L.sigma, x: b.map(function (r) { return r.batch; }),
        q1: b.map(function (r) { return r.q1; }), median: b.map(function (r) { return r.median; }),
        q3: b.map(function (r) { return r.q3; }), lowerfence: b.map(function (r) { return r.lower; }),
        upperfence: b.map(function (r) { return r.upper; }), mean: b.map(function (r) { return r.mean; }),
        marker: { color: C.main }, boxmean: true, showlegend: false };
      var shapes = d.limit != null ? [hline(d.limit, C.limit, "dash")] : [];
      return { traces: [trace], layout: layout({ shapes: shapes, margin: { l: 70, r: 25, t: 20, b: 95 },
        xaxis: axis(L.batch, { type: "category", tickangle: -45, automargin: true }),
        // Hover numbers to 3 significant figures with trailing zeros, as the tables print them.
        yaxis: axis(L.sigma, { hoverformat: ".3r" }) }) };
    },

    // Individuals (top) and moving range (bottom) in test order; points beyond limits in red.
    control: function (d, L) {
      var c = d.control;
      function colours(flags) { return flags.map(function (f) { return f ? C.fail : C.main; }); }
      var traces = [
        { x: c.seq, y: c.sigma, text: c.text, type: "scatter", mode: "lines+markers", name: L.sigma,
          line: { color: "#9fb6cc", width: 1 }, marker: { color: colours(c.beyond_x), size: 5 },
          hovertemplate: "#%{x} %{text}<br>σ %{y:.4g}°<extra></extra>" },
        { x: c.seq, y: c.mr, type: "scatter", mode: "lines+markers", name: L.mr, xaxis: "x", yaxis: "y2",
          line: { color: "#9fb6cc", width: 1 }, marker: { color: colours(c.beyond_mr), size: 4 },
          hovertemplate: "#%{x}<br>MR %{y:.4g}°<extra></extra>" },
      ];
      // Points in a run-rule signal: an open ring over the marker, the rules in the hover.
      var sig = c.seq.map(function (_s, i) { return i; }).filter(function (i) { return c.signal[i]; });
      if (sig.length) traces.push({ x: sig.map(function (i) { return c.seq[i]; }),
        y: sig.map(function (i) { return c.sigma[i]; }), text: sig.map(function (i) { return c.signal[i]; }),
        type: "scatter", mode: "markers", name: c.signal_label,
        marker: { color: "rgba(0,0,0,0)", size: 11, line: { color: C.fail, width: 2 }, symbol: "circle-open" },
        hovertemplate: "#%{x} " + c.signal_label + ": %{text}<extra></extra>" });
      var shapes = [], ann = [];
      var T = c.texts || {};
      function line(y, color, dash, yref, label) {
        if (y == null) return;
        shapes.push(hline(y, color, dash, yref));
        ann.push(note(label, 1.0, "paper", y, yref, color));
      }
      line(c.xbar, C.centre, "solid", "y", "X̄ " + T.xbar);
      line(c.ucl_x, C.ctl, "dash", "y", L.ucl + " " + T.ucl_x);
      line(c.lcl_x, C.ctl, "dash", "y", L.lcl + " " + T.lcl_x);
      line(c.ucl_warn, C.ctl, "dot", "y", c.warn_label);
      line(c.lcl_warn, C.ctl, "dot", "y", c.warn_label);
      line(d.limit, C.limit, "dot", "y", d.limit_short);
      line(c.mr_bar, C.centre, "solid", "y2", "MR̄ " + T.mr_bar);
      line(c.ucl_mr, C.ctl, "dash", "y2", L.ucl + " " + T.ucl_mr);
      ann.forEach(function (a) { a.xanchor = "right"; });
      return { traces: traces, layout: layout({ shapes: shapes, annotations: ann, showlegend: false,
        xaxis: axis(L.order, { anchor: "y2" }), yaxis: axis(L.sigma, { domain: [0.4, 1] }),
        yaxis2: axis(L.mr, { domain: [0, 0.3], rangemode: "tozero" }) }) };
    },

    // Mean σ per bench (± s) of the focus group, against its σ limit and sea-trial σ.
    benches: function (d, L) {
      var rows = d.benches, x = rows.map(function (r) { return r.bench; });
      var traces = [{ type: "bar", name: L.bench_sigma, x: x, y: rows.map(function (r) { return r.mean; }),
        error_y: { type: "data", array: rows.map(function (r) { return r.sd || 0; }), visible: true },
        marker: { color: C.main }, text: rows.map(function (r) { return r.runs + " " + L.runs; }),
        hovertemplate: "%{x}<br>%{y:.4g}° · %{text}<extra></extra>" }];
      var shapes = [], ann = [];
      if (d.limit != null) {
        shapes.push(hline(d.limit, C.limit, "dot"));
        ann.push(note(d.limit_short, 0, "paper", d.limit, "y", C.limit));
      }
      if (d.bench_sea != null) {
        shapes.push(hline(d.bench_sea, C.sea, "dash"));
        ann.push(note(d.bench_sea_text, 0.5, "paper", d.bench_sea, "y", C.sea));
      }
      return { traces: traces, layout: layout({ shapes: shapes, annotations: ann, showlegend: false,
        xaxis: axis(L.bench, { type: "category", tickangle: -30 }), yaxis: axis(L.mean_sigma, { rangemode: "tozero" }) }) };
    },

    // Bench against sea trial for each model and profile.
    sea: function (d, L) {
      var rows = d.sea, g = rows.map(function (r) { return r.group; });
      return { traces: [
        { type: "bar", name: L.bench_sigma, x: g, y: rows.map(function (r) { return r.bench; }), marker: { color: C.main } },
        { type: "bar", name: L.sea_sigma, x: g, y: rows.map(function (r) { return r.sea; }), marker: { color: C.sea } },
      ], layout: layout({ barmode: "group", xaxis: axis("", { type: "category", tickangle: -30 }),
        yaxis: axis(L.sigma) }) };
    },

    // Batch page: σ of every tested device against its limit.
    batch: function (d, L) {
      var r = d.devices;
      var col = r.verdict.map(function (v) { return v === "pass" ? C.pass : (v === "fail" ? C.fail : C.muted); });
      return { traces: [
        { type: "bar", x: r.serial, y: r.sigma, marker: { color: col }, name: L.sigma },
        { type: "scatter", mode: "lines", x: r.serial, y: r.limit, name: L.limit,
          line: { color: C.limit, dash: "dash", shape: "hvh" } },
      ], layout: layout({ xaxis: axis("", { type: "category", tickangle: -45 }), yaxis: axis(L.sigma) }) };
    },

    // Device page: σ of each counting run over time against its limit.
    device: function (d, L) {
      var r = d.runs;
      var col = r.verdict.map(function (v) { return v === "pass" ? C.pass : (v === "fail" ? C.fail : C.muted); });
      return { traces: [
        { type: "scatter", mode: "markers+lines", x: r.tested_at, y: r.sigma, text: r.bench, name: L.sigma,
          marker: { color: col, size: 9 }, line: { color: "#9fb6cc" },
          hovertemplate: "%{x}<br>%{text}: σ %{y:.4g}°<extra></extra>" },
        { type: "scatter", mode: "lines", x: r.tested_at, y: r.limit, name: L.limit,
          line: { color: C.limit, dash: "dash", shape: "hv" } },
      ], layout: layout({ xaxis: axis(L.tested_at, dateAxis(r.tested_at)),
        yaxis: axis(L.sigma, { rangemode: "tozero" }) }) };
    },
  };

  function draw() {
    var src = document.getElementById("stats-data");
    if (!src || !window.DynerrDraw) return;
    var data = JSON.parse(src.textContent);
    if (data.separators) SEPARATORS = data.separators;
    document.querySelectorAll("[data-stats-plot]").forEach(function (el) {
      var build = BUILDERS[el.dataset.statsPlot];
      if (!build) return;
      // Built when the figure nears the viewport.
      window.DynerrDraw.newPlot(el, function () { return build(data, data.labels || {}); },
        null, CONFIG);
    });
  }

  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", draw);
  else draw();
})();
