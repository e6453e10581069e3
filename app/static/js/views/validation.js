// Validation loop: shipped studies (GET /studies, POST /studies/{name}/load), comparison (POST /comparisons),
// diagnosis as a job (POST /diagnoses), accept (POST /diagnoses/{id}/accept), error history
// (GET /vehicles/{id}/history) and the effects registry (GET /effects).
//
// The study report (GET /vehicles/{id}/report) opens from the "Report" button.
// Shapes: app/schemas/validation.py (ComparisonOut.result is the core's Comparison.to_dict(), the job result
// of a diagnosis is DiagnosisOut, accept answers AcceptOut, history HistoryOut); optional fields via `pick`.

import { API, ApiError, call, get, hasToken, post } from "../api.js";
import { $, busy, clearErrors, download, el, fmt, message, placeErrors, pm, progressBar, table, toCsv } from "../ui.js";
import { refreshCatalog, select, state, storedId } from "../state.js";
import { axis, clear, draw, layout, modeColour, modeName } from "../plots.js";
import { changed as logsChanged, listLogs } from "./logdata.js";

const box = $("#val-msg");
let studies = [];
let lastComparison = null;
let lastDiagnosis = null;
let vehicleLogs = [];
let shownFor = null;     // the vehicle id the results on screen belong to

const listOf = (r, ...keys) => (Array.isArray(r) ? r : keys.map((k) => r && r[k]).find(Array.isArray) || []);
/** The first defined field of `obj` among `keys` (the validation schemas are read defensively). */
const pick = (obj, ...keys) => { for (const k of keys) if (obj && obj[k] !== undefined && obj[k] !== null) return obj[k]; return undefined; };

async function loadStudies() {
  studies = listOf(await get("/studies"), "items", "studies").map((s) => (typeof s === "string" ? { name: s } : s));
  const sel = $("#study-select");
  const keep = sel.value;
  sel.replaceChildren(el("option", { value: "", text: "–" }), ...studies.map((s) => el("option", { value: s.name, text: s.name })));
  if (studies.some((s) => s.name === keep)) sel.value = keep;
  describeStudy();
}

function describeStudy() {
  const s = studies.find((x) => x.name === $("#study-select").value);
  $("#study-desc").textContent = s ? [s.description, s.preset && `vehicle under test: ${s.preset}`,
    pick(s, "n_logs") !== undefined && `${s.n_logs} logs`, pick(s, "speeds_kmh") && `at ${s.speeds_kmh.map((v) => fmt(v, 4)).join(", ")} km/h`]
    .filter(Boolean).join(" · ") : "";
}

async function loadEffects() {
  const effects = listOf(await get("/effects"), "items", "effects");
  const rows = effects.map((e) => [e.name, (e.applies_to || []).join(", "),
    (e.parameters || []).map((p) => `${p.name} [${p.unit}]`).join(", "), e.linear === false ? "nonlinear" : "linear"]);
  $("#effects-list").replaceChildren(table(["effect", "models", "parameters", ""], rows));
  const node = $("#diag-effects");
  const ticked = new Map(Array.from(node.querySelectorAll("input")).map((i) => [i.value, i.checked]));
  const usable = effects.filter((e) => !state.model || !e.applies_to || e.applies_to.includes(state.model));
  node.replaceChildren(...usable.map((e) => el("label", { title: e.description },
    el("input", { type: "checkbox", value: e.name, checked: ticked.get(e.name) ?? true }), ` ${e.name}${e.linear === false ? " (nonlinear)" : ""}`)));
  if (!usable.length) node.append(el("span", { class: "hint", text: "no effect applies to this model" }));
}

async function refreshVehicleLogs() {
  const id = storedId();
  const node = $("#val-logs");
  if (!id) {
    vehicleLogs = [];
    node.replaceChildren(el("span", { class: "hint", text: "Validation works on a stored vehicle: load a study, or save the vehicle in the Vehicle view." }));
    return;
  }
  vehicleLogs = await listLogs({ vehicle_id: id });
  node.replaceChildren(...(vehicleLogs.length ? vehicleLogs.map((l) => el("label", {},
    el("input", { type: "checkbox", value: String(l.id), checked: true }), ` #${l.id} ${l.name} (${fmt(l.speed_kmh, 4)} km/h)`))
    : [el("span", { class: "hint", text: "This vehicle has no logs: load a study or upload logs (Logs view, “attach”)." })]));
}

