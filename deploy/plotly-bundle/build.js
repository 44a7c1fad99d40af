// Builds static/vendor/plotly/plotly-dynerr.min.js from the npm packages pinned in
// package-lock.json, with the options plotly.js 3.7.0 builds its own dist bundles with
// (its esbuild-config.js, minified). See static/vendor/plotly/README.md.
'use strict';
const path = require('path');
const esbuild = require('esbuild');
const { environmentPlugin } = require('esbuild-plugin-environment');
const { glsl } = require('esbuild-plugin-glsl');
const InlineCSSPlugin = require('esbuild-plugin-inline-css');

const version = require('plotly.js/package.json').version;

// plotly.js's registry requires maplibre-gl's style sheet only when a map trace is registered,
// which this bundle never does; esbuild would still inline its 65 kB. An empty module instead.
const noMapCss = {
  name: 'no-map-css',
  setup(build) {
    build.onResolve({ filter: /^maplibre-gl\/dist\/maplibre-gl\.css$/ }, () => ({
      path: 'maplibre-gl.css',
      namespace: 'dynerr-empty',
    }));
    build.onLoad({ filter: /.*/, namespace: 'dynerr-empty' }, () => ({ contents: '', loader: 'js' }));
  },
};
const out = path.join(__dirname, '..', '..', 'static', 'vendor', 'plotly', 'plotly-dynerr.min.js');

esbuild
  .build({
    entryPoints: [path.join(__dirname, 'index-dynerr.js')],
    outfile: out,
    format: 'iife',
    globalName: 'Plotly',
    bundle: true,
    minify: true,
    sourcemap: false,
    plugins: [noMapCss, InlineCSSPlugin(), glsl({ minify: true }), environmentPlugin({ NODE_DEBUG: false })],
    alias: { stream: 'stream-browserify' },
    define: { global: 'window', 'define.amd': 'false' },
    target: 'es2016',
    logLevel: 'info',
    banner: {
      js:
        '/**\n* plotly.js (dynerr: scatter, bar, box - minified) v' + version +
        '\n* Copyright 2012-2026, Plotly, Inc.\n* All rights reserved.\n* Licensed under the MIT license\n*/',
    },
  })
  .catch(() => process.exit(1));
