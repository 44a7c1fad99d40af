/* dynerr plot drawing: shared by static/js/plots.js and static/js/stats.js.
 *
 * - A figure is drawn when it scrolls into view (IntersectionObserver), not all at page load;
 *   before printing every figure still waiting is drawn.
 * - Every trace is SVG ("scatter"). "scattergl" is used only for a trace of more than
 *   LIMIT points, and only when the plotly bundle has that trace type and the browser gives a
 *   WebGL context; otherwise such a trace is thinned to LIMIT points (per-bucket extremes and
 *   highlighted points kept) and drawn as SVG. So no chart needs WebGL and plotly never shows
 *   its "WebGL is not supported" notice. The vendored cartesian bundle has no WebGL traces.
 * Plain ES2017 and window.Plotly (static/vendor/plotly/plotly-cartesian.min.js).
 */
(function () {
  "use strict";

  var LIMIT = 10000;
  var webgl = null;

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

  var pending = new Map();  // element -> draw function not yet run
  var observer = null;

  function run(el) {
    var fn = pending.get(el);
    if (!fn) return;
    pending.delete(el);
    if (observer) observer.unobserve(el);
    fn();
  }

  /* Plotly.newPlot(el, ...) once `el` is near the viewport; el.dataset.drawn = "1" and a
   * "dynerr:plotted" event when plotly has drawn it. */
  function newPlot(el, traces, layout, config) {
    var draw = function () {
      var done = function () {
        el.dataset.drawn = "1";
        el.dispatchEvent(new CustomEvent("dynerr:plotted", { bubbles: true }));
      };
      var p = window.Plotly.newPlot(el, prepare(traces), layout, config);
      if (p && p.then) p.then(done); else done();
    };
    pending.set(el, draw);
    if (!("IntersectionObserver" in window)) { run(el); return; }
    if (!observer) {
      observer = new IntersectionObserver(function (entries) {
        entries.forEach(function (e) { if (e.isIntersecting) run(e.target); });
      }, { rootMargin: "200px 0px" });
    }
    observer.observe(el);
  }

  function drawAll() { Array.from(pending.keys()).forEach(run); }

  window.addEventListener("beforeprint", drawAll);
  window.DynerrDraw = {
    LIMIT: LIMIT, newPlot: newPlot, prepare: prepare, thinIndex: thinIndex,
    webglUsable: webglUsable, drawAll: drawAll,
    pending: function () { return pending.size; },
  };
})();
