// Logs: upload (POST /logs, multipart), list, delete; the Eq. 9 fit (POST /logs/{id}/fit) over the data,
// its residual, and the fitted poles on the root locus next to the model's at the log's speed (Fig. 14).

import { ApiError, call, post } from "../api.js";
import { $, DEG, clearErrors, download, el, fmt, message, num, placeErrors, pm, progressBar, table, toCsv } from "../ui.js";
import { label, specBody, storedId } from "../state.js";
import { CHANNEL_COLOURS, FIT, MEASURED, axis, clear, draw, layout, modeColour, modeName, rootLocusLayout, rootLocusTraces } from "../plots.js";
import { changed, forget, listLogs, logWithData } from "./logdata.js";
import { channelTable, drawPreview, estimateHit, installDropZone } from "./logpreview.js";

const box = $("#log-msg");
const fitBox = $("#fit-msg");
let logs = [];
let selected = null;     // log id
let last = null;         // {log, fit, model, match}

const SHORT = { steer_angle: "δ", tilt_lever_angle: "φl", roll_angle: "φ" };

function renderList() {
  if (!logs.length) {
    $("#logs-list").replaceChildren(el("p", { class: "hint", text: "No logs yet: upload one above." }));
    return;
  }
  const rows = logs.map((l) => ({
    attrs: { class: l.id === selected ? "selected" : "", dataset: { logId: String(l.id) }, style: "cursor:pointer",
             title: `${l.summary.n_samples} samples at ${fmt(l.summary.sample_rate_hz)} Hz`
               + `${l.castor_trail_mm !== null ? `, castor trail ${l.castor_trail_mm} mm` : ""}${l.original_filename ? `, from ${l.original_filename}` : ""}` },
    cells: [`#${l.id}`, l.name, l.speed_kmh, l.vehicle_id ? `#${l.vehicle_id}` : "–",
            el("button", { class: "small", type: "button", title: "Delete this log", dataset: { delete: String(l.id) }, text: "✕" })],
  }));
  const t = table(["id", "name", "km/h", "vehicle", ""], rows);
  t.addEventListener("click", (e) => {
    const del = e.target.closest("[data-delete]");
    if (del) { e.stopPropagation(); remove(Number(del.dataset.delete)); return; }
    const tr = e.target.closest("tr[data-log-id]");
    if (tr) choose(Number(tr.dataset.logId));
  });
  $("#logs-list").replaceChildren(t);
}

async function refresh() {
  const mine = $("#logs-mine").checked && storedId();
  logs = await listLogs(mine ? { vehicle_id: storedId() } : {});
  if (selected && !logs.some((l) => l.id === selected)) selected = null;
  renderList();
  $("#fit-run").disabled = !selected;
}

async function remove(id) {
  try {
    await call("DELETE", `/logs/${id}`);
    forget(id);
    if (selected === id) { selected = null; clear($("#fit-plot")); clear($("#fit-poles")); $("#fit-placeholder").hidden = false; }
    await refresh();
    changed();
    message(box, "ok", `Log #${id} deleted.`);
  } catch (err) {
    message(box, "error", err.message);
  }
}

function choose(id, { keepPreview = false } = {}) {
  selected = id;
  const pv = $("#log-preview-box");
  if (pv && !keepPreview) pv.hidden = true;
  renderList();
  $("#fit-run").disabled = false;
  runFit();
}

let preview = null;      // {file, data (parsed CSV or null), estimate, error}

function previewBox() {
  let node = $("#log-preview-box");
  if (!node) {
    node = el("div", { id: "log-preview-box", class: "preview", hidden: true },
      el("div", { class: "row" }, el("h3", { text: "Preview before storing" }), el("span", { id: "log-preview-what", class: "hint" })),
      el("div", { id: "log-preview-channels", class: "tablewrap" }),
      el("div", { id: "log-preview", class: "plot preview-plot" }));
    $("#view-logs .main").prepend(node);
  }
  return node;
}

