// Time histories (paper Figs 11-12): POST /simulations/steer-impulse; a stored log overlaid.
// Version against version: for a stored vehicle, the same log overlaid with the simulation of every version
// (GET /vehicles/{id}/versions), each driven by the torque pulse its latest comparison fitted to that log
// (GET /vehicles/{id}/comparisons), so the error falling is visible in the signal.

import { ApiError, get, post } from "../api.js";
import { $, DEG, clearErrors, download, el, fmt, message, num, placeErrors, progressBar, toCsv } from "../ui.js";
import { label, specBody, state, storedId, vehicleStamp } from "../state.js";
import { CHANNEL_COLOURS, DASHES, MEASURED, axis, draw, layout } from "../plots.js";
import { CHANNEL_LABEL, fillLogSelect, listLogs, logWithData, logsBus } from "./logdata.js";
import { showParameterErrors } from "./vehicle.js";

const plot = $("#th-plot");
const formNode = $("#th-form");
const box = $("#th-msg");
let last = null;
let drawnKey = null;

async function refreshLogs() {
  fillLogSelect($("#th-log"), await listLogs());
}

async function align() {
  const id = $("#th-log").value;
  if (!id || !$("#th-align").checked) return null;
  const log = await logWithData(Number(id));
  const s = log.summary;
  $("#th-speed").value = log.speed_kmh;
  $("#th-start").value = s.impulse ? Number(s.impulse.time_s.toFixed(4)) : 0;
  $("#th-pre").value = Math.max(0, -s.start_s);
  $("#th-duration").value = Math.max(0.1, Number(s.stop_s.toFixed(4)));
  return log;
}

function request() {
  return {
    ...specBody(),
    speed_kmh: num($("#th-speed")),
    torque: { type: $("#th-shape").value, peak_Nm: num($("#th-peak")), duration_s: num($("#th-pulse")), start_s: num($("#th-start")) ?? 0 },
    duration_s: num($("#th-duration")), pre_trigger_s: num($("#th-pre")) ?? 0, sample_rate_hz: num($("#th-rate")),
    method: $("#th-method").value,
  };
}

function key() {
  try {
    return JSON.stringify([vehicleStamp(), request(), $("#th-log").value, $("#th-align").checked, $("#th-versions").checked]);
  } catch (err) {
    return null;
  }
}

/** Whether a comparison's log entry (named after the file it was read from) is `log`. */
const sameLog = (name, log) => name === log.name || name === log.original_filename || name.replace(/\.[^.]+$/, "") === log.name;
const listOf = (r) => (Array.isArray(r) ? r : (r && r.items) || []);
/** Shades of a channel's colour for versions 1..n (the newest darkest), and a dash each. */
function versionStyle(ch, k, n) {
  const base = CHANNEL_COLOURS[ch] || "#1f6fb4";
  return { color: base, width: 1.1 + 0.5 * k, dash: DASHES[(n - 1 - k) % DASHES.length], opacity: 0.45 + 0.55 * (k + 1) / n };
}

/** The simulations of every version of the stored vehicle for `log` ([{version, sim, pulse, note}]). */
async function versionRuns(log, base, bar) {
  const id = storedId();
  const [versions, comparisons] = await Promise.all([get(`/vehicles/${id}/versions`, { limit: 1000 }),
                                                     get(`/vehicles/${id}/comparisons`, { limit: 1000 })]);
  const items = listOf(versions).sort((a, b) => (a.version ?? a.number) - (b.version ?? b.number));
  const comps = listOf(comparisons);
  const runs = [];
  for (const [k, v] of items.entries()) {
    const n = v.version ?? v.number;
    // the pulse this version's latest comparison fitted to this log (the log's unmeasured input)
    const mine = comps.filter((c) => c.version === n).sort((a, b) => b.id - a.id);
    let pulse = null;
    for (const c of mine) {
      const lg = ((c.result || {}).logs || []).find((x) => sameLog(x.name, log));
      if (lg && lg.pulse) { pulse = lg.pulse; break; }
    }
    const body = { model: v.model, parameters: v.parameters, speed_kmh: base.speed_kmh, duration_s: base.duration_s,
                   pre_trigger_s: base.pre_trigger_s, sample_rate_hz: base.sample_rate_hz, method: base.method,
                   torque: pulse ? { type: "half_sine", peak_Nm: pulse.peak_Nm, duration_s: pulse.duration_s, start_s: pulse.start_s } : base.torque };
    if ((v.effects || []).length) body.effects = v.effects.map((e) => ({ name: e.name, parameters: e.parameters || {} }));
    bar.update(k / items.length, `version ${n}`);
    const sim = await post("/simulations/steer-impulse", body);
    runs.push({ version: n, sim, pulse, note: v.note || "", effects: (v.effects || []).map((e) => e.name) });
  }
  return runs;
}

