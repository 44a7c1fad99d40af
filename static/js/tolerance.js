/* The tolerance form: the values of the chosen preset, shown before saving.
 *
 * Markup (templates/certificates/tolerance_form.html):
 *   <form data-form="tolerance" data-preset-values-url="…">
 *     <select name="preset">, error_model, latitude_deg, profile, device_model …
 *     <div data-preset-values></div>             the server's fragment goes here
 *     <button name="show_values" data-show-values> (the way without script)
 * As a preset, its error model, the latitude, the profile or the model change, the server's
 * computation (certificates.views.preset_shown: the values saved) is fetched and shown; the
 * "Show the preset's values" button is then not needed and is hidden.
 */
(function () {
  "use strict";

  var FIELDS = ["preset", "error_model", "latitude_deg", "profile", "device_model"];

  function init(form) {
    var url = form.dataset.presetValuesUrl;
    var box = form.querySelector("[data-preset-values]");
    if (!url || !box || !window.fetch) return;
    var button = form.querySelector("[data-show-values]");
    if (button) button.hidden = true;
    var seq = 0;
    function refresh() {
      var params = new URLSearchParams();
      FIELDS.forEach(function (name) {
        var el = form.elements[name];
        if (el && el.value) params.append(name, el.value);
      });
      var mine = ++seq;
      if (!params.get("preset")) { box.innerHTML = ""; return; }
      fetch(url + "?" + params.toString(), { credentials: "same-origin", headers: { "X-Requested-With": "XMLHttpRequest" } })
        .then(function (res) { return res.ok ? res.text() : ""; })
        .then(function (html) { if (mine === seq) box.innerHTML = html; })
        .catch(function () { if (button) button.hidden = false; });
    }
    FIELDS.forEach(function (name) {
      var el = form.elements[name];
      if (el) el.addEventListener("change", refresh);
    });
    if (form.elements.preset && form.elements.preset.value) refresh();
  }

  function start() {
    document.querySelectorAll("form[data-form=tolerance]").forEach(init);
  }
  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", start);
  else start();
})();