/** A file was chosen or dropped: show its channels, the estimated hit and window, and the header's fields. */
function showPreview(file, data, error) {
  const node = previewBox();
  node.hidden = false;
  $("#fit-placeholder").hidden = true;
  preview = { file, data, error, estimate: data ? estimateHit(data) : null };
  const header = data ? data.header : {};
  $("#log-name").placeholder = header.name ? `from the file: ${header.name}` : "from the file";
  $("#log-speed").placeholder = header.speed_kmh ? `from the file: ${header.speed_kmh}` : "from file";
  $("#log-preview-what").textContent = ` ${file.name} (${fmt(file.size / 1024, 3)} kB)`
    + (data ? ` · ${data.time_s.length}${data.truncated ? "+ (preview of the first rows)" : ""} samples` : "")
    + (header.speed_kmh ? ` · ${header.speed_kmh} km/h` : "") + (header.name ? ` · name “${header.name}”` : "");
  if (!data) {
    $("#log-preview-channels").replaceChildren(el("p", { class: "hint", text: `No preview: ${error}.` }));
    clear($("#log-preview"));
    return;
  }
  $("#log-preview-channels").replaceChildren(channelTable(data));
  const marks = preview.estimate ? [{ kind: "estimate", ...preview.estimate }] : [];
  drawPreview($("#log-preview"), data, marks, `${file.name}: channels (not stored yet)${preview.estimate ? "; grey: estimated hit and window" : ""}`);
  message(box, "info", `Previewing ${file.name}: not stored yet. Check the channels${preview.estimate ? " and the estimated hit" : ""}, then Upload.`);
}

/** The stored log's own detection drawn over the preview (it replaces the estimate). */
function showDetected(log) {
  if (!preview || !preview.data) { const n = $("#log-preview-box"); if (n) n.hidden = true; return; }
  const s = log.summary;
  const marks = [{ kind: "detected", hit_s: s.impulse ? s.impulse.time_s : null, window: s.free_decay_window_s }];
  if (preview.estimate) marks.push({ kind: "estimate", hit_s: preview.estimate.hit_s, window: null });
  drawPreview($("#log-preview"), preview.data, marks, `Stored as log #${log.id} “${log.name}”: green, the service's detected hit and fit window`);
  $("#log-preview-box h3").textContent = "Stored log";
}

async function upload(allowDuplicate = false) {
  const formNode = $("#log-upload");
  clearErrors(formNode);
  message(box, "");
  const file = $("#log-file").files[0];
  if (!file) {
    placeErrors(formNode, [{ loc: ["body", "file"], msg: "choose a CSV or .mat file" }]);
    return;
  }
  const form = new FormData();
  form.append("file", file, file.name);
  for (const [id, name] of [["#log-speed", "speed_kmh"], ["#log-trail", "castor_trail_mm"], ["#log-name", "name"]]) {
    const v = $(id).value.trim();
    if (v) form.append(name, v);
  }
  if ($("#log-attach").checked && storedId()) form.append("vehicle_id", String(storedId()));
  if (allowDuplicate) form.append("allow_duplicate", "true");
  try {
    const log = await call("POST", "/logs", { form });
    showDetected(log);
    message(box, "ok", `Stored log #${log.id} “${log.name}”: ${log.summary.n_samples} samples at ${fmt(log.summary.sample_rate_hz)} Hz, `
      + `${fmt(log.speed_kmh, 4)} km/h${log.summary.impulse ? `, hit at ${fmt(log.summary.impulse.time_s)} s` : ""}.`
      + (log.summary.notes.length ? `\n${log.summary.notes.join("\n")}` : ""));
    $("#log-file").value = "";
    $("#log-name").placeholder = "from the file";
    $("#log-speed").placeholder = "from file";
    await refresh();
    changed();
    choose(log.id, { keepPreview: true });
  } catch (err) {
    if (err instanceof ApiError && err.status === 422) {
      const left = placeErrors(formNode, err.items);
      message(box, "error", left.length ? ApiError.text(422, left) : "The API rejected the upload: see the marked fields.");
    } else if (err instanceof ApiError && err.status === 409) {
      // the same bytes are stored already (same sha256): offer that log, or a second copy on purpose
      const text = typeof err.detail === "string" ? err.detail : err.message;
      const m = /log (\d+)/.exec(text);
      const existing = m ? Number(m[1]) : null;
      message(box, "warn", `${text}`, el("div", { class: "buttons" },
        existing ? el("button", { type: "button", id: "log-use-existing", class: "primary", text: `Use log #${existing}`,
                                  onclick: async () => { message(box, ""); await refresh(); choose(existing); } }) : null,
        el("button", { type: "button", id: "log-store-copy", text: "Store a second copy", onclick: () => upload(true) })));
    } else {
      message(box, "error", err.message);
    }
  }
}

