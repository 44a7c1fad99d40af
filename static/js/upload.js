/* Upload of bench and sea-trial logs: drop zones, a preview of each file before anything is
 * stored, and the final submission with an upload progress bar (XMLHttpRequest upload events).
 *
 * Markup (see templates/benchruns/run_form.html):
 *   <form data-upload-form data-preview-url="…" data-labels='{…}'>
 *     <div class="dropzone" data-dropzone> … <input type="file" data-preview-role="log"> … </div>
 *     <div data-preview-for="ID of the input"></div>
 *     <div class="progress" data-upload-progress hidden><div class="bar"></div></div>
 *     <div class="progress-label" data-upload-label></div>
 *     <button type="submit" data-confirm>…</button>
 *   </form>
 * Column pickers (<select data-column-picker name="time_col|reference_col|device_col">): filled
 * with the columns the preview of the log found (also when it refused the file for want of a
 * recognised column); a choice reads the log again with it. A checkbox "split_at_gap" asks
 * the check to evaluate the longest part between holes.
 * Without JavaScript the form still posts normally; the server checks the files either way
 * (and, after a refusal listing the columns, fills the pickers itself).
 */
(function () {
  "use strict";

  function fmtBytes(n) {
    if (n < 1024) return n + " B";
    if (n < 1024 * 1024) return (n / 1024).toFixed(1) + " kB";
    return (n / 1024 / 1024).toFixed(1) + " MB";
  }

  function csrf(form) {
    var el = form.querySelector("input[name=csrfmiddlewaretoken]");
    return el ? el.value : "";
  }

  function el(tag, attrs, text) {
    var node = document.createElement(tag);
    Object.keys(attrs || {}).forEach(function (k) { node.setAttribute(k, attrs[k]); });
    if (text != null) node.textContent = text;
    return node;
  }

  // POST a FormData with progress reporting; resolves with {status, json}.
  function send(url, data, form, onProgress) {
    return new Promise(function (resolve, reject) {
      var xhr = new XMLHttpRequest();
      xhr.open("POST", url);
      xhr.setRequestHeader("X-Requested-With", "XMLHttpRequest");
      xhr.setRequestHeader("X-CSRFToken", csrf(form));
      xhr.setRequestHeader("Accept", "application/json");
      xhr.upload.onprogress = function (ev) { if (onProgress) onProgress(ev.loaded, ev.lengthComputable ? ev.total : 0); };
      xhr.upload.onload = function () { if (onProgress) onProgress(-1, -1); };
      xhr.onload = function () {
        var json = null;
        try { json = JSON.parse(xhr.responseText); } catch (e) { json = null; }
        resolve({ status: xhr.status, json: json, text: xhr.responseText });
      };
      xhr.onerror = function () { reject(new Error("network")); };
      xhr.send(data);
    });
  }

  function Uploader(form) {
    this.form = form;
    this.previewUrl = form.dataset.previewUrl;
    // The bench-run form also asks the server what Confirm would answer for the whole pair
    // against the chosen program/profile (run_check): rate, length, a two-clock pair.
    this.checkUrl = form.dataset.checkUrl;
    this.L = {};
    try { this.L = JSON.parse(form.dataset.labels || "{}"); } catch (e) { this.L = {}; }
    this.bar = form.querySelector("[data-upload-progress]");
    this.label = form.querySelector("[data-upload-label]");
    this.confirm = form.querySelector("[data-confirm]");
    this.bad = {};   // input id -> true while its file was refused
    this.busy = 0;
    this.bind();
  }

  Uploader.prototype.t = function (key, fallback) { return this.L[key] || fallback; };

  Uploader.prototype.progress = function (loaded, total, what) {
    if (!this.bar) return;
    this.bar.hidden = false;
    var inner = this.bar.querySelector(".bar");
    if (loaded < 0) {
      this.bar.classList.add("indeterminate");
      inner.style.width = "";
      this.label.textContent = this.t("checking", "Checking on the server…");
      return;
    }
    this.bar.classList.remove("indeterminate");
    var pct = total ? Math.round((100 * loaded) / total) : 0;
    inner.style.width = pct + "%";
    this.bar.setAttribute("aria-valuenow", String(pct));
    this.label.textContent = what + " " + pct + " % (" + fmtBytes(loaded) + (total ? " / " + fmtBytes(total) : "") + ")";
  };

  Uploader.prototype.idle = function (message) {
    if (this.bar) { this.bar.hidden = true; this.bar.classList.remove("indeterminate"); }
    if (this.label) this.label.textContent = message || "";
  };

  Uploader.prototype.updateConfirm = function () {
    var refused = Object.keys(this.bad).some(function (k) { return this.bad[k]; }, this);
    if (this.confirm) this.confirm.disabled = refused || this.busy > 0;
    // Steps: 1 what was tested, 2 logs and preview, 3 confirm.
    var steps = this.form.ownerDocument.querySelectorAll("[data-steps] li");
    if (steps.length === 3) {
      var previewed = Object.keys(this.bad).length > 0 && !refused && this.busy === 0;
      var started = Object.keys(this.bad).length > 0 || this.busy > 0;
      steps[0].className = started ? "done" : "current";
      steps[1].className = previewed ? "done" : (started ? "current" : "");
      steps[2].className = previewed ? "current" : "";
    }
  };

  Uploader.prototype.bind = function () {
    var self = this;
    this.form.querySelectorAll("[data-dropzone]").forEach(function (zone) {
      var input = zone.querySelector("input[type=file]");
      var list = zone.querySelector("[data-dropzone-files]");
      zone.addEventListener("click", function (ev) { if (ev.target === zone || ev.target.closest("[data-dz-click]")) input.click(); });
      ["dragenter", "dragover"].forEach(function (name) {
        zone.addEventListener(name, function (ev) { ev.preventDefault(); zone.classList.add("over"); });
      });
      ["dragleave", "drop"].forEach(function (name) {
        zone.addEventListener(name, function (ev) { ev.preventDefault(); zone.classList.remove("over"); });
      });
      zone.addEventListener("drop", function (ev) {
        if (!ev.dataTransfer || !ev.dataTransfer.files.length) return;
        var dt = new DataTransfer();
        var files = ev.dataTransfer.files;
        var n = input.multiple ? files.length : 1;
        for (var i = 0; i < n; i++) dt.items.add(files[i]);
        input.files = dt.files;
        input.dispatchEvent(new Event("change", { bubbles: true }));
      });
      input.addEventListener("change", function () {
        if (list) {
          list.textContent = Array.prototype.map.call(input.files, function (f) {
            return f.name + " (" + fmtBytes(f.size) + ")";
          }).join(", ");
        }
        if (self.previewUrl && input.dataset.previewRole) self.preview(input);
      });
    });
    this.form.addEventListener("submit", function (ev) { self.submit(ev); });
    // A column chosen: read the log again with it (the preview shows the roles it gives).
    this.form.querySelectorAll("select[data-column-picker]").forEach(function (sel) {
      sel.addEventListener("change", function () {
        var log = self.form.querySelector("input[type=file][name=log]");
        if (log && log.files.length && self.previewUrl) self.preview(log);
        else self.pairCheck();
      });
    });
    var split = this.form.querySelector("input[type=checkbox][name=split_at_gap]");
    if (split) split.addEventListener("change", function () { self.pairCheck(); });
    // Another program, profile or device changes what the logs are checked against.
    ["device", "bench", "program", "profile", "heading"].forEach(function (name) {
      var sel = self.form.querySelector("select[name=" + name + "]");
      if (sel) sel.addEventListener("change", function () { self.pairCheck(); });
    });
    // A program belongs to one bench: choosing it chooses the bench.
    var map = document.getElementById("program-benches");
    var program = this.form.querySelector("select[name=program]");
    var bench = this.form.querySelector("select[name=bench]");
    if (map && program && bench) {
      var benches = JSON.parse(map.textContent);
      program.addEventListener("change", function () {
        if (benches[program.value]) bench.value = String(benches[program.value]);
      });
    }
  };

  // Ask the server to read each chosen file; nothing is stored by this request.
  Uploader.prototype.preview = function (input) {
    var self = this;
    var box = this.form.querySelector('[data-preview-for="' + input.id + '"]');
    if (!box) return;
    box.innerHTML = "";
    self.bad[input.id] = false;
    // A newer preview of this input (another column chosen) makes this one's answers stale.
    self.seq = self.seq || {};
    var mine = self.seq[input.id] = (self.seq[input.id] || 0) + 1;
    var files = Array.prototype.slice.call(input.files);
    if (!files.length) { self.updateConfirm(); return; }
    // A check of the files as they were is stale now: hide it and check again afterwards.
    var pair = this.form.querySelector("[data-pair-check]");
    if (pair) pair.innerHTML = "";
    if (self.checking) self.recheck = true;
    self.busy += 1;
    self.updateConfirm();
    var chain = Promise.resolve();
    files.forEach(function (file) {
      if (/\.zip$/i.test(file.name)) {
        // An archive is unpacked and each member read when the form is confirmed.
        box.appendChild(el("div", { class: "alert small" }, file.name + ": " + self.t("zip", "a zip archive; its files are read when you confirm.")));
        return;
      }
      chain = chain.then(function () {
        var data = new FormData();
        data.append("file", file);
        data.append("role", input.dataset.previewRole);
        if (input.name === "log") {
          self.form.querySelectorAll("select[data-column-picker]").forEach(function (sel) {
            if (sel.value) data.append(sel.name, sel.value);
          });
        }
        return send(self.previewUrl, data, self.form, function (loaded, total) {
          self.progress(loaded, total, self.t("uploading_preview", "Reading") + " " + file.name + ":");
        }).then(function (res) {
          if (self.seq[input.id] !== mine) return;  // stale: a newer preview is on its way
          self.renderPreview(box, file, res);
          if (input.name === "log") self.offerColumns(res.json || {});
          if (!(res.status === 200 && res.json && res.json.ok)) self.bad[input.id] = true;
        });
      });
    });
    chain.catch(function () {
      box.appendChild(el("div", { class: "alert bad" }, self.t("network", "The server could not be reached.")));
      self.bad[input.id] = true;
    }).then(function () {
      self.busy -= 1;
      self.idle();
      self.updateConfirm();
      self.pairCheck();
    });
  };

  // The pickers list the columns of the log (from its preview, or from a refusal naming them).
  Uploader.prototype.offerColumns = function (json) {
    var names = json.columns || [];
    if (json.preview && json.preview.columns) {
      names = json.preview.columns.map(function (c) { return c.name; });
    }
    if (!names.length) return;
    this.form.querySelectorAll("select[data-column-picker]").forEach(function (sel) {
      var chosen = sel.value;
      var auto = sel.options.length ? sel.options[0].textContent : "";
      sel.innerHTML = "";
      sel.appendChild(el("option", { value: "" }, auto));
      names.forEach(function (n) {
        var opt = el("option", { value: n }, n);
        if (n === chosen) opt.selected = true;
        sel.appendChild(opt);
      });
    });
  };

  // What Confirm would answer for the chosen logs and program/profile; nothing is stored.
  Uploader.prototype.pairCheck = function () {
    var self = this;
    var box = this.form.querySelector("[data-pair-check]");
    if (!this.checkUrl || !box) return;
    var log = this.form.querySelector("input[type=file][name=log]");
    var fileBad = Object.keys(this.bad).some(function (k) { return k !== "__pair" && this.bad[k]; }, this);
    if (this.checking) { this.recheck = true; return; }  // ask again when the answer is in
    box.innerHTML = "";
    delete this.bad.__pair;
    if (!log || !log.files.length || fileBad || this.busy > 0) { this.updateConfirm(); return; }
    this.checking = true;
    this.busy += 1;
    this.updateConfirm();
    if (this.label) this.label.textContent = this.t("checking_pair", "Checking the logs against the program…");
    var data = new FormData(this.form);
    send(this.checkUrl, data, this.form, null).then(function (res) {
      if (!self.recheck) self.renderCheck(box, res);  // a stale answer is not shown
    }, function () {
      box.appendChild(el("div", { class: "alert bad" }, self.t("network", "The server could not be reached.")));
    }).then(function () {
      self.busy -= 1;
      self.checking = false;
      self.idle();
      self.updateConfirm();
      // A file or choice changed while the check ran: its answer is stale, check again.
      if (self.recheck) { self.recheck = false; self.pairCheck(); }
    });
  };

  Uploader.prototype.renderCheck = function (box, res) {
    var json = res.json || {};
    if (res.status !== 200) return;  // the form is incomplete: Confirm will say what is missing
    var wrap = el("div", { class: "card", "data-check-result": json.ok ? "ok" : "refused" });
    wrap.appendChild(el("h3", {}, this.t("check_title", "Checked against the program and profile")));
    if (!json.ok) {
      this.bad.__pair = true;
      var alert = el("div", { class: "alert bad", role: "alert" });
      alert.appendChild(el("strong", {}, this.t("check_refused", "Confirm would refuse this upload:")));
      (json.refusals || []).forEach(function (r) {
        var div = el("div", { "data-refusal": r.code });
        if (r.refusal) div.setAttribute("data-reader-refusal", r.refusal);
        if (r.columns && r.columns.length) this.offerColumns({ columns: r.columns });
        div.appendChild(el("p", {}, r.text));
        if (r.sea_trial_url) {
          if (r.sea_trial_text) div.appendChild(el("p", {}, r.sea_trial_text));
          div.appendChild(el("a", { class: "button primary", href: r.sea_trial_url, "data-action": "sea-trial" },
                             this.t("sea_trial_link", "Upload the pair as a sea trial")));
        }
        alert.appendChild(div);
      }, this);
      wrap.appendChild(alert);
    } else {
      var ok = this.t("check_ok", "The logs fit the chosen program and profile: %(fs)s Hz, %(t)s s.")
        .replace("%(fs)s", Number(json.fs_hz).toPrecision(3))
        .replace("%(t)s", Number(json.duration_s).toFixed(0));
      wrap.appendChild(el("div", { class: "alert ok small" }, ok));
    }
    (json.findings || []).forEach(function (f) {
      wrap.appendChild(el("div", { class: "alert warn", "data-finding": f.code }, f.text));
    });
    box.appendChild(wrap);
  };

  function table(headers, rows, cls) {
    var tw = el("div", { class: "table-wrap" });
    var t = el("table", { class: "data " + (cls || "") });
    var thead = el("thead");
    var htr = el("tr");
    headers.forEach(function (h) { htr.appendChild(el("th", {}, h)); });
    thead.appendChild(htr);
    t.appendChild(thead);
    var tbody = el("tbody");
    rows.forEach(function (r) {
      var tr = el("tr");
      r.forEach(function (c) { tr.appendChild(el("td", {}, c == null ? "" : String(c))); });
      tbody.appendChild(tr);
    });
    t.appendChild(tbody);
    tw.appendChild(t);
    return tw;
  }

  function num(v, digits) { return v == null ? "" : Number(v).toPrecision(digits || 4); }

  // The reader's description of a file (analysis.readers.preview via log_preview).
  Uploader.prototype.renderPreview = function (box, file, res) {
    var L = this.L;
    var wrap = el("div", { class: "card preview-card", "data-preview-file": file.name });
    if (!(res.status === 200 && res.json && res.json.ok)) {
      var msg = (res.json && res.json.error) || "HTTP " + res.status;
      var alert = el("div", { class: "alert bad", role: "alert", "data-preview-error": "" });
      alert.appendChild(el("strong", {}, L.refused || "The file was refused:"));
      alert.appendChild(el("pre", {}, msg));
      wrap.appendChild(alert);
      box.appendChild(wrap);
      return;
    }
    var p = res.json.preview || {};
    wrap.appendChild(el("h3", {}, (p.name || file.name) + " · " + fmtBytes(p.size || file.size)));
    var kv = el("table", { class: "kv" });
    // The server words the format, units and channel names in the page's language.
    var fmt = p.format_label;
    if (fmt == null) {
      fmt = p.format ? p.format.toUpperCase() : "";
      if (p.delimiter) fmt += ", " + p.delimiter;
      if (p.decimal) fmt += ", " + (L.decimal || "decimal") + " “" + p.decimal + "”";
    }
    var rejected = p.n_rejected || 0;
    [
      [L.format || "format", fmt],
      [L.lines || "lines", p.n_lines],
      [L.rate || "sample rate, Hz", p.fs_hz != null ? num(p.fs_hz) : null],
      [L.rejected || "rejected lines", rejected],
      ["SHA-256", p.sha256],
    ].forEach(function (row) {
      if (row[1] == null || row[1] === "") return;
      var tr = el("tr");
      tr.appendChild(el("th", {}, row[0]));
      var td = el("td", {}, String(row[1]));
      if (row[0] === "SHA-256") td.className = "hash";
      tr.appendChild(td);
      kv.appendChild(tr);
    });
    wrap.appendChild(kv);

    var cols = p.columns || [];
    if (cols.length) {
      wrap.appendChild(el("h3", {}, L.columns_found || "Detected columns and units"));
      wrap.appendChild(table(
        [L.name || "column", L.role || "role", L.unit || "unit"],
        cols.map(function (c) { return [c.name, c.role_label || c.role || "", c.unit_label || c.unit || ""]; })));
    }
    var chans = p.channels || {};
    var names = Object.keys(chans);
    if (names.length) {
      wrap.appendChild(el("h3", {}, L.channels || "Channels"));
      wrap.appendChild(table(
        [L.channel || "channel", L.unit || "unit", "n", L.rate || "Hz", L.duration || "s"],
        names.map(function (k) {
          var c = chans[k];
          return [c.label || k, c.unit_label || c.unit, c.n, num(c.fs_hz), c.duration_s != null ? Number(c.duration_s).toFixed(1) : ""];
        })));
    }
    var rows = p.rows || [];
    if (rows.length) {
      wrap.appendChild(el("h3", {}, L.first_rows || "First rows"));
      if (Array.isArray(rows[0])) {
        wrap.appendChild(table(cols.map(function (c) { return c.name; }), rows, "preview"));
      } else {
        wrap.appendChild(el("pre", { class: "small mono" }, rows.join("\n")));
      }
    }
    if (rejected && p.rejected_first && p.rejected_first.length) {
      var det = el("details");
      det.appendChild(el("summary", {}, (L.rejected || "rejected lines") + ": " + rejected));
      det.appendChild(table([L.line || "line", L.reason || "reason", L.text || "text"],
        p.rejected_first.map(function (r) { return [r.line, r.reason, r.text]; }), "preview"));
      wrap.appendChild(det);
    }
    (p.notes || []).forEach(function (n) { wrap.appendChild(el("div", { class: "alert warn small" }, n)); });
    box.appendChild(wrap);
  };

  Uploader.prototype.submit = function (ev) {
    var self = this;
    if (!window.FormData || !window.XMLHttpRequest) return;  // plain post
    ev.preventDefault();
    this.form.querySelectorAll(".errorlist.js").forEach(function (n) { n.remove(); });
    var top = this.form.querySelector("[data-form-error]");
    if (top) { top.hidden = true; top.textContent = ""; }
    this.busy += 1;
    this.updateConfirm();
    send(this.form.action || window.location.href, new FormData(this.form), this.form, function (loaded, total) {
      self.progress(loaded, total, self.t("uploading", "Uploading"));
    }).then(function (res) {
      if (res.json && res.json.redirect) {
        self.progress(1, 1, self.t("queued", "Queued, opening the run…"));
        window.location.assign(res.json.redirect);
        return;
      }
      self.busy -= 1;
      self.idle();
      self.updateConfirm();
      self.showErrors(res);
    }, function () {
      self.busy -= 1;
      self.idle(self.t("network", "The server could not be reached."));
      self.updateConfirm();
    });
  };

  Uploader.prototype.showErrors = function (res) {
    var form = this.form;
    var json = res.json || {};
    var errors = json.errors || {};
    var top = form.querySelector("[data-form-error]");
    var general = [];
    Object.keys(errors).forEach(function (name) {
      var msgs = errors[name];
      var field = form.querySelector("#field-" + CSS.escape(name));
      if (field && name !== "__all__") {
        var ul = el("ul", { class: "errorlist js" });
        msgs.forEach(function (m) { ul.appendChild(el("li", {}, m)); });
        field.appendChild(ul);
        field.classList.add("has-error");
      } else {
        general = general.concat(msgs);
      }
    });
    if (json.error) general.push(json.error);
    if (!json.errors && !json.error) general.push((this.L.failed || "The upload failed") + " (HTTP " + res.status + ")");
    if (top && general.length) {
      top.hidden = false;
      top.innerHTML = "";
      general.forEach(function (m) { top.appendChild(el("pre", {}, m)); });
      // The same record already stored (a sea trial uploaded again): link it.
      if (json.existing && json.existing.url) {
        var p = el("p");
        p.appendChild(el("a", { class: "button", href: json.existing.url, "data-existing-trial": "" },
                         json.existing.label || json.existing.name));
        top.appendChild(p);
      }
      top.scrollIntoView({ block: "center" });
    }
  };

  function init() {
    document.querySelectorAll("form[data-upload-form]").forEach(function (form) { new Uploader(form); });
  }
  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", init);
  else init();
})();
