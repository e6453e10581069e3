// Time histories (paper Figs 11-12): POST /simulations/steer-impulse; a stored log overlaid.

import { ApiError, post } from "../api.js";
import { $, DEG, clearErrors, download, message, num, placeErrors, progressBar, toCsv } from "../ui.js";
import { label, specBody, state, vehicleStamp } from "../state.js";
import { CHANNEL_COLOURS, MEASURED, axis, draw, layout } from "../plots.js";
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
    torque: { type: $("#th-shape").value, peak_nm: num($("#th-peak")), duration_s: num($("#th-pulse")), start_s: num($("#th-start")) ?? 0 },
    duration_s: num($("#th-duration")), pre_trigger_s: num($("#th-pre")) ?? 0, sample_rate_hz: num($("#th-rate")),
    method: $("#th-method").value,
  };
}

function key() {
  try {
    return JSON.stringify([vehicleStamp(), request(), $("#th-log").value, $("#th-align").checked]);
  } catch (err) {
    return null;
  }
}

function render(sim, log) {
  const second = "tilt_lever_angle" in sim.outputs ? "tilt_lever_angle" : "roll_angle";
  const channels = ["steer_angle", second];
  const traces = [{
    type: "scatter", mode: "lines", x: sim.time_s, y: sim.steer_torque_nm, name: "steering torque (model input)",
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
    title: { text: `Steering impulse – ${label()} at ${sim.speed_kmh} km/h${log ? ` vs ${log.name}` : ""}`, font: { size: 13 } },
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
    const log = await align();
    const body = request();
    const k = key();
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
  const { sim, log } = last;
  const rows = [];
  for (const [ch, ys] of Object.entries(sim.outputs)) {
    const deg = sim.units[ch] === "rad";
    ys.forEach((y, k) => rows.push(["model", ch, sim.time_s[k], deg ? y * DEG : y, deg ? "deg" : sim.units[ch]]));
  }
  sim.steer_torque_nm.forEach((y, k) => rows.push(["model", "steer_torque", sim.time_s[k], y, "N m"]));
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