/** Overlay of one log with the simulation of every version (steer angle and lever/roll). */
function renderVersions(runs, log) {
  const first = runs[0].sim;
  const second = "tilt_lever_angle" in first.outputs ? "tilt_lever_angle" : "roll_angle";
  const channels = ["steer_angle", second];
  const traces = [];
  channels.forEach((ch, i) => {
    const yaxis = i === 0 ? "y" : "y2";
    if (log.data && log.data.channels[ch]) {
      traces.push({ type: "scattergl", mode: "lines", x: log.data.time_s, y: log.data.channels[ch].map((v) => v * DEG), yaxis,
                    name: `${CHANNEL_LABEL[ch]} – measured (${log.name})`, line: { color: MEASURED, width: 0.8 }, opacity: 0.7,
                    meta: { channel: ch, source: "measured" } });
    }
    runs.forEach((r, k) => {
      const st = versionStyle(ch, k, runs.length);
      traces.push({ type: "scatter", mode: "lines", x: r.sim.time_s, y: r.sim.outputs[ch].map((v) => v * DEG), yaxis,
                    name: `${CHANNEL_LABEL[ch]} – version ${r.version}${r.effects.length ? ` (+${r.effects.join(", ")})` : ""}`,
                    line: { color: st.color, width: st.width, dash: st.dash }, opacity: st.opacity,
                    hovertemplate: `t %{x:.3f} s<br>%{y:.3f} deg<extra>version ${r.version}</extra>`,
                    meta: { channel: ch, source: "version", version: r.version, pulse: r.pulse } });
    });
  });
  draw(plot, traces, layout({
    title: { text: `${log.name}: measured against every version of ${label()} (each with the pulse its comparison fitted)`, font: { size: 13 } },
    xaxis: axis("Time [s]", { anchor: "y2" }),
    yaxis: axis("δ steer [deg]", { domain: [0.53, 1], anchor: "x" }),
    yaxis2: axis(`${second === "tilt_lever_angle" ? "φl tilting lever" : "φ roll"} [deg]`, { domain: [0, 0.47], anchor: "x" }),
    legend: { orientation: "h", x: 0, y: -0.12 }, margin: { l: 64, r: 16, t: 34, b: 90 },
  }), "time-history-versions");
  const fitted = runs.filter((r) => r.pulse).length;
  message(box, "info", `${runs.length} versions overlaid on ${log.name}; ${fitted} of them with the pulse fitted by their comparison`
    + (fitted < runs.length ? " (the others with the pulse of the form)." : "."));
  $("#th-csv").disabled = false;
}

function render(sim, log) {
  const second = "tilt_lever_angle" in sim.outputs ? "tilt_lever_angle" : "roll_angle";
  const channels = ["steer_angle", second];
  const traces = [{
    type: "scatter", mode: "lines", x: sim.time_s, y: sim.steer_torque_Nm, name: "steering torque (model input)",
    xaxis: "x", yaxis: "y3", line: { color: "#555", width: 1.2 }, hovertemplate: "t %{x:.3f} s<br>%{y:.2f} N m<extra></extra>",
  }];
  channels.forEach((ch, i) => {
    const axisName = i === 0 ? "y" : "y2";
    traces.push({
      type: "scatter", mode: "lines", x: sim.time_s, y: sim.outputs[ch].map((v) => v * DEG), yaxis: axisName,
      name: `${CHANNEL_LABEL[ch]} – model (${sim.method})`, line: { color: CHANNEL_COLOURS[ch], width: 1.6 },
      hovertemplate: `t %{x:.3f} s<br>%{y:.3f} deg<extra>${ch} model</extra>`, meta: { channel: ch, source: "model" },
    });
    if (log && log.data && log.data.channels[ch]) {
      traces.push({
        type: "scattergl", mode: "lines", x: log.data.time_s, y: log.data.channels[ch].map((v) => v * DEG), yaxis: axisName,
        name: `${CHANNEL_LABEL[ch]} – measured (${log.name})`, line: { color: MEASURED, width: 0.8 }, opacity: 0.75,
        hovertemplate: `t %{x:.3f} s<br>%{y:.3f} deg<extra>${ch} measured</extra>`, meta: { channel: ch, source: "measured" },
      });
    }
  });
  const lay = layout({
    title: { text: `Steering impulse – ${label()} at ${fmt(sim.speed_kmh, 4)} km/h${log ? ` vs ${log.name}` : ""}`, font: { size: 13 } },
    xaxis: axis("Time [s]", { anchor: "y2" }),
    yaxis3: axis("Torque [N m]", { domain: [0.8, 1], anchor: "x" }),
    yaxis: axis("δ steer [deg]", { domain: [0.42, 0.76], anchor: "x" }),
    yaxis2: axis(`${second === "tilt_lever_angle" ? "φl tilting lever" : "φ roll"} [deg]`, { domain: [0, 0.38], anchor: "x" }),
    legend: { orientation: "h", x: 0, y: -0.12 },
    margin: { l: 64, r: 16, t: 34, b: 80 },
  });
  draw(plot, traces, lay, "time-history");
  message(box, sim.terminated ? "warn" : "", ...(sim.terminated ? [`Stopped at ${sim.termination_time_s} s: ${sim.termination_reason}`] : []));
  $("#th-csv").disabled = false;
}

