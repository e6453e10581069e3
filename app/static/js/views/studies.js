// Parameter studies (POST /parameter-studies, a job) and design advice (POST /design-advice, a job):
// a map of the worst real part of the chosen modes over a two-parameter grid (plotly heatmap, the stable
// region outlined by the Re = 0 contour and the target by Re = -sigma_min), the distributions of an
// uncertainty study (histograms, quantiles, first-order sensitivity indices), and the advisor panel.
//
// The view builds its own markup (one <section> in <main>); the page only holds its nav entry.

import { API, ApiError, post } from "../api.js";
import { $, busy, clearErrors, el, fmt, message, num, placeErrors, progressBar, table } from "../ui.js";
import { label, specBody } from "../state.js";
import { axis, clear, draw, layout, modeColour, modeName } from "../plots.js";

let section = null;
let mapResult = null;
let uncResult = null;

function numberInput(id, value, loc, attrs = {}) {
  return el("input", { id, type: "number", step: "any", value: String(value), dataset: { loc }, ...attrs });
}

function axisFields(prefix, i, parameter, start, stop, n) {
  return el("fieldset", { class: "field grid2", dataset: { loc: `grid.${i}` } },
    el("legend", { text: `Axis ${i + 1}` }),
    el("label", { class: "field" }, "parameter ", el("input", { id: `${prefix}-p${i}`, value: parameter, autocomplete: "off", dataset: { loc: `grid.${i}.parameter` } })),
    el("label", { class: "field" }, "from ", numberInput(`${prefix}-a${i}`, start, `grid.${i}.start`)),
    el("label", { class: "field" }, "to ", numberInput(`${prefix}-b${i}`, stop, `grid.${i}.stop`)),
    el("label", { class: "field" }, "points ", numberInput(`${prefix}-n${i}`, n, `grid.${i}.num`)));
}

function speedFields(prefix, start, stop, step) {
  return el("fieldset", { class: "field speeds", dataset: { loc: "speeds_kmh" } }, el("legend", { text: "Speeds [km/h]" }),
    el("label", { class: "field" }, "from ", numberInput(`${prefix}-v0`, start, "speeds_kmh.start")),
    el("label", { class: "field" }, "to ", numberInput(`${prefix}-v1`, stop, "speeds_kmh.stop")),
    el("label", { class: "field" }, "step ", numberInput(`${prefix}-dv`, step, "speeds_kmh.step")));
}

function progress(id) {
  return el("div", { class: "progress", id, hidden: true }, el("progress", { max: "1" }), el("span", { class: "progress-label" }));
}

