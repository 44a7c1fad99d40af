/* dynerr type-test figures: drawn from the figure a result stores (testing/typetests/figures.py).
 *
 * <div data-typetest-plot="TEST" data-source="ID">: ID names a json_script element holding
 * {x, y, traces: [{name, x, y, mode, error_y?, dash?, legend?, big?, side?}], bands: [{name,
 * x0, x1, y0, y1}]}; axis and trace names are keys translated by the json_script element
 * "typetest-labels". Plotly is loaded and drawn by window.DynerrDraw (static/js/plotdraw.js).
 */
(function () {
  "use strict";

  var COLORS = {
    measured: "#9aa8b6", error: "#b42318", heading: "#1f5f8b", plateau: "#123a5c",
    readings: "#d9822b", settle_readings: "#1f7a46", fit: "#1f7a46", limit: "#b42318",
    interval: "#1f5f8b", from_rest: "#1f5f8b",
  };
  var FONT = { family: "system-ui, -apple-system, Segoe UI, Roboto, sans-serif", size: 12, color: "#1c2430" };
  var CONFIG = { responsive: true, displaylogo: false, modeBarButtonsToRemove: ["lasso2d", "select2d"] };

  function json(id) {
    var el = document.getElementById(id);
    return el ? JSON.parse(el.textContent) : null;
  }

  function build(fig, L) {
    var traces = (fig.traces || []).map(function (t) {
      var name = L[t.name] || t.name;
      if (t.side) name += " " + t.side;
      var tr = {
        x: t.x, y: t.y, type: "scatter", mode: t.mode || "lines", name: name,
        showlegend: t.legend !== false,
        line: { color: COLORS[t.name] || "#5b7083", width: 1.2, dash: t.dash ? "dash" : "solid" },
        marker: { color: COLORS[t.name] || "#5b7083", size: t.big ? 8 : 3 },
      };
      if (t.error_y) tr.error_y = { type: "data", array: t.error_y, visible: true };
      return tr;
    });
    var shapes = (fig.bands || []).map(function (b) {
      return { type: "rect", x0: b.x0, x1: b.x1, y0: b.y0, y1: b.y1, line: { width: 0 },
        fillcolor: b.name === "limit" ? "rgba(31,122,70,0.10)" : "rgba(42,122,184,0.15)", layer: "below" };
    });
    var layout = {
      font: FONT, margin: { l: 70, r: 30, t: 20, b: 50 }, paper_bgcolor: "#ffffff",
      plot_bgcolor: "#ffffff", hovermode: "closest", shapes: shapes,
      legend: { orientation: "h", x: 0, y: 1.12, bgcolor: "rgba(255,255,255,0)" },
      xaxis: { title: { text: L[fig.x] || fig.x }, zeroline: false, gridcolor: "#e6e9ee" },
      yaxis: { title: { text: L[fig.y] || fig.y }, zeroline: false, gridcolor: "#e6e9ee" },
    };
    if (/^ru/.test(document.documentElement.lang || "")) layout.separators = ", ";
    return { traces: traces, layout: layout };
  }

  function renderAll() {
    if (!window.DynerrDraw) return;
    var L = json("typetest-labels") || {};
    document.querySelectorAll("[data-typetest-plot]").forEach(function (el) {
      window.DynerrDraw.newPlot(el, function () {
        var fig = json(el.dataset.source);
        if (!fig || !(fig.traces || []).length) {
          el.textContent = L.no_data || "No data for this figure.";
          el.classList.add("muted");
          return null;
        }
        return build(fig, L);
      }, null, CONFIG);
    });
  }

  window.DynerrTypeTests = { render: renderAll, build: build };
  if (document.readyState === "loading") {
    document.addEventListener("DOMContentLoaded", renderAll);
  } else {
    renderAll();
  }
})();
