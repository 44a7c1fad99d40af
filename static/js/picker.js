/* dynerr — a searchable <select>: a search box above every select[data-searchable] hides the
   options that do not contain what is typed (case-insensitive, every word must match) and
   selects the only one left. Usable at hundreds of serials; without script the select is
   unchanged. No inline script: loaded with <script src> (Content-Security-Policy). */
(function () {
  "use strict";

  function words(text) {
    return text.toLowerCase().split(/\s+/).filter(Boolean);
  }

  function enhance(select) {
    if (select.dataset.searchReady) return;
    select.dataset.searchReady = "1";
    var box = document.createElement("input");
    box.type = "search";
    box.className = "picker-search";
    box.setAttribute("aria-label", select.dataset.searchLabel || "Search");
    box.placeholder = select.dataset.searchLabel || "";
    box.setAttribute("aria-controls", select.id);
    var count = document.createElement("span");
    count.className = "picker-count small muted";
    count.setAttribute("aria-live", "polite");
    select.parentNode.insertBefore(box, select);
    select.parentNode.insertBefore(count, select.nextSibling);
    var options = Array.prototype.slice.call(select.options);

    box.addEventListener("input", function () {
      var wanted = words(box.value);
      var shown = [];
      options.forEach(function (opt) {
        if (!opt.value) { opt.hidden = false; return; }  // the empty choice stays
        var text = opt.text.toLowerCase();
        var ok = wanted.every(function (w) { return text.indexOf(w) !== -1; });
        opt.hidden = !ok;
        if (ok) shown.push(opt);
      });
      count.textContent = wanted.length ? shown.length + " / " + (options.length - 1) : "";
      if (shown.length === 1) {
        select.value = shown[0].value;
        select.dispatchEvent(new Event("change", { bubbles: true }));
      }
    });
  }

  function init() {
    document.querySelectorAll("select[data-searchable]").forEach(enhance);
  }

  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", init);
  else init();
})();