function fitBody() {
  const body = { n_real: num($("#fit-nreal")) ?? 0, baseline: $("#fit-baseline").value, include_series: true };
  const n = $("#fit-nmodes").value;
  if (n) body.n_modes = Number(n);
  const w0 = num($("#fit-w0"));
  const w1 = num($("#fit-w1"));
  if (w0 !== null || w1 !== null) body.window = { start_s: w0, stop_s: w1 };
  return body;
}

/** The model the log is compared with: its own stored vehicle, else the current one. */
function modelSpec(log) {
  if (log.vehicle_id) return { body: { vehicle_id: log.vehicle_id }, name: `vehicle #${log.vehicle_id}` };
  return { body: specBody(), name: label() };
}

function modelSpeeds(v) {
  const out = new Set([Number(v.toFixed(6))]);
  for (let s = 15; s <= Math.max(120, v + 10); s += 5) out.add(s);  // above every preset's lowest defined speed
  return [...out].sort((a, b) => a - b);
}

/** Nearest model mode (by frequency) for each fitted mode; each model mode used once. */
function matchModes(fit, model, k) {
  const osc = model.modes.filter((m) => m.frequency_hz[k] > 0 && !m.label.startsWith("neutral"));
  const used = new Set();
  return fit.modes.map((fm) => {
    const cand = osc.filter((m) => !used.has(m.label));
    if (!cand.length || fm.frequency_hz === null) return null;
    const best = cand.reduce((a, b) => (Math.abs(a.frequency_hz[k] - fm.frequency_hz) <= Math.abs(b.frequency_hz[k] - fm.frequency_hz) ? a : b));
    used.add(best.label);
    const z = best.eigenvalues[k];
    return { label: best.label, frequency_hz: best.frequency_hz[k], re: z.re };
  });
}

async function runFit() {
  if (!selected) return;
  const formNode = $("#fit-form");
  clearErrors(formNode);
  message(fitBox, "");
  const bar = progressBar($("#fit-progress"));
  bar.start("fitting");
  try {
    const log = await logWithData(selected);
    const spec = modelSpec(log);
    const speeds = modelSpeeds(log.speed_kmh);
    const [fit, model] = await Promise.all([
      post(`/logs/${selected}/fit`, fitBody(), { progress: (f, s) => bar.update(f, s) }),
      post("/analyses/root-locus", { ...spec.body, speeds_kmh: speeds }).catch((err) => ({ error: err })),
    ]);
    const k = model.error ? -1 : model.speeds_kmh.findIndex((v) => Math.abs(v - log.speed_kmh) < 1e-6);
    const match = model.error ? fit.modes.map(() => null) : matchModes(fit, model, k);
    last = { log, fit, model, match, spec, k };
    $("#fit-placeholder").hidden = true;
    renderFit();
    renderPoles();
    if (model.error) message(fitBox, "warn", `No model poles: ${model.error.message}`);
    $("#fit-csv").disabled = false;
  } catch (err) {
    if (err instanceof ApiError && err.status === 422) {
      const left = placeErrors(formNode, err.items);
      message(fitBox, "error", left.length ? ApiError.text(422, left) : "See the marked fields.");
    } else {
      message(fitBox, "error", err.message);
    }
  } finally {
    bar.done();
  }
}

