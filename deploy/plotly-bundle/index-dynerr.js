'use strict';
// dynerr's plotly.js: the core (the scatter trace is always in it) and the two other trace
// types the pages draw (static/js/plots.js, static/js/stats.js): bar and box. No calendars
// component (the pages use Gregorian dates only) and no WebGL trace (static/js/plotdraw.js
// thins a trace of more than 10 000 points to SVG when scattergl is absent).
var Plotly = require('plotly.js/lib/core');

Plotly.register([require('plotly.js/lib/bar'), require('plotly.js/lib/box')]);

module.exports = Plotly;
