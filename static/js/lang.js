// The language selector in the top bar submits its form on change (no inline handlers: the
// Content-Security-Policy forbids them). Without JavaScript a "Switch" button is shown.
document.querySelectorAll("select[data-autosubmit]").forEach(function (sel) {
  sel.addEventListener("change", function () { sel.form.submit(); });
});