function renderFit() {
  const { log, fit, match } = last;
  const traces = [];
  const channels = fit.channels;
  const n = channels.length;
  const gap = 0.06;
  const resH = 0.22;
  const h = (1 - resH - gap * n) / n;
  const lay = layout({
    title: { text: `Eq. 9 fit – ${log.name} (${fmt(log.speed_kmh, 4)} km/h), R² ${fmt(fit.r_squared, 4)}<br>`
      + "<span style='font-size:11px;color:#555'>grey: measured · orange: Eq. 9 fit over its window (shaded) · residual: δ teal, φl magenta</span>",
      font: { size: 13 } },
    xaxis: axis("Time [s]", { anchor: `y${n + 1}` }),
    showlegend: false,
    margin: { l: 64, r: 16, t: 48, b: 44 },
    shapes: [{ type: "rect", xref: "x", yref: "paper", x0: fit.window[0], x1: fit.window[1], y0: 0, y1: 1,
               fillcolor: "#e08a00", opacity: 0.06, line: { width: 0 }, layer: "below" }],
  });
  channels.forEach((ch, i) => {
    const y = i === 0 ? "y" : `y${i + 1}`;
    const top = 1 - i * (h + gap);
    lay[i === 0 ? "yaxis" : `yaxis${i + 1}`] = axis(`${SHORT[ch] || ch} [deg]`, { domain: [top - h, top], anchor: "x" });
    if (log.data && log.data.channels[ch]) {
      traces.push({ type: "scattergl", mode: "lines", x: log.data.time_s, y: log.data.channels[ch].map((v) => v * DEG), yaxis: y,
                    name: `${ch} measured`, line: { color: MEASURED, width: 0.7 }, opacity: 0.6,
                    hovertemplate: `t %{x:.3f} s<br>%{y:.3f} deg<extra>${ch} measured</extra>` });
    }
    traces.push({ type: "scattergl", mode: "lines", x: fit.time_s, y: fit.fitted_signal[ch].map((v) => v * DEG), yaxis: y,
                  name: `${ch} Eq. 9 fit`, line: { color: FIT, width: 1.8 },
                  hovertemplate: `t %{x:.3f} s<br>%{y:.3f} deg<extra>${ch} fit</extra>`, meta: { channel: ch, source: "fit" } });
    traces.push({ type: "scattergl", mode: "lines", x: fit.time_s, y: fit.residual[ch].map((v) => v * DEG), yaxis: `y${n + 1}`,
                  name: `${ch} residual`, line: { color: CHANNEL_COLOURS[ch] || "#777", width: 0.8 },
                  hovertemplate: `t %{x:.3f} s<br>%{y:.4f} deg<extra>${ch} residual</extra>`, meta: { channel: ch, source: "residual" } });
  });
  lay[`yaxis${n + 1}`] = axis("resid. [deg]", { domain: [0, resH], anchor: "x" });
  draw($("#fit-plot"), traces, lay, "eq9-fit");

  const rows = fit.modes.map((m, i) => [
    el("span", {}, el("span", { class: "swatch", style: `background:${match[i] ? modeColour(match[i].label) : "#111"}` }),
       `${i + 1}${m.resolved === false ? "?" : ""}`),
    pm(m.frequency_hz, m.frequency_hz_se, 4, 1), fmt(m.damping_ratio, 3), pm(m.real_part_per_s ?? -m.decay_rate_per_s, m.real_part_per_s_se ?? m.decay_rate_per_s_se, 4, 1),
    el("span", { title: match[i] ? `model ${modeName(match[i].label)} at ${fmt(log.speed_kmh, 4)} km/h: ${fmt(match[i].frequency_hz, 4)} Hz, Re ${fmt(match[i].re, 4)} 1/s` : "" },
       match[i] ? modeName(match[i].label) : "–"),
  ]);
  $("#fit-modes").replaceChildren(table(["#", "f [Hz]", "ζ", "Re [1/s]", "≈ model"], rows,
    { title: "Fitted modes (± one standard error; ? = not resolved) against the nearest model mode at the log's speed" }));
  const white = fit.whiteness ? ` · residual ${fit.whiteness.white ? "white" : "not white"} (Ljung–Box p ${fmt(fit.whiteness.p_value, 2)})` : "";
  $("#fit-summary").replaceChildren(
    el("span", {}, "R² ", el("b", { text: fmt(fit.r_squared, 4) }), ` · window ${fmt(fit.window[0])}–${fmt(fit.window[1])} s (${fit.window_method})`
      + ` · ${fit.n_samples} samples · ${fit.converged ? "converged" : "NOT converged"}${white}`),
    ...(fit.notes || []).map((t) => el("div", { class: "hint", text: t })));
}

