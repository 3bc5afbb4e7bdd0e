/* spatial-pendulum explorer: the form (built from /api/defaults), the run
 * (POST /api/run) and what it shows (the player of viz/player.js, the conserved
 * quantities). What is typed is sent as text and read on the server like a
 * configuration file: nothing is evaluated here or there. */
(function () {
  "use strict";

  var SECTIONS = {body1: "rod 1 (the arm)", body2: "rod 2 (the pendulum)", model: "model",
                  initial: "initial state", solver: "solver"};
  /* the options each method takes: /api/defaults sends them (form.METHOD_OPTIONS) */
  var METHOD_OPTIONS = {}, SOLVER_OPTIONS = [];
  var rows = [], defaults = null, player = null;

  function $(id) { return document.getElementById(id); }

  function make(tag, attrs, parent) {
    var node = document.createElement(tag);
    Object.keys(attrs || {}).forEach(function (k) {
      if (k === "text") { node.textContent = attrs[k]; } else { node.setAttribute(k, attrs[k]); }
    });
    if (parent) { parent.appendChild(node); }
    return node;
  }

  function state(s) { document.body.setAttribute("data-state", s); }

  function message(text, kind) {
    var m = $("sp-message");
    m.textContent = text;
    m.className = "sp-message" + (kind ? " sp-" + kind : "");
  }

  function build(spec) {
    var box = $("sp-fields"), section = null, group = null;
    box.innerHTML = "";
    rows = [];
    METHOD_OPTIONS = spec.method_options || {};
    SOLVER_OPTIONS = spec.solver_options || [];
    spec.fields.forEach(function (f) {
      if (f.section !== section) {
        section = f.section;
        group = make("fieldset", {"class": "sp-group"}, box);
        make("legend", {text: SECTIONS[section] || section}, group);
      }
      var id = "sp-f-" + f.section + "-" + f.key;
      var row = make("div", {"class": "sp-field", id: id + "-row"}, group);
      make("label", {"for": id, text: f.label + (f.unit ? " [" + f.unit + "]" : "")}, row);
      var input, slider = null;
      if (f.choices.length) {
        input = make("select", {id: id, name: f.section + "." + f.key}, row);
        f.choices.forEach(function (c) { make("option", {value: c, text: c}, input); });
      } else {
        input = make("input", {id: id, name: f.section + "." + f.key, type: "text",
                               placeholder: f.hint || "", spellcheck: "false"}, row);
        if (f.slider) {
          slider = make("input", {id: "sp-s-" + f.section + "-" + f.key, type: "range",
                                  min: String(f.slider[0]), max: String(f.slider[1]),
                                  step: String(f.slider[2]), "aria-label": f.label}, row);
          slider.addEventListener("input", function () { input.value = slider.value; });
          input.addEventListener("input", function () {
            var v = Number(input.value);
            if (input.value.trim() !== "" && isFinite(v)) { slider.value = String(v); }
          });
        }
      }
      rows.push({field: f, input: input, slider: slider, row: row});
    });
    $("sp-f-solver-method").addEventListener("change", showMethodOptions);
  }

  function showMethodOptions() {
    var method = $("sp-f-solver-method").value;
    rows.forEach(function (r) {
      var k = r.field.key;
      if (r.field.section === "solver" && SOLVER_OPTIONS.indexOf(k) >= 0) {
        r.row.hidden = (METHOD_OPTIONS[method] || []).indexOf(k) < 0;
      }
    });
  }

  function setValues(values) {
    rows.forEach(function (r) {
      var v = (values[r.field.section] || {})[r.field.key];
      r.input.value = v === undefined ? "" : v;
      if (r.slider && v !== "" && isFinite(Number(v))) { r.slider.value = String(Number(v)); }
    });
    showMethodOptions();
  }

  function formData() {
    var out = {};
    rows.forEach(function (r) {
      out[r.field.section] = out[r.field.section] || {};
      out[r.field.section][r.field.key] = r.input.value;
    });
    return out;
  }

  function num(v, digits) { return v === null || v === undefined ? "—" : Number(v).toPrecision(digits || 6); }

  function showInvariants(data) {
    var inv = data.invariants, s = data.summary, table = $("sp-invariants"), rowsOut = [
      ["E(0)", num(inv.energy_initial, 10) + " J"],
      ["max |E − E₀|", num(inv.energy_drift, 3) + " J"]
    ];
    if (inv.p_theta_conserved) {
      rowsOut.push(["p_θ(0)", num(inv.p_theta_initial, 10) + " kg m²/s"]);
      rowsOut.push(["max |p_θ − p_θ(0)|", num(inv.p_theta_drift, 3) + " kg m²/s"]);
    } else {
      rowsOut.push(["p_θ range (not conserved)", num(inv.p_theta_range[0], 5) + " to " +
                    num(inv.p_theta_range[1], 5) + " kg m²/s"]);
    }
    rowsOut.push(["steps, evaluations", s.nsteps + ", " + s.nfev]);
    table.innerHTML = "";
    make("caption", {text: "conserved quantities"}, table);
    rowsOut.forEach(function (r, k) {
      var tr = make("tr", {id: "sp-inv-" + k}, table);
      make("th", {text: r[0]}, tr);
      make("td", {text: r[1]}, tr);
    });
  }

  function show(data, seconds) {
    if (!player) {
      player = new window.SPPlayer($("sp-player"), data, {autoplay: true});
      window.spPlayer = player;
    } else {
      player.pause();
      player.setData(data);
      player.play();
    }
    $("sp-caption").textContent = data.caption;
    showInvariants(data);
    message("ran " + data.summary.samples + " samples (" + data.summary.method + ") in " +
            seconds.toFixed(2) + " s", "ok");
  }

  function run() {
    var started = performance.now();
    state("running");
    message("running…", "busy");
    $("sp-run").disabled = true;
    return fetch("/api/run", {method: "POST", headers: {"Content-Type": "application/json"},
                              body: JSON.stringify(formData())})
      .then(function (r) { return r.json(); })
      .then(function (data) {
        $("sp-run").disabled = false;
        if (data.error !== undefined) { message("error: " + data.error, "error"); state("error"); return; }
        if (data.failed !== undefined) { message("failed: " + data.failed, "error"); state("error"); return; }
        show(data, (performance.now() - started) / 1000);
        state("done");
      })
      .catch(function (e) {
        $("sp-run").disabled = false;
        message("error: the explorer's server did not answer (" + e + ")", "error");
        state("error");
      });
  }

  function start() {
    state("loading");
    $("sp-form").addEventListener("submit", function (e) { e.preventDefault(); run(); });
    $("sp-reset").addEventListener("click", function () { setValues(defaults); run(); });
    fetch("/api/defaults").then(function (r) { return r.json(); }).then(function (spec) {
      defaults = spec.values;
      build(spec);
      setValues(defaults);
      run();
    });
  }

  window.spExplorer = {run: run, formData: formData};
  start();
}());