function markup() {
  section = el("section", { class: "view", id: "view-parameter-studies", dataset: { view: "parameter-studies" }, hidden: true },
    el("aside", { class: "controls" },
      el("h2", { text: "Parameter studies" }),
      el("p", { class: "hint", text: "Parameter values in the field's SI unit (castor_trail_m in m). Each study runs as a "
        + "job on the server and is stored: the same request answers at once the next time." }),
      el("form", { id: "ps-form", novalidate: true },
        el("h3", { text: "Map" }),
        axisFields("ps", 0, "castor_trail_m", 0.005, 0.06, 12),
        axisFields("ps", 1, "steer_damping_Nms_per_rad", 0, 40, 9),
        speedFields("ps", 20, 120, 5),
        el("div", { class: "row" },
          el("label", { class: "field" }, "modes ", el("input", { id: "ps-modes", value: "weave, wobble", dataset: { loc: "modes" } })),
          el("label", { class: "field" }, "outline at Re = − ", numberInput("ps-sigma", 1, "sigma"), " 1/s")),
        el("div", { class: "buttons" },
          el("button", { id: "ps-run", class: "primary", type: "submit", text: "Run map" }),
          el("a", { id: "ps-csv", class: "button", hidden: true, text: "CSV" }),
          el("a", { id: "ps-json", class: "button", hidden: true, text: "JSON" }))),
      progress("ps-progress"),
      el("div", { id: "ps-msg", class: "msg", hidden: true }),
      el("form", { id: "pu-form", novalidate: true },
        el("h3", { text: "Uncertainty" }),
        el("p", { class: "hint", text: "The vehicle's declared uncertainties (normals cut at 3 sd and at each field's bounds)." }),
        el("div", { class: "row" },
          el("label", { class: "field" }, "samples ", numberInput("pu-n", 256, "uncertainty.n_samples")),
          el("label", { class: "field" }, "design ", el("select", { id: "pu-sampling", dataset: { loc: "uncertainty.sampling" } },
            el("option", { value: "sobol", text: "Sobol' (Saltelli)" }), el("option", { value: "lhs", text: "Latin hypercube" }))),
          el("label", { class: "field" }, "damping at [km/h] ", numberInput("pu-at", 65, "uncertainty.damping_speeds_kmh"))),
        el("div", { class: "buttons" }, el("button", { id: "pu-run", class: "primary", type: "submit", text: "Run uncertainty" }),
          el("a", { id: "pu-csv", class: "button", hidden: true, text: "CSV" }))),
      progress("pu-progress"),
      el("div", { id: "pu-msg", class: "msg", hidden: true }),
      el("form", { id: "da-form", novalidate: true },
        el("h3", { text: "Design advisor" }),
        el("p", { class: "hint", text: "The smallest weighted change of the map's two parameters (within their ranges above) "
          + "that keeps the modes' decay rate at least the outline value over the speeds above." }),
        el("div", { class: "row" },
          el("label", { class: "field" }, "cost per unit, axis 1 ", numberInput("da-c0", 1000, "variables.0.cost_per_unit")),
          el("label", { class: "field" }, "axis 2 ", numberInput("da-c1", 1, "variables.1.cost_per_unit"))),
        el("div", { class: "buttons" }, el("button", { id: "da-run", class: "primary", type: "submit", text: "Advise" }))),
      progress("da-progress"),
      el("div", { id: "da-msg", class: "msg", hidden: true }),
      el("div", { id: "da-result", class: "tablewrap" })),
    el("div", { class: "main" },
      el("div", { class: "row" }, el("label", { class: "field" }, "map of ", el("select", { id: "ps-show" }))),
      el("div", { id: "ps-plot", class: "plot tall" }),
      el("div", { class: "row" }, el("label", { class: "field" }, "distribution of ", el("select", { id: "pu-show" }))),
      el("div", { id: "pu-plot", class: "plot" }),
      el("div", { id: "pu-table", class: "tablewrap" })));
  $("main").append(section);
}

function modes() {
  return $("#ps-modes").value.split(/[\s,;]+/).filter(Boolean);
}

function speeds(prefix) {
  return { start: num($(`#${prefix}-v0`)), stop: num($(`#${prefix}-v1`)), step: num($(`#${prefix}-dv`)) };
}

function gridAxes() {
  return [0, 1].map((i) => ({ parameter: $(`#ps-p${i}`).value.trim(), start: num($(`#ps-a${i}`)),
                              stop: num($(`#ps-b${i}`)), num: num($(`#ps-n${i}`)) }));
}

function showErrors(form, box, err) {
  if (err instanceof ApiError && err.items.length) placeErrors(form, err.items);
  message(box, "error", err.message || String(err));
}

/** POST a study or an advice; the result, with `stored` true when no job had to run (an identical request's answer). */
async function submit(body, bar) {
  const p = progressBar(bar);
  p.start("submitted");
  try {
    const { result, job } = await post(body.target ? "/design-advice" : "/parameter-studies", body,
                                       { progress: (f, s) => p.update(f, s), withJob: true });
    return { ...result, stored: job === null };
  } finally {
    p.done();
  }
}

/** z[i][j] of one mode (or the worst of all) from the grid points (C order: axis 2 fastest). */
export function mapValues(result, which) {
  const [n0, n1] = result.grid.shape;
  const z = [];
  for (let i = 0; i < n0; i++) {
    const row = [];
    for (let j = 0; j < n1; j++) {
      const p = result.grid.points[i * n1 + j];
      const vals = p.max_real_part_per_s.filter((m) => which === "worst" || m.mode === which).map((m) => m.value);
      row.push(vals.some((v) => v === null) ? null : Math.max(...vals));
    }
    z.push(row);
  }
  return z;
}