function renderPoles() {
  const { log, fit, model, match, spec, k } = last;
  const traces = [];
  if (!model.error) {
    for (const t of rootLocusTraces(model, { vehicle: spec.name, faint: true })) traces.push({ ...t, showlegend: false });
    for (const m of model.modes) {
      if (m.label.startsWith("neutral") || m.frequency_hz[k] === undefined) continue;
      const z = m.eigenvalues[k];
      const mag = Math.hypot(z.re, z.im);
      traces.push({
        type: "scatter", mode: "markers", x: [z.re], y: [Math.abs(z.im) / (2 * Math.PI)], name: `${modeName(m.label)} model at ${fmt(log.speed_kmh, 4)} km/h`,
        marker: { symbol: "circle-open", size: 14, color: modeColour(m.label), line: { width: 2.5 } },
        customdata: [[log.speed_kmh, modeName(m.label), mag ? -z.re / mag : null]],
        hovertemplate: "model <b>%{customdata[1]}</b> at %{customdata[0]} km/h<br>Re %{x:.3f} 1/s<br>f %{y:.3f} Hz<br>ζ %{customdata[2]:.3f}<extra></extra>",
        meta: { source: "model-at-speed", mode: m.label },
      });
    }
  }
  fit.modes.forEach((m, i) => {
    const re = m.real_part_per_s ?? -m.decay_rate_per_s;
    traces.push({
      type: "scatter", mode: "markers", x: [re], y: [m.frequency_hz],
      error_x: { type: "data", array: [m.real_part_per_s_se ?? m.decay_rate_per_s_se ?? 0], visible: true, color: MEASURED },
      error_y: { type: "data", array: [m.frequency_hz_se ?? 0], visible: true, color: MEASURED },
      name: `fit mode ${i + 1}${match[i] ? ` (≈ ${modeName(match[i].label)})` : ""}`,
      marker: { symbol: "star", size: 13, color: match[i] ? modeColour(match[i].label) : MEASURED, line: { width: 1, color: MEASURED } },
      customdata: [[log.speed_kmh, m.damping_ratio]],
      hovertemplate: `fitted mode ${i + 1} (${log.name}) at %{customdata[0]} km/h<br>Re %{x:.3f} 1/s<br>f %{y:.3f} Hz<br>ζ %{customdata[1]:.3f}<extra></extra>`,
      meta: { source: "fit", mode: match[i] ? match[i].label : null },
    });
  });
  const lay = rootLocusLayout(`Poles at ${fmt(log.speed_kmh, 4)} km/h: Eq. 9 fit (stars, ± 1 s.e.) vs ${spec.name} (rings; faint: its locus `
    + `10–${Math.max(120, log.speed_kmh + 10)} km/h)`, traces);
  // zoom on the poles at this speed (the locus reaches far to the left at low speed)
  const xs = traces.filter((t) => t.meta && (t.meta.source === "fit" || t.meta.source === "model-at-speed")).flatMap((t) => t.x);
  const ys = traces.filter((t) => t.meta && (t.meta.source === "fit" || t.meta.source === "model-at-speed")).flatMap((t) => t.y);
  if (xs.length) {
    const lo = Math.min(...xs, -1);
    const hi = Math.max(...xs, 0);
    lay.xaxis.range = [lo - 0.25 * (hi - lo), hi + 0.15 * (hi - lo) + 0.5];
    lay.yaxis.range = [0, 1.25 * Math.max(...ys, 1)];
  }
  lay.legend = { font: { size: 10 }, x: 1.01, y: 1 };
  draw($("#fit-poles"), traces, lay, "fit-poles");
}

function csv() {
  const { fit } = last;
  const header = ["time_s", ...fit.channels.flatMap((c) => [`${c}_observed_deg`, `${c}_fitted_deg`, `${c}_residual_deg`])];
  const rows = fit.time_s.map((t, k) => [t, ...fit.channels.flatMap((c) => [fit.observed[c][k] * DEG, fit.fitted_signal[c][k] * DEG, fit.residual[c][k] * DEG])]);
  const modes = fit.modes.map((m, i) => `# mode ${i + 1}: f ${m.frequency_hz} Hz (se ${m.frequency_hz_se}), Re ${m.real_part_per_s ?? -m.decay_rate_per_s} 1/s (se ${m.real_part_per_s_se ?? m.decay_rate_per_s_se}), zeta ${m.damping_ratio}`);
  download(`fit-log-${last.log.id}.csv`, `${modes.join("\n")}\n${toCsv(header, rows)}`);
}

export default {
  id: "logs",
  init() {
    $("#log-upload").addEventListener("submit", (e) => { e.preventDefault(); upload(); });
    installDropZone($("#log-upload"), $("#log-file"), showPreview);
    $("#fit-form").addEventListener("submit", (e) => { e.preventDefault(); runFit(); });
    $("#fit-csv").addEventListener("click", csv);
    $("#logs-mine").addEventListener("change", () => refresh().catch((err) => message(box, "error", err.message)));
  },
  async show() {
    $("#log-attach").disabled = !storedId();
    $("#logs-mine").disabled = !storedId();
    $("#log-attach").parentElement.title = storedId() ? "" : "Choose a stored vehicle to attach logs to it";
    await refresh().catch((err) => message(box, "error", err.message));
  },
};