async function run() {
  clearErrors(formNode);
  message(box, "");
  const bar = progressBar($("#th-progress"));
  try {
    if ($("#th-versions").checked) {
      if (!storedId()) throw new Error("Version against version needs a stored vehicle (choose one, or load a study).");
      if (!$("#th-log").value) {
        // the first log of the vehicle
        const own = await listLogs({ vehicle_id: storedId() });
        if (!own.length) throw new Error("This vehicle has no logs to overlay.");
        $("#th-log").value = String(own[0].id);
      }
      $("#th-align").checked = true;
    }
    const log = await align();
    const body = request();
    const k = key();
    if ($("#th-versions").checked) {
      bar.start("versions");
      const runs = await versionRuns(log, body, bar);
      last = { sim: runs[runs.length - 1].sim, log, runs };
      drawnKey = k;
      renderVersions(runs, log);
      return;
    }
    const sim = await post("/simulations/steer-impulse", body, { progress: (f, s) => bar.update(f, s) });
    last = { sim, log };
    drawnKey = k;
    render(sim, log);
  } catch (err) {
    if (err instanceof ApiError && err.status === 422) {
      const own = err.items.filter((i) => (i.loc || [])[1] !== "parameters");
      // a torque error is at ["torque", "<type>", field]: drop the union's tag
      const left = placeErrors(formNode, own, { normalize: (loc) => (loc[0] === "torque" && loc.length > 2 ? [loc[0], ...loc.slice(2)] : loc) });
      const lines = [];
      if (showParameterErrors(err)) lines.push("The vehicle's parameters were rejected: see the Vehicle view.");
      if (left.length) lines.push(ApiError.text(422, left));
      else if (own.length) lines.push("See the marked fields.");
      message(box, "error", lines.join("\n"));
    } else {
      message(box, "error", err.message);
    }
  } finally {
    bar.done();
  }
}

function csv() {
  const { sim, log, runs } = last;
  const rows = [];
  for (const r of runs || []) {
    for (const [ch, ys] of Object.entries(r.sim.outputs)) {
      const deg = r.sim.units[ch] === "rad";
      ys.forEach((y, k) => rows.push([`model version ${r.version}`, ch, r.sim.time_s[k], deg ? y * DEG : y, deg ? "deg" : r.sim.units[ch]]));
    }
  }
  for (const [ch, ys] of Object.entries(sim.outputs)) {
    const deg = sim.units[ch] === "rad";
    ys.forEach((y, k) => rows.push(["model", ch, sim.time_s[k], deg ? y * DEG : y, deg ? "deg" : sim.units[ch]]));
  }
  sim.steer_torque_Nm.forEach((y, k) => rows.push(["model", "steer_torque", sim.time_s[k], y, "N m"]));
  if (log && log.data) {
    for (const [ch, ys] of Object.entries(log.data.channels)) {
      const deg = (log.data.units || {})[ch] === "rad";
      ys.forEach((y, k) => rows.push([`measured ${log.name}`, ch, log.data.time_s[k], deg ? y * DEG : y, deg ? "deg" : (log.data.units || {})[ch]]));
    }
  }
  download("time-history.csv", toCsv(["source", "channel", "time_s", "value", "unit"], rows));
}

export default {
  id: "time-histories",
  init() {
    formNode.addEventListener("submit", (e) => { e.preventDefault(); run(); });
    $("#th-align").closest("label").after(el("label", { class: "check", title: "A stored vehicle: the log against the simulation of each of its versions" },
      el("input", { type: "checkbox", id: "th-versions" }), " every version of this vehicle"));
    $("#th-versions").addEventListener("change", () => run());
    $("#th-csv").addEventListener("click", csv);
    $("#th-log").addEventListener("change", () => run());
    logsBus.addEventListener("logs", () => refreshLogs().catch(() => {}));
    refreshLogs().catch(() => {});
  },
  async show() {
    await refreshLogs().catch(() => {});
    if (state.selection && drawnKey !== key()) return run();
    return null;
  },
};