function drawMap() {
  const node = $("#ps-plot");
  if (!mapResult) { clear(node); return; }
  const which = $("#ps-show").value || "worst";
  const [ax0, ax1] = mapResult.grid.axes;
  const z = mapValues(mapResult, which);
  const sigma = num($("#ps-sigma")) ?? 1;
  const finite = z.flat().filter((v) => v !== null);
  const zmax = Math.max(1e-9, ...finite.map(Math.abs));
  const common = { x: ax1.values, y: ax0.values, z };
  const traces = [
    { ...common, type: "heatmap", colorscale: "RdBu", zmin: -zmax, zmax, name: "largest Re",
      colorbar: { title: { text: "Re [1/s]" } },
      hovertemplate: `${ax1.parameter} %{x}<br>${ax0.parameter} %{y}<br>largest Re %{z:.3f} 1/s<extra></extra>` },
    { ...common, type: "contour", showscale: false, hoverinfo: "skip", name: "stable (Re = 0)",
      contours: { start: 0, end: 0, size: 1, coloring: "none" }, line: { color: "#111", width: 3 } },
    { ...common, type: "contour", showscale: false, hoverinfo: "skip", name: `target (Re = −${fmt(sigma)})`,
      contours: { start: -sigma, end: -sigma, size: 1, coloring: "none", showlabels: true },
      line: { color: "#111", width: 2, dash: "dash" } },
  ];
  const title = `${label()}: largest real part of ${which === "worst" ? mapResult.modes.join(" and ") : modeName(which)} over `
    + `${fmt(mapResult.speeds_kmh[0])}–${fmt(mapResult.speeds_kmh.at(-1))} km/h (solid: Re = 0, dashed: target)`;
  draw(node, traces, layout({ title: { text: title, font: { size: 13 } },
    legend: { orientation: "h", x: 0, y: -0.15 },
    xaxis: axis(`${ax1.parameter} [${ax1.unit}]`), yaxis: axis(`${ax0.parameter} [${ax0.unit}]`) }), "parameter-map");
}

function drawDistribution() {
  const node = $("#pu-plot");
  if (!uncResult) { clear(node); return; }
  const u = uncResult.uncertainty;
  const out = u.outputs.find((o) => o.key === $("#pu-show").value) || u.outputs[0];
  const h = out.histogram;
  const centres = h.counts.map((_, k) => 0.5 * (h.edges[k] + h.edges[k + 1]));
  const traces = [{ type: "bar", x: centres, y: h.counts, width: h.edges.length > 1 ? h.edges[1] - h.edges[0] : undefined,
                    marker: { color: modeColour(out.mode) }, name: out.key }];
  const shapes = out.nominal === null ? [] : [{ type: "line", x0: out.nominal, x1: out.nominal, yref: "paper", y0: 0, y1: 1,
                                                line: { color: "#111", dash: "dot" } }];
  draw(node, traces, layout({ title: { text: `${out.key}: ${out.n_defined} samples (${fmt(100 * out.fraction_defined, 3)} % `
    + "of the valid ones); dotted: nominal", font: { size: 13 } }, shapes,
    xaxis: axis(`${out.key} [${out.unit}]`), yaxis: axis("samples") }), "distribution");
  const names = u.distributions.map((d) => d.parameter);
  const rows = u.outputs.map((o) => {
    const top = o.sensitivity.filter((s) => s.first_order !== null).sort((a, b) => b.first_order - a.first_order)[0];
    return [o.key, o.unit, o.nominal, ...o.quantiles.map((q) => q.value), top ? `${top.parameter} ${fmt(top.first_order, 2)}` : "–"];
  });
  $("#pu-table").replaceChildren(
    el("p", { class: "hint", text: `${u.n_samples} samples (${u.sampling}), ${u.n_evaluations} parameter sets analysed, `
      + `${u.n_invalid} invalid; inputs: ${names.join(", ")}. Indices: ${u.sensitivity_estimator}.` }),
    table(["output", "unit", "nominal", ...u.outputs[0].quantiles.map((q) => `q${Math.round(q.q * 100)}`), "largest S1"], rows));
}

function links(prefix, id) {
  for (const fmtName of ["csv", "json"]) {
    const a = $(`#${prefix}-${fmtName}`);
    if (!a) continue;
    a.href = `${API}/parameter-studies/${id}/download?format=${fmtName}`;
    a.hidden = false;
  }
}

