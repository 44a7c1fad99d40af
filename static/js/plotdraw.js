/* dynerr plot drawing: shared by static/js/plots.js and static/js/stats.js.
 *
 * - plotly.js is off the critical path: no page loads it with a <script> tag. This file loads
 *   it (the URL in the data-plotly attribute of its own <script>: templates/includes/
 *   plotdraw.html) once, async, when the first figure comes within ROOT_MARGIN of the viewport
 *   (IntersectionObserver), then draws every figure that is near the viewport; the others are
 *   drawn as they are scrolled to. Without IntersectionObserver every figure is drawn at once.
 *   Before printing every figure still waiting is drawn (when plotly is already there).
 * - Until it is drawn a figure shows its placeholder (templates/includes/plot_loading.html:
 *   "Loading plot…" on a light box of the figure's size, from the CSS), removed when drawn.
 * - Every trace is SVG ("scatter"). "scattergl" is used only for a trace of more than
 *   LIMIT points, and only when the plotly bundle has that trace type and the browser gives a
 *   WebGL context; otherwise such a trace is thinned to LIMIT points (per-bucket extremes and
 *   highlighted points kept) and drawn as SVG. So no chart needs WebGL and plotly never shows
 *   its "WebGL is not supported" notice. The vendored bundle has no WebGL traces.
 * Plain ES2017; window.Plotly once loaded (static/vendor/plotly/plotly-dynerr.min.js).
 */