/** {vehicle_id} and, only when some logs are unticked, log_ids (LogSelection). */
function loopBody() {
  const id = storedId();
  if (!id) throw new Error("Choose a stored vehicle (or load a study, which creates one).");
  const ticked = Array.from($("#val-logs").querySelectorAll("input:checked")).map((i) => Number(i.value));
  const body = { vehicle_id: id };
  if (ticked.length !== vehicleLogs.length) body.log_ids = ticked;
  return body;
}

/** DiagnosisRequest: effects only when some are unticked, recalibrate only when typed. */
function diagnosisBody() {
  const body = loopBody();
  const boxes = Array.from($("#diag-effects").querySelectorAll("input"));
  const ticked = boxes.filter((i) => i.checked).map((i) => i.value);
  if (ticked.length !== boxes.length) body.effects = ticked;
  const recal = $("#diag-recal").value.trim();
  if (recal) body.recalibrate = recal.split(/[\s,;]+/).filter(Boolean);
  return body;
}

function fail(err) {
  clearErrors($("#view-validation"));
  if (err instanceof ApiError && err.status === 422) {
    const left = placeErrors($("#view-validation aside"), err.items);
    message(box, "error", left.length ? ApiError.text(422, left) : "See the marked fields.");
  } else {
    message(box, "error", err.message);
  }
}

/** Load a shipped study: it creates a NEW stored vehicle (the study's vehicle under test) holding the study's
 *  logs, and selects it. A name already taken (a second load) gets " (2)", " (3)", ... */
async function loadStudy() {
  const name = $("#study-select").value;
  if (!name) { message(box, "warn", "Choose a study first."); return; }
  const path = `/studies/${encodeURIComponent(name)}/load`;
  let r = null;
  for (let n = 1; n <= 50 && !r; n++) {
    try {
      r = await post(path, n === 1 ? {} : { vehicle_name: `study ${name} (${n})` });
    } catch (err) {
      if (!(err instanceof ApiError) || err.status !== 409) throw err;
    }
  }
  if (!r) throw new Error(`Every name “study ${name} (2..50)” is taken: rename or delete some vehicles.`);
  await refreshCatalog();
  await select(`vehicle:${r.vehicle_id}`);
  logsChanged();
  await refreshVehicleLogs();
  const v = state.vehicles.find((x) => x.id === r.vehicle_id);
  const vname = r.vehicle_name || (v && v.name);
  message(box, "ok", `Loaded study “${r.study || name}” as the new vehicle #${r.vehicle_id}${vname ? ` “${vname}”` : ""} with `
    + `${(r.log_ids || []).length} log(s); it is now selected. Compare or diagnose it now.`);
  await refreshHistory();
}

const SHORT_CH = { steer_angle: "δ", tilt_lever_angle: "φl", roll_angle: "φ" };
const CH_NAME = { steer_angle: "steer angle δ", tilt_lever_angle: "tilting lever φl", roll_angle: "roll φ" };
/** Lines shown per group of "Where it fails" before "n more". */
const FAILURE_LINES = 3;

/** "Where it fails" (the core's list, worst first: its thresholds and order are the core's), grouped by log and
 *  channel; a pole that is off forms the group "poles" of its log. Groups keep the order of their worst line. */
export function failureGroups(c) {
  const names = (c.logs || []).map((l) => l.name).sort((a, b) => b.length - a.length);
  const channels = [...new Set((c.logs || []).flatMap((l) => (l.channels || []).map((ch) => ch.channel)))]
    .sort((a, b) => b.length - a.length);
  const groups = new Map();
  for (const [rank, text] of (c.failures || []).entries()) {
    const log = names.find((n) => text.startsWith(n)) || "";
    let rest = log ? text.slice(log.length).replace(/^\s*(\([^)]*\))?\s*:?\s*/, "") : text;
    const channel = channels.find((ch) => rest.startsWith(ch) || text.includes(` ${ch}:`) || text.includes(` ${ch} `))
      || (/\bpole\b/.test(text) ? "poles" : "other");
    if (channel !== "poles" && rest.startsWith(channel)) rest = rest.slice(channel.length).replace(/^\s*:?\s*/, "");
    const key = `${log}|${channel}`;
    if (!groups.has(key)) {
      const l = (c.logs || []).find((x) => x.name === log);
      groups.set(key, { log: log || "all logs", speed: l ? l.speed_kmh : null, channel, rank, items: [] });
    }
    groups.get(key).items.push({ text: rest || text });
  }
  return [...groups.values()].sort((a, b) => a.rank - b.rank);
}

