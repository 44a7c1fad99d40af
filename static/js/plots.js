/* dynerr plots: plotly figures drawn from curves embedded in the page with json_script.
 *
 * Each figure is a <div data-plot="KIND" data-source="ID" [data-key="KEY"]>; ID names a
 * <script type="application/json"> element and KEY an optional member of its object. Axis
 * labels come translated from the json_script element "plot-labels". No build step: plain
 * ES2017 and window.DynerrDraw (static/js/plotdraw.js: plotly.js loaded by it once a figure
 * nears the viewport, drawn when scrolled into view, SVG traces, no WebGL needed).
 */
(function () {
  "use strict";

  var COLORS = {
    reference: "#5b7083",
    device: "#d9822b",
    error: "#b42318",
    psd: "#1f5f8b",
    cumulative: "#1f7a46",
    band: "rgba(42,122,184,0.12)",
    target: "#123a5c",
    achieved: "#d9822b",
    alarm: "#c58a00",
    abort: "#b42318",
    raw: "#9aa8b6",
    coherence: "#6b4fa0",
  };
  var FONT = { family: "system-ui, -apple-system, Segoe UI, Roboto, sans-serif", size: 12, color: "#1c2430" };

  function labels() {
    var el = document.getElementById("plot-labels");
    return el ? JSON.parse(el.textContent) : {};
  }

  // Each json_script element parsed once, when its first figure is drawn (the run page's
  // curves are some 200 kB: not parsed five times, nor before a figure nears the viewport).
  var parsed = new Map();
  function source(el) {
    var id = el.dataset.source;
    if (!parsed.has(id)) {
      var src = document.getElementById(id);
      parsed.set(id, src ? JSON.parse(src.textContent) : null);
    }
    var data = parsed.get(id);
    if (el.dataset.key) data = data ? data[el.dataset.key] : null;
    return data;
  }

  function baseLayout(extra) {
    var layout = {
      font: FONT,
      margin: { l: 70, r: 30, t: 20, b: 50 },
      paper_bgcolor: "#ffffff",
      plot_bgcolor: "#ffffff",
      hovermode: "closest",
      legend: { orientation: "h", x: 0, y: 1.12, bgcolor: "rgba(255,255,255,0)" },
    };
    // Decimal comma where the page's language writes one (Russian), as the tables do.
    if (/^ru/.test(document.documentElement.lang || "")) layout.separators = ", ";
    return Object.assign(layout, extra || {});
  }

  function axis(title, extra) {
    return Object.assign({
      title: { text: title },
      gridcolor: "#e6eaef",
      zerolinecolor: "#c9d1da",
      linecolor: "#9aa8b6",
      mirror: true,
      ticks: "outside",
      exponentformat: "power",
    }, extra || {});
  }

  // Points with f > 0 and G > 0 only: a log–log axis cannot show the others.
  function positive(f, g) {
    var xs = [], ys = [];
    for (var i = 0; i < f.length; i++) {
      if (f[i] > 0 && g[i] > 0 && isFinite(g[i])) { xs.push(f[i]); ys.push(g[i]); }
    }
    return [xs, ys];
  }

  function extent(values) {
    var lo = Infinity, hi = -Infinity;
    for (var i = 0; i < values.length; i++) {
      var v = values[i];
      if (v > 0 && isFinite(v)) { if (v < lo) lo = v; if (v > hi) hi = v; }
    }
    return [lo, hi];
  }

  // A shaded frequency band drawn as a filled trace: exact on log axes, and it has a legend entry.
  function bandTrace(lo, hi, ymin, ymax, name, color, yaxis) {
    return {
      x: [lo, hi, hi, lo, lo], y: [ymin, ymin, ymax, ymax, ymin],
      type: "scatter", mode: "lines", fill: "toself", fillcolor: color,
      line: { width: 0 }, name: name, hoverinfo: "skip", yaxis: yaxis || "y",
    };
  }

  var CONFIG = { responsive: true, displaylogo: false, modeBarButtonsToRemove: ["lasso2d", "select2d"] };

  var BUILDERS = {
    // Error PSD (formula 1), log–log deg²/Hz vs Hz, motion band shaded, cumulative variance.
    psd: function (data, L) {
      var psd = data.psd || data;
      var pts = positive(psd.f, psd.G);
      var ext = extent(pts[1]);
      var traces = [];
      if (data.motion_band && pts[0].length) {
        traces.push(bandTrace(data.motion_band[0], data.motion_band[1], ext[0] / 2, ext[1] * 2,
          L.motion_band || "motion band", COLORS.band));
      }
      traces.push({ x: pts[0], y: pts[1], type: "scatter", mode: "lines", name: L.psd_error || "PSD",
        line: { color: COLORS.psd, width: 1.8 },
        hovertemplate: "%{x:.4g} Hz<br>%{y:.3e} " + (L.unit_psd || "deg²/Hz") + "<extra></extra>" });
      if (psd.cumulative) {
        traces.push({ x: psd.f.filter(function (v) { return v > 0; }),
          y: psd.cumulative.filter(function (_, i) { return psd.f[i] > 0; }),
          type: "scatter", mode: "lines", name: L.cumulative || "cumulative variance",
          yaxis: "y2", line: { color: COLORS.cumulative, width: 1.5, dash: "dash" },
          hovertemplate: "%{x:.4g} Hz<br>%{y:.4g} " + (L.unit_var || "deg²") + "<extra></extra>" });
      }
      return {
        traces: traces,
        layout: baseLayout({
          margin: { l: 75, r: 75, t: 20, b: 50 },
          xaxis: axis(L.frequency || "frequency, Hz", { type: "log" }),
          yaxis: axis(L.psd_axis || "PSD, deg²/Hz", { type: "log",
            range: pts[1].length ? [Math.log10(ext[0] / 2), Math.log10(ext[1] * 2)] : undefined }),
          yaxis2: axis(L.cumulative_axis || "cumulative variance, deg²", { overlaying: "y", side: "right",
            rangemode: "tozero", showgrid: false, mirror: false }),
        }),
      };
    },

    // Reference, device and error against time (decimated with the peaks kept, by the server).
    series: function (data, L) {
      var s = data.series || data;
      return {
        // The device is drawn first so the reference lies above it (a device that tracks
        // well would otherwise hide the reference entirely); the legend keeps reference first.
        traces: [
          { x: s.t, y: s.y, type: "scatter", mode: "lines", name: L.device || "device",
            line: { color: COLORS.device, width: 1 }, legendrank: 2 },
          { x: s.t, y: s.x, type: "scatter", mode: "lines", name: L.reference || "reference",
            line: { color: COLORS.reference, width: 1 }, legendrank: 1 },
          { x: s.t, y: s.e, type: "scatter", mode: "lines", name: L.error || "error",
            line: { color: COLORS.error, width: 1 }, xaxis: "x", yaxis: "y2" },
        ],
        layout: baseLayout({
          grid: { rows: 2, columns: 1, subplots: [["xy"], ["xy2"]], roworder: "top to bottom" },
          xaxis: axis(L.time || "time, s", { anchor: "y2" }),
          yaxis: axis(L.angle || "angle, °", { domain: [0.42, 1] }),
          yaxis2: axis(L.error_axis || "error, °", { domain: [0, 0.32] }),
        }),
      };
    },

    // Correlation function of the error R_ε(τ) (formula 2).
    corr: function (data, L) {
      var c = data.corr || data;
      return {
        traces: [{ x: c.lag_s, y: c.r_e, type: "scatter", mode: "lines", name: "Rε(τ)",
          line: { color: COLORS.error, width: 1.5 } }],
        layout: baseLayout({
          showlegend: false,
          xaxis: axis(L.lag || "lag τ, s"),
          yaxis: axis(L.corr_axis || "Rε(τ), deg²"),
        }),
      };
    },

    // Frequency response H = Sxy/Sxx: gain, phase and coherence.
    response: function (data, L) {
      var r = data.response || data;
      var xa = { type: "log" };
      return {
        traces: [
          { x: r.f, y: r.gain, type: "scatter", mode: "lines", name: L.gain || "gain",
            line: { color: COLORS.psd, width: 1.5 }, yaxis: "y" },
          { x: r.f, y: r.phase_deg, type: "scatter", mode: "lines", name: L.phase || "phase, °",
            line: { color: COLORS.device, width: 1.5 }, yaxis: "y2", xaxis: "x" },
          { x: r.f, y: r.coherence, type: "scatter", mode: "lines", name: L.coherence || "coherence",
            line: { color: COLORS.coherence, width: 1.5 }, yaxis: "y3", xaxis: "x" },
        ],
        layout: baseLayout({
          xaxis: axis(L.frequency || "frequency, Hz", Object.assign({ anchor: "y3" }, xa)),
          yaxis: axis(L.gain || "gain", { domain: [0.7, 1] }),
          yaxis2: axis(L.phase || "phase, °", { domain: [0.37, 0.65] }),
          yaxis3: axis(L.coherence || "coherence", { domain: [0, 0.32], range: [0, 1.05] }),
        }),
      };
    },

    // Bench motion achieved against the program's target spectrum with alarm and abort bands.
    motion: function (data, L) {
      var m = data.motion || data;
      var top = Math.max(extent(m.target)[1], extent(m.achieved)[1]);
      // Six decades below the peak are enough: the target's tails outside its band are ~0.
      var floor = top * 1e-6;
      function clip(values, k) {
        return values.map(function (g) { return g != null && g * (k || 1) > floor ? g * (k || 1) : null; });
      }
      var traces = [];
      [["abort", m.abort_db, COLORS.abort, "dot"], ["alarm", m.alarm_db, COLORS.alarm, "dash"]].forEach(function (b) {
        if (b[1] == null) return;
        var k = Math.pow(10, b[1] / 10);
        var name = (L[b[0]] || b[0]) + " ±" + b[1] + " dB";
        traces.push({ x: m.f, y: clip(m.target, k), type: "scatter", mode: "lines", name: name,
          line: { color: b[2], width: 1, dash: b[3] }, legendgroup: b[0], connectgaps: false });
        traces.push({ x: m.f, y: clip(m.target, 1 / k), type: "scatter", mode: "lines", showlegend: false,
          line: { color: b[2], width: 1, dash: b[3] }, legendgroup: b[0], connectgaps: false });
      });
      traces.push({ x: m.f, y: clip(m.target), type: "scatter", mode: "lines", name: L.target || "target",
        line: { color: COLORS.target, width: 2 }, connectgaps: false });
      traces.push({ x: m.f, y: clip(m.achieved), type: "scatter", mode: "lines", name: L.achieved || "achieved",
        line: { color: COLORS.achieved, width: 1.5 }, connectgaps: false });
      return {
        traces: traces,
        layout: baseLayout({
          xaxis: axis(L.frequency || "frequency, Hz", { type: "log" }),
          yaxis: axis(L.motion_axis || "motion PSD, deg²/Hz", { type: "log",
            range: isFinite(top) && top > 0 ? [Math.log10(floor), Math.log10(top * 4)] : undefined }),
        }),
      };
    },

    // A sea-state profile: the smoothed spectrum, and the raw estimate when made from a record.
    profile: function (data, L) {
      var traces = [];
      var meta = data.meta || {};
      var raw = meta.raw_G && meta.raw_G.length === data.f.length ? meta.raw_G : null;
      var top = Math.max(extent(data.G)[1], raw ? extent(raw)[1] : 0);
      var floor = top * 1e-6;  // a parametric profile's tails fall to ~0: show six decades
      function clip(values) { return values.map(function (g) { return g > floor ? g : null; }); }
      if (raw) {
        traces.push({ x: data.f, y: clip(raw), type: "scatter", mode: "lines", name: L.raw || "raw estimate",
          line: { color: COLORS.raw, width: 1 } });
      }
      traces.push({ x: data.f, y: clip(data.G), type: "scatter", mode: "lines",
        name: raw ? (L.smoothed || "smoothed (variance kept)") : (L.profile || "profile"),
        line: { color: COLORS.psd, width: 2 } });
      return {
        traces: traces,
        layout: baseLayout({
          showlegend: !!raw,
          xaxis: axis(L.frequency || "frequency, Hz", { type: "log" }),
          yaxis: axis(L.profile_axis || "PSD of the angle, deg²/Hz", { type: "log",
            range: top > 0 ? [Math.log10(floor), Math.log10(top * 3)] : undefined }),
        }),
      };
    },

    // A bench program's components as a stem plot of amplitudes.
    components: function (data, L) {
      var f = data.frequencies_hz || data.f || [];
      var amp = data.amplitudes_deg || data.amplitudes || [];
      var xs = [], ys = [];
      for (var i = 0; i < f.length; i++) { xs.push(f[i], f[i], null); ys.push(0, amp[i], null); }
      return {
        traces: [
          { x: xs, y: ys, type: "scatter", mode: "lines", line: { color: COLORS.psd, width: 1 },
            hoverinfo: "skip", showlegend: false },
          { x: f, y: amp, type: "scatter", mode: "markers", name: L.amplitude || "amplitude, °",
            marker: { color: COLORS.psd, size: 4 }, hovertemplate: "%{x:.4g} Hz<br>%{y:.4g}°<extra></extra>" },
        ],
        layout: baseLayout({
          showlegend: false,
          xaxis: axis(L.frequency || "frequency, Hz"),
          yaxis: axis(L.amplitude || "amplitude, °", { rangemode: "tozero" }),
        }),
      };
    },

    // A program's motion against time (a preview of the first seconds).
    motion_time: function (data, L) {
      return {
        traces: [{ x: data.t, y: data.x, type: "scatter", mode: "lines", name: L.angle || "angle, °",
          line: { color: COLORS.reference, width: 1 } }],
        layout: baseLayout({ showlegend: false, xaxis: axis(L.time || "time, s"), yaxis: axis(L.angle || "angle, °") }),
      };
    },
  };

  function noData(el, L) {
    el.textContent = L.no_data || "No data for this figure.";
    el.classList.add("muted");
  }

  // The figure is built when it nears the viewport (DynerrDraw calls the function then).
  function draw(el, L) {
    var builder = BUILDERS[el.dataset.plot];
    if (!builder) { noData(el, L); return; }
    window.DynerrDraw.newPlot(el, function () {
      var data = source(el);
      if (!data) { noData(el, L); return null; }
      return builder(data, L);
    }, null, CONFIG);
  }

  function renderAll() {
    if (!window.DynerrDraw) return;
    var L = labels();
    document.querySelectorAll("[data-plot]").forEach(function (el) { draw(el, L); });
  }

  window.DynerrPlots = { render: renderAll, builders: BUILDERS };
  if (document.readyState === "loading") {
    document.addEventListener("DOMContentLoaded", renderAll);
  } else {
    renderAll();
  }
})();