(function () {
  "use strict";

  var LIMIT = 10000;
  // How near the viewport (px above and below) a figure starts loading plotly and drawing.
  var ROOT_MARGIN = "300px 0px";
  var webgl = null;
  var me = document.currentScript;
  var PLOTLY_URL = (me && me.dataset.plotly) || "";
  var LOAD_ERROR = (me && me.dataset.plotError) || "The plot could not be loaded (plots.load_failed).";

  function hasTraceType(type) {
    var P = window.Plotly;
    if (!P) return false;
    try {
      return !!(P.PlotSchema && P.PlotSchema.get().traces[type]);
    } catch (_e) {
      return false;
    }
  }

  // True when WebGL traces can really be drawn here: the bundle has scattergl and the
  // browser hands out a WebGL context (not so with --disable-webgl, in many VMs and RDP).
  function webglUsable() {
    if (!window.Plotly) return false;  // not loaded yet: asked again once it is
    if (webgl === null) {
      webgl = false;
      if (hasTraceType("scattergl")) {
        try {
          var c = document.createElement("canvas");
          webgl = !!(c.getContext("webgl") || c.getContext("experimental-webgl"));
        } catch (_e) {
          webgl = false;
        }
      }
    }
    return webgl;
  }

  function isArray(v) { return Array.isArray(v) || ArrayBuffer.isView(v); }

  function pointCount(t) {
    var n = 0;
    if (isArray(t.x)) n = t.x.length;
    if (isArray(t.y)) n = Math.max(n, t.y.length);
    return n;
  }

  function missing(v) { return v == null || (typeof v === "number" && !isFinite(v)); }

  // The most frequent entry of a per-point array (the "ordinary" colour of a trace).
  function mode(values) {
    var counts = new Map(), best = null, most = -1;
    for (var i = 0; i < values.length; i++) {
      var k = values[i], c = (counts.get(k) || 0) + 1;
      counts.set(k, c);
      if (c > most) { most = c; best = k; }
    }
    return best;
  }

  /* The indices of at most about `limit` points of y that keep its shape: for each of
   * limit/2 consecutive buckets the smallest and the largest value (in their order), the
   * first and last points, the first missing value of a bucket (a gap stays a gap), and every
   * index in `keep` (points a trace highlights, e.g. beyond the control limits). */
  function thinIndex(y, limit, keep) {
    var n = y.length, buckets = Math.max(1, Math.floor(limit / 2));
    var size = n / buckets, out = [];
    for (var b = 0; b < buckets; b++) {
      var lo = Math.floor(b * size), hi = Math.min(n, Math.floor((b + 1) * size));
      if (hi <= lo) continue;
      var iMin = -1, iMax = -1, iGap = -1;
      for (var i = lo; i < hi; i++) {
        var v = y[i];
        if (missing(v)) { if (iGap < 0) iGap = i; continue; }
        if (iMin < 0 || v < y[iMin]) iMin = i;
        if (iMax < 0 || v > y[iMax]) iMax = i;
      }
      [iMin, iMax, iGap].forEach(function (i) { if (i >= 0) out.push(i); });
    }
    out.push(0, n - 1);
    keep.forEach(function (i) { out.push(i); });
    out.sort(function (a, b) { return a - b; });
    return out.filter(function (v, i) { return i === 0 || v !== out[i - 1]; });
  }

  function pick(values, idx) {
    var out = new Array(idx.length);
    for (var i = 0; i < idx.length; i++) out[i] = values[idx[i]];
    return out;
  }

  // A copy of trace `t` (n points) with only the points at `idx`: every per-point array
  // (x, y, text, customdata, marker colour/size/symbol/opacity, marker line colour) is cut alike.
  function subset(t, n, idx) {
    var c = Object.assign({}, t);
    Object.keys(t).forEach(function (k) {
      if (isArray(t[k]) && t[k].length === n) c[k] = pick(t[k], idx);
    });
    if (t.marker) {
      c.marker = Object.assign({}, t.marker);
      ["color", "size", "symbol", "opacity"].forEach(function (k) {
        if (isArray(t.marker[k]) && t.marker[k].length === n) c.marker[k] = pick(t.marker[k], idx);
      });
      if (t.marker.line && isArray(t.marker.line.color) && t.marker.line.color.length === n) {
        c.marker.line = Object.assign({}, t.marker.line, { color: pick(t.marker.line.color, idx) });
      }
    }
    return c;
  }

  function thin(t, n) {
    var y = isArray(t.y) && t.y.length === n ? t.y : t.x;
    var keep = [];
    var colour = t.marker && t.marker.color;
    if (isArray(colour) && colour.length === n) {
      var usual = mode(colour);
      for (var i = 0; i < n; i++) if (colour[i] !== usual) keep.push(i);
    }
    var out = subset(t, n, thinIndex(y, LIMIT, keep));
    out.meta = Object.assign({}, t.meta || {}, { thinned_from: n });
    return out;
  }

  /* The traces as they are drawn here: SVG "scatter" unless a trace has more than LIMIT points
   * and WebGL is usable ("scattergl"); a big trace without WebGL is thinned to SVG. */
  function prepare(traces, opts) {
    // Asked only for a big trace: looking into the bundle's trace types is not free.
    var gl = function () { return opts && "webgl" in opts ? opts.webgl : webglUsable(); };
    return traces.map(function (t) {
      var type = t.type || "scatter";
      if (type !== "scatter" && type !== "scattergl") return t;
      var n = pointCount(t);
      if (n > LIMIT && gl()) return Object.assign({}, t, { type: "scattergl" });
      var svg = type === "scatter" ? t : Object.assign({}, t, { type: "scatter" });
      return n > LIMIT ? thin(svg, n) : svg;
    });
  }

  var loading = null;  // the one promise of plotly's script

  /* A promise of window.Plotly: the bundle's <script> is added once (async); a failed load
   * may be tried again by the next figure that comes into view. */
  function loadPlotly() {
    if (window.Plotly) return Promise.resolve(window.Plotly);
    if (!loading) {
      loading = new Promise(function (resolve, reject) {
        if (!PLOTLY_URL) { reject(new Error("plots.no_bundle: no data-plotly URL")); return; }
        var add = function () {
          var s = document.createElement("script");
          s.src = PLOTLY_URL;
          s.async = true;
          s.onload = function () {
            if (window.Plotly) resolve(window.Plotly);
            else reject(new Error("plots.load_failed: no window.Plotly"));
          };
          s.onerror = function () { reject(new Error("plots.load_failed: " + PLOTLY_URL)); };
          document.head.appendChild(s);
        };
        // After the frame being drawn now is painted: the page's numbers show first, then
        // plotly's script runs (a hidden page draws no frame: at once).
        if (document.hidden || !window.requestAnimationFrame) add();
        else requestAnimationFrame(function () { setTimeout(add, 0); });
      });
      loading.catch(function () { loading = null; });
    }
    return loading;
  }

  // element -> {build, draw, fig} of a figure not drawn yet: build() gives {traces, layout}
  // (or null: nothing to draw), called once; draw(fig) draws it with plotly.
  var pending = new Map();
  var observer = null;

  function placeholder(el) { return el.querySelector(":scope > .plot-loading"); }

  function run(el) {
    var entry = pending.get(el);
    if (!entry) return;
    pending.delete(el);
    if (observer) observer.unobserve(el);
    if (entry.fig === undefined) entry.fig = entry.build();
    if (!entry.fig) return;  // nothing to draw (the builder said so): plotly is not loaded
    loadPlotly().then(function () { entry.draw(entry.fig); }, function (err) {
      var ph = placeholder(el);
      if (ph) { ph.textContent = LOAD_ERROR; ph.classList.add("failed"); }
      el.dataset.drawn = "error";
      if (window.console) console.error(err);
      // Still waiting: drawAll() (printing) tries the load again, as does any other figure
      // scrolled into view; a reload of the page draws it.
      pending.set(el, entry);
    });
  }

  /* Plotly.newPlot(el, traces, layout, config) once `el` is near the viewport (plotly loaded
   * first, once); el.dataset.drawn = "1" and a "dynerr:plotted" event when plotly has drawn it.
   * `traces` may be a function returning {traces, layout} (or null: nothing to draw, plotly is
   * not loaded for it), called only then: a page's figures cost nothing before. */
  function newPlot(el, traces, layout, config) {
    var build = typeof traces === "function" ? traces
      : function () { return { traces: traces, layout: layout }; };
    var draw = function (fig) {
      var done = function () {
        el.dataset.drawn = "1";
        el.dispatchEvent(new CustomEvent("dynerr:plotted", { bubbles: true }));
      };
      var ph = placeholder(el);
      if (ph) ph.remove();
      var p = window.Plotly.newPlot(el, prepare(fig.traces), fig.layout, config);
      if (p && p.then) p.then(done); else done();
    };
    pending.set(el, { build: build, draw: draw, fig: undefined });
    if (!("IntersectionObserver" in window)) { run(el); return; }
    if (!observer) {
      observer = new IntersectionObserver(function (entries) {
        entries.forEach(function (e) { if (e.isIntersecting) run(e.target); });
      }, { rootMargin: ROOT_MARGIN });
    }
    observer.observe(el);
  }

  // Every figure still waiting (before printing): at once when plotly is there.
  function drawAll() { Array.from(pending.keys()).forEach(run); }

  window.addEventListener("beforeprint", drawAll);
  window.DynerrDraw = {
    LIMIT: LIMIT, ROOT_MARGIN: ROOT_MARGIN, newPlot: newPlot, prepare: prepare,
    thinIndex: thinIndex, webglUsable: webglUsable, drawAll: drawAll, load: loadPlotly,
    pending: function () { return pending.size; },
  };
})();