function renderFailures(c) {
  const groups = failureGroups(c);
  if (!groups.length) {
    return el("p", { class: "hint", text: "Nowhere: every channel is within 1.5× its noise floor and no pole differs significantly." });
  }
  return el("div", { id: "val-failures", class: "failures" }, groups.map((g) => {
    const where = g.channel === "poles" ? "poles (Eq. 9 fit vs model)" : g.channel === "other" ? "" : CH_NAME[g.channel] || g.channel;
    const head = `${g.log}${g.speed !== null ? ` (${fmt(g.speed, 3)} km/h)` : ""}${where ? ` · ${where}` : ""}`;
    const shown = g.items.slice(0, FAILURE_LINES).map((i) => el("li", { text: i.text }));
    const rest = g.items.slice(FAILURE_LINES);
    return el("div", { class: "failure-group", dataset: { log: g.log, channel: g.channel } },
      el("b", { text: head }), el("small", { text: ` · ${g.items.length} finding${g.items.length > 1 ? "s" : ""}` }),
      el("ul", {}, shown),
      rest.length ? el("details", {}, el("summary", { text: `${rest.length} more` }), el("ul", {}, rest.map((i) => el("li", { text: i.text })))) : null);
  }));
}

/** c: the core's comparison (ComparisonOut.result); meta: the ComparisonOut (id, version, total_error). */
function renderComparison(c, meta = {}) {
  lastComparison = c;
  shownFor = storedId();
  $("#val-placeholder").hidden = true;
  const total = pick(meta, "total_error") ?? pick(c, "total_error");
  const floor = pick(c, "noise_floor");
  $("#val-summary").replaceChildren(
    el("div", {}, meta.version ? `Version ${meta.version}${meta.id ? ` (comparison #${meta.id})` : ""}: ` : "",
      "total error (mean NRMSE) ", el("b", { id: "val-total", text: fmt(total, 4) }), " · noise floor ", el("b", { text: fmt(floor, 4) }),
      total && floor ? ` · ${fmt(total / floor, 3)}× the floor` : "",
      Object.keys(c.calibrated || {}).length ? ` · calibrated: ${Object.entries(c.calibrated).map(([k, v]) => `${k} = ${pm(v.value, v.se)}`).join(", ")}` : ""),
    el("h3", { text: "Where it fails (by log and channel, worst first)" }),
    renderFailures(c));
  const logRows = (c.logs || []).map((l) => ({
    attrs: { class: (l.channels || []).some((ch) => ch.nrmse > 1.5 * ch.noise_floor_nrmse) ? "bad" : "" },
    cells: [l.name, l.speed_kmh, l.nrmse,
            (l.channels || []).map((ch) => `${ch.channel}: ${fmt(ch.nrmse, 3)} (floor ${fmt(ch.noise_floor_nrmse, 2)})`).join("; "),
            l.pulse ? `${fmt(pick(l.pulse, "peak_Nm"), 3)} N m, ${fmt(pick(l.pulse, "duration_s"), 3)} s at ${fmt(pick(l.pulse, "start_s"), 3)} s` : "–",
            Object.entries(l.ljung_box_pvalue || {}).map(([k, p]) => `${k} ${fmt(p, 2)}`).join(", ")],
  }));
  $("#val-log-table").replaceChildren(table(["log", "km/h", "NRMSE", "per channel", "fitted pulse", "Ljung–Box p"], logRows));
  const modeRows = [];
  for (const l of c.logs || []) {
    for (const m of l.modes || []) {
      modeRows.push({ attrs: { class: m.significant ? "bad" : "" }, cells: [
        l.name, el("span", { title: m.label }, el("span", { class: "swatch", style: `background:${modeColour(m.label)}` }), modeName(m.label)),
        pm(m.measured_frequency_hz, m.measured_frequency_hz_se), m.model_frequency_hz, m.frequency_difference_hz,
        pm(m.measured_real_part_per_s, m.measured_real_part_per_s_se), m.model_real_part_per_s, m.real_part_difference_per_s,
        `${fmt(m.z_frequency, 2)} / ${fmt(m.z_real_part, 2)}`, m.significant ? "yes" : "no"] });
    }
  }
  $("#val-mode-table").replaceChildren(modeRows.length
    ? table(["log", "mode", "measured f [Hz]", "model f", "Δf", "measured Re [1/s]", "model Re", "ΔRe", "z (f / Re)", "significant"], modeRows)
    : el("p", { class: "hint", text: "No pole comparison (no resolved Eq. 9 modes)." }));
  renderWindows(c);
  $("#val-csv").disabled = false;
}

/** Heat map of the free-decay error per 0.5 s window: one row per log and channel, windows counted from
 *  each log's free-decay start. */
function renderWindows(c) {
  const rows = [];
  let n = 0;
  let width = 0.5;
  for (const l of c.logs || []) {
    const byCh = {};
    for (const w of l.windows || []) (byCh[w.channel] ||= []).push(w);
    for (const [ch, ws] of Object.entries(byCh)) {
      ws.sort((a, b) => a.start_s - b.start_s);
      width = ws[0].stop_s - ws[0].start_s || width;
      rows.push({ label: `${l.name.replace(/\.csv$/, "")} · ${SHORT_CH[ch] || ch}`, ws });
      n = Math.max(n, ws.length);
    }
  }
  const node = $("#val-windows");
  if (!rows.length) { clear(node); return; }
  const xs = Array.from({ length: n }, (_, k) => (k + 0.5) * width);
  const z = rows.map((r) => xs.map((_, k) => (r.ws[k] ? r.ws[k].rms_residual_sigmas : null)));
  const text = rows.map((r) => xs.map((_, k) => (r.ws[k] ? `${fmt(r.ws[k].start_s, 3)}–${fmt(r.ws[k].stop_s, 3)} s` : "")));
  draw(node, [{ type: "heatmap", x: xs, y: rows.map((r) => r.label), z, text, zmin: 0, zmax: 4,
                colorscale: [[0, "#f7fbff"], [0.25, "#f7fbff"], [0.5, "#fdd49e"], [0.75, "#fc8d59"], [1, "#b30000"]],
                colorbar: { title: { text: "σ" }, thickness: 10, tickvals: [0, 1, 2, 3, 4], ticktext: ["0", "1", "2", "3", "≥4"] },
                hovertemplate: "%{y}<br>%{text}<br>%{z:.2f} noise σ<extra></extra>" }],
       layout({ title: { text: "Where it fails: RMS residual per window [noise σ] (> 2 fails)", font: { size: 12 } },
                xaxis: axis("Time after the free-decay start [s]"), yaxis: axis("", { automargin: true, tickfont: { size: 10 } }),
                margin: { l: 10, r: 10, t: 30, b: 44 } }), "where-it-fails");
}

async function compare() {
  const bar = progressBar($("#val-progress"));
  bar.start("comparing");
  try {
    const c = await post("/comparisons", loopBody(), { progress: (f, s) => bar.update(f, s) });
    renderComparison(c.result || c, c);
    message(box, "ok", "Comparison done.");
    await refreshHistory();
  } finally {
    bar.done();
  }
}

/** Why a candidate is rejected (accepting it needs a confirmation), or "": the diagnosis API decides
 *  (CandidateOut.rejected, rejection_reason). */
export function rejection(c) {
  if (!c.rejected) return "";
  return c.rejection_reason || "rejected by the diagnosis";
}

/** "name = 11.000 ± 0.021" per fitted value; the candidate's own name is not repeated in front of its values. */
function valuesText(c) {
  return Object.entries(c.values || {}).map(([k, v]) => {
    const short = k === c.name ? "" : `${k.startsWith(`${c.name}.`) ? k.slice(c.name.length + 1) : k} = `;
    return `${short}${pm(v, (c.standard_errors || {})[k])}`;
  }).join(", ");
}

/** The verdict in one sentence built from the ranking (the candidate named once, its values rounded to their
 *  standard errors); the API's own wording when the verdict names no candidate. */
export function verdictText(d) {
  const best = (d.candidates || []).find((c) => !rejection(c));
  const errors = (c) => `error ${fmt(d.baseline_error, 3)} → ${fmt(c.error_after, 3)} (noise floor ${fmt(d.noise_floor, 3)}), `
    + `Δ criterion ${fmt(pick(c, "criterion_difference", "delta_bic"), 5)}`;
  if (d.verdict === "recalibrate" && best) return `Recalibrate ${best.name} to ${valuesText(best) || "its fitted value"}: ${errors(best)}.`;
  if (d.verdict === "add_effect" && best) return `Add the effect ${best.name} (${valuesText(best) || "no parameters"}): ${errors(best)}.`;
  if (d.verdict === "change_model" && best) return `Change the model to ${best.model || best.name}: ${errors(best)}.`;
  return d.explanation || "";
}

function renderDiagnosis(d, jobId) {
  lastDiagnosis = { ...d, _id: pick(d, "id", "diagnosis_id") ?? jobId };
  shownFor = storedId();
  $("#val-placeholder").hidden = true;
  const verdict = pick(d, "verdict") || "?";
  const node = $("#diag-verdict");
  node.hidden = false;
  node.replaceChildren(
    el("span", { class: `badge ${verdict}`, id: "diag-verdict-badge", text: verdict.replace("_", " ") }),
    el("b", { text: `Diagnosis of vehicle #${pick(d, "vehicle_id") ?? storedId()}${d.version ? ` version ${d.version}` : ""}` }),
    el("small", { text: ` · baseline error ${fmt(pick(d, "baseline_error"), 4)}, noise floor ${fmt(pick(d, "noise_floor"), 4)}`
      + ` · ${pick(d, "criterion") || ""}${pick(d, "seconds") ? ` · ${fmt(d.seconds, 3)} s` : ""}` }),
    el("p", { id: "diag-verdict-text", text: verdictText(d), title: d.explanation || "" }));
  const cands = d.candidates || [];
  const accepted = d.accepted_candidate;
  const rows = cands.map((c, i) => {
    const why = rejection(c);
    const isAccepted = accepted === c.name;
    return {
      attrs: { class: [i === 0 && !why ? "best" : "", why ? "rejected" : "", isAccepted ? "accepted" : ""].filter(Boolean).join(" "),
               dataset: { candidate: c.name, rejected: why ? "1" : "" }, title: why ? `Rejected: ${why}` : "" },
      cells: [i + 1,
              el("button", { type: "button", class: i === 0 && !why ? "small primary" : "small", disabled: !!accepted,
                             title: why ? `Rejected (${why}): accepting it asks for a confirmation` : "Store the vehicle with this candidate as a new version",
                             dataset: { accept: c.name, rejected: why ? "1" : "" },
                             text: isAccepted ? `Accepted (version ${d.accepted_version ?? "?"})` : (why ? "Accept anyway…" : "Accept") }),
              el("span", {}, c.name, el("small", { text: ` ${c.kind}` }), why ? el("div", { class: "reason", text: `rejected: ${why}` }) : null),
              el("span", { class: "values", title: Object.keys(c.values || {}).join(", ") }, valuesText(c) || "–"),
              pick(c, "error_after"), pick(c, "error_reduction") !== undefined ? `${fmt(100 * c.error_reduction, 3)} %` : "–",
              pick(c, "criterion_difference", "delta_bic"),
              c.identifiability ? el("span", { title: `max |correlation| ${fmt(c.identifiability.max_abs_correlation, 3)}, `
                                                + `Fisher condition ${fmt(c.identifiability.fisher_condition, 3)}` },
                                      c.identifiability.identifiable ? "yes" : "no") : "–"],
    };
  });
  $("#diag-candidates").replaceChildren(cands.length
    ? table(["#", "", "candidate", "fitted value ± s.e.", "error after", "error reduction", "Δ criterion", "identifiable?"], rows,
            { title: "Ranked by the criterion difference against the current model (negative = better); greyed: rejected" })
    : el("p", { class: "hint", text: "No candidate could be fitted." }));
}

/** A modal yes/no question (a <dialog>, so it works headless and is testable); resolves true on "yes". */
function confirmDialog(text, yes) {
  let dialog = $("#confirm-dialog");
  if (!dialog) {
    dialog = el("dialog", { id: "confirm-dialog" },
      el("form", { method: "dialog" }, el("p", { class: "confirm-text" }),
         el("div", { class: "buttons" }, el("button", { value: "yes", class: "primary confirm-yes" }), el("button", { value: "no", text: "Cancel" }))));
    document.body.append(dialog);
  }
  $(".confirm-text", dialog).textContent = text;
  $(".confirm-yes", dialog).textContent = yes;
  return new Promise((resolve) => {
    dialog.addEventListener("close", () => resolve(dialog.returnValue === "yes"), { once: true });
    dialog.returnValue = "";
    dialog.showModal();
  });
}

async function diagnose() {
  const bar = progressBar($("#val-progress"));
  bar.start("queued");
  try {
    const { result, job } = await post("/diagnoses", diagnosisBody(), { withJob: true, progress: (f, s, j) => bar.update(f, pick(j, "message") || s) });
    renderDiagnosis(pick(result, "diagnosis") || result, job && job.job_id);
    message(box, "ok", "Diagnosis done.");
  } finally {
    bar.done();
  }
}

async function accept(name, button) {
  const id = lastDiagnosis && lastDiagnosis._id;
  const cand = ((lastDiagnosis && lastDiagnosis.candidates) || []).find((c) => c.name === name) || {};
  const why = rejection(cand);
  const body = { candidate: name, note: "accepted in the dashboard" };
  if (why) {
    const ok = await confirmDialog(`${name} is rejected: ${why}. Store it as a new version anyway?`, `Accept ${name}`);
    if (!ok) { message(box, "info", `${name} not accepted.`); return; }
    body.confirm = true;
    body.note = `accepted in the dashboard although rejected (${why})`;
  }
  const r = await post(`/diagnoses/${encodeURIComponent(id)}/accept`, body);
  const version = r.version || {};
  const vid = pick(version, "vehicle_id") ?? storedId();
  await refreshCatalog();
  await select(`vehicle:${vid}`);
  for (const b of document.querySelectorAll("#diag-candidates [data-accept]")) b.disabled = true;
  button.textContent = `Accepted (version ${pick(version, "version", "number") ?? "?"})`;
  button.closest("tr").classList.add("accepted");
  $("#diag-candidates").scrollLeft = 0;
  if (r.comparison) renderComparison(r.comparison.result || {}, r.comparison);
  await refreshHistory();
  message(box, "ok", `Accepted ${name}: vehicle #${vid} version ${pick(version, "version", "number") ?? "?"}`
    + (r.comparison ? `, error ${fmt(r.comparison.total_error, 4)} against the same logs.` : "."));
}

function historyItems(r) {
  return listOf(r, "versions", "items", "history").map((h, i) => ({
    version: pick(h, "version", "number") ?? i + 1,
    error: pick(h, "total_error"),
    perLog: h.per_log_errors || {},
    text: [pick(h, "note"), (h.effects || []).length ? `effects: ${h.effects.map((e) => e.name).join(", ")}` : ""].filter(Boolean).join(" · "),
    at: pick(h, "created_at"),
  }));
}

async function refreshHistory() {
  const node = $("#hist-plot");
  const id = storedId();
  if (!id) { clear(node); return; }
  const items = historyItems(await get(`/vehicles/${id}/history`));
  const pts = items.filter((h) => h.error !== null && h.error !== undefined);
  node.dataset.points = String(pts.length);
  if (!pts.length) {
    clear(node);
    node.replaceChildren(el("p", { class: "hint", text: `Error history of vehicle #${id}: no version compared yet (Compare).` }));
    return;
  }
  if (!node.classList.contains("has-plot")) node.replaceChildren();
  const traces = [];
  const logNames = [...new Set(pts.flatMap((h) => Object.keys(h.perLog)))];
  for (const name of logNames) {
    const ps = pts.filter((h) => h.perLog[name] !== undefined);
    traces.push({ type: "scatter", mode: "lines", x: ps.map((h) => h.version), y: ps.map((h) => h.perLog[name]), name,
                  legendgroup: "logs", showlegend: false, line: { color: "#9bb3c9", width: 0.8 },
                  hovertemplate: `${name}<br>version %{x}: %{y:.4f}<extra></extra>` });
  }
  traces.push({
    type: "scatter", mode: "lines+markers", x: pts.map((h) => h.version), y: pts.map((h) => h.error), name: "total error (mean NRMSE)",
    line: { color: "#1f6fb4", width: 2.4 }, marker: { size: 9 },
    customdata: pts.map((h) => [h.text || "–", h.at ? new Date(h.at).toLocaleString() : ""]),
    hovertemplate: "version %{x}<br>error %{y:.4f}<br>%{customdata[0]}<br>%{customdata[1]}<extra></extra>",
  });
  const floor = lastComparison && pick(lastComparison, "noise_floor");
  const shapes = floor ? [{ type: "line", xref: "paper", x0: 0, x1: 1, y0: floor, y1: floor, line: { color: "#888", dash: "dash", width: 1.2 } }] : [];
  const annotations = floor ? [{ xref: "paper", x: 1, y: floor, yanchor: "bottom", xanchor: "right", showarrow: false,
                                 text: `noise floor ${fmt(floor, 3)}`, font: { size: 10, color: "#666" } }] : [];
  draw(node, traces, layout({
    title: { text: `Error history – vehicle #${id} (thin: per log)`, font: { size: 12 } },
    xaxis: axis("Version", { dtick: 1 }), yaxis: axis("Error (NRMSE) [1]", { rangemode: "tozero" }),
    showlegend: false, margin: { l: 60, r: 10, t: 30, b: 44 }, shapes, annotations,
  }), "error-history");
}

/** Another vehicle: the results on screen are not its own. */
function clearResults() {
  shownFor = null;
  lastComparison = null;
  lastDiagnosis = null;
  $("#diag-verdict").hidden = true;
  for (const id of ["#diag-candidates", "#val-summary", "#val-log-table", "#val-mode-table"]) $(id).replaceChildren();
  clear($("#val-windows"));
  $("#val-placeholder").hidden = false;
  $("#val-csv").disabled = true;
}

function csv() {
  const c = lastComparison;
  const rows = [];
  for (const l of c.logs || []) {
    for (const ch of l.channels || []) rows.push(["channel", l.name, l.speed_kmh, ch.channel, "nrmse", ch.nrmse, ch.noise_floor_nrmse]);
    for (const m of l.modes || []) {
      rows.push(["mode", l.name, l.speed_kmh, m.label, "frequency_hz", m.measured_frequency_hz, m.model_frequency_hz]);
      rows.push(["mode", l.name, l.speed_kmh, m.label, "real_part_per_s", m.measured_real_part_per_s, m.model_real_part_per_s]);
    }
    for (const w of l.windows || []) rows.push(["window", l.name, l.speed_kmh, w.channel, `rms_sigmas_${w.start_s}_${w.stop_s}`, w.rms_residual_sigmas, null]);
  }
  download("comparison.csv", toCsv(["kind", "log", "speed_kmh", "channel_or_mode", "quantity", "measured_or_value", "model_or_floor"], rows));
}

export default {
  id: "validation",
  init() {
    $("#study-select").addEventListener("change", describeStudy);
    $("#study-load").addEventListener("click", (e) => busy(e.target, loadStudy, fail));
    $("#val-compare").addEventListener("click", (e) => busy(e.target, compare, fail));
    $("#val-diagnose").addEventListener("click", (e) => busy(e.target, diagnose, fail));
    $("#val-csv").addEventListener("click", csv);
    const report = el("button", { type: "button", id: "val-report", title: "GET /vehicles/{id}/report: one self-contained HTML file "
                                    + "(versions, comparisons, diagnoses, accepted changes, error history, plots); opens offline" }, "Report");
    $("#val-csv").after(report);
    report.addEventListener("click", () => {
      const id = storedId();
      if (!id) { message(box, "warn", "The report is of a stored vehicle: load a study or choose one."); return; }
      if (!hasToken()) { window.open(`${API}/vehicles/${id}/report`, "_blank"); return; }
      // with a token (TTW_API_TOKEN_READS) a plain link would answer 401: fetch it, then open the file itself
      const tab = window.open("", "_blank");
      busy(report, async () => {
        const html = await call("GET", `/vehicles/${id}/report`);
        const url = URL.createObjectURL(new Blob([html], { type: "text/html" }));
        if (tab) tab.location = url; else window.open(url, "_blank");
        setTimeout(() => URL.revokeObjectURL(url), 120_000);
      }, (err) => { if (tab) tab.close(); fail(err); });
    });
    const tickAll = (on) => { for (const i of $("#diag-effects").querySelectorAll("input")) i.checked = on; };
    $("#diag-effects-all").addEventListener("click", () => tickAll(true));
    $("#diag-effects-none").addEventListener("click", () => tickAll(false));
    $("#diag-candidates").addEventListener("click", (e) => {
      const b = e.target.closest("[data-accept]");
      if (b) busy(b, () => accept(b.dataset.accept, b), fail);
    });
  },
  async show() {
    if (shownFor !== null && shownFor !== storedId()) clearResults();
    try {
      await Promise.all([loadStudies(), loadEffects(), refreshVehicleLogs(), refreshHistory()]);
    } catch (err) {
      fail(err);
    }
  },
};