async function runMap() {
  const form = $("#ps-form");
  clearErrors(form);
  message($("#ps-msg"), "");
  const body = { ...specBody(), kind: "grid", modes: modes(), speeds_kmh: speeds("ps"), grid: gridAxes() };
  mapResult = await submit(body, $("#ps-progress"));
  const select = $("#ps-show");
  select.replaceChildren(el("option", { value: "worst", text: "worst of the modes" }),
    ...mapResult.modes.map((m) => el("option", { value: m, text: modeName(m) })));
  links("ps", mapResult.id);
  const invalid = mapResult.grid.points.filter((p) => p.error).length;
  message($("#ps-msg"), invalid ? "warn" : "ok", `${mapResult.grid.points.length} points${mapResult.stored ? " (stored)" : ""}`
    + (invalid ? `; ${invalid} invalid parameter combinations (blank)` : ""));
  drawMap();
}

async function runUncertainty() {
  const form = $("#pu-form");
  clearErrors(form);
  message($("#pu-msg"), "");
  const at = num($("#pu-at"));
  const body = { ...specBody(), kind: "uncertainty", modes: modes(), speeds_kmh: speeds("ps"),
                 uncertainty: { n_samples: num($("#pu-n")), sampling: $("#pu-sampling").value,
                                damping_speeds_kmh: at === null ? [] : [at] } };
  uncResult = await submit(body, $("#pu-progress"));
  $("#pu-show").replaceChildren(...uncResult.uncertainty.outputs.filter((o) => o.n_defined > 0)
    .map((o) => el("option", { value: o.key, text: o.key })));
  const preferred = uncResult.uncertainty.outputs.find((o) => o.kind === "damping_ratio" && o.n_defined > 0);
  if (preferred) $("#pu-show").value = preferred.key;
  const a = $("#pu-csv");
  a.href = `${API}/parameter-studies/${uncResult.id}/download?format=csv`;
  a.hidden = false;
  message($("#pu-msg"), "ok", `${uncResult.uncertainty.n_samples} samples${uncResult.stored ? " (stored)" : ""}`);
  drawDistribution();
}

async function runAdvice() {
  const form = $("#da-form");
  clearErrors(form);
  message($("#da-msg"), "");
  const axes = gridAxes();
  const costs = [num($("#da-c0")), num($("#da-c1"))];
  const body = { ...specBody(), speeds_kmh: speeds("ps"),
                 target: { modes: modes(), min_decay_rate_per_s: num($("#ps-sigma")) },
                 variables: axes.map((a, i) => ({ parameter: a.parameter, low: Math.min(a.start, a.stop),
                                                  high: Math.max(a.start, a.stop), cost_per_unit: costs[i] })) };
  const r = await submit(body, $("#da-progress"));
  message($("#da-msg"), r.feasible ? "ok" : "warn", r.message);
  $("#da-result").replaceChildren(
    table(["parameter", "nominal", "advised", "change"], r.values.map((v) => [v.parameter, v.nominal, v.advised, v.change])),
    table(["mode", "largest Re [1/s]", "at [km/h]", "smallest ζ", "at [km/h]", "margin (nominal)"],
      r.margins.map((m, i) => [modeName(m.mode), m.max_real_part_per_s, m.at_speed_kmh, m.min_damping_ratio,
                               m.min_damping_at_speed_kmh, `${fmt(m.margin, 3)} (${fmt(r.nominal_margins[i].margin, 3)})`])),
    el("p", { class: "hint", text: `cost ${fmt(r.cost)}; ${r.n_evaluations} sweeps; ${r.method}` }));
}

function init() {
  markup();
  $("#ps-form").addEventListener("submit", (e) => {
    e.preventDefault();
    busy($("#ps-run"), runMap, (err) => showErrors($("#ps-form"), $("#ps-msg"), err));
  });
  $("#pu-form").addEventListener("submit", (e) => {
    e.preventDefault();
    busy($("#pu-run"), runUncertainty, (err) => showErrors($("#pu-form"), $("#pu-msg"), err));
  });
  $("#da-form").addEventListener("submit", (e) => {
    e.preventDefault();
    busy($("#da-run"), runAdvice, (err) => showErrors($("#ps-form"), $("#da-msg"), err));
  });
  $("#ps-show").addEventListener("change", drawMap);
  $("#ps-sigma").addEventListener("change", drawMap);
  $("#pu-show").addEventListener("change", drawDistribution);
}

function show() {
  // nothing runs on its own: a study is a job the user asks for
}

export default { id: "parameter-studies", init, show };
