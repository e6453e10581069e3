// Log upload by drag and drop, with a preview of the file's channels BEFORE it is stored.
//
// A CSV is read in the browser (header lines `# key: value`, `,` or `;` separated columns, the units of the
// column names) and plotted in degrees. The hit and the free-decay window drawn on the preview are an
// estimate made here (marked "estimate"); once the file is stored, the server's own detection
// (LogSummary.impulse, free_decay_window_s) replaces it on the same plot ("detected"). A .mat file is
// binary: its preview is the stored log's. The service reads the file again on upload and is the judge
// of what is valid (its 422 messages name the line and column).

import { $, DEG, el, fmt, message, table } from "../ui.js";
import { CHANNEL_COLOURS, axis, clear, draw, layout } from "../plots.js";
import { CHANNEL_LABEL } from "./logdata.js";

/** Rows read for the preview (the plot is thinned to about PREVIEW_POINTS points per channel). */
export const PREVIEW_ROWS = 200_000;
const PREVIEW_POINTS = 4000;
const UNITS = { rad: 1, deg: 1 / DEG, Nm: 1 };

/** A CSV log as text -> {header: {key: value}, columns: [{name, signal, unit}], time_s, series: {signal: [...SI]},
 *  truncated}; throws Error naming the line for what the preview cannot read. */
export function parseCsvLog(text, maxRows = PREVIEW_ROWS) {
  const lines = text.split(/\r?\n/);
  const header = {};
  let i = 0;
  for (; i < lines.length; i++) {
    const line = lines[i].trim();
    if (line === "") continue;
    if (!line.startsWith("#")) break;
    const m = /^#\s*([A-Za-z_][\w]*)\s*:\s*(.*)$/.exec(line);
    if (m) header[m[1]] = m[2].trim();
  }
  if (i >= lines.length) throw new Error("no column header line");
  const sep = lines[i].includes(";") && !lines[i].includes(",") ? ";" : ",";
  const names = lines[i].split(sep).map((s) => s.trim());
  const timeCol = names.indexOf("time_s");
  if (timeCol < 0) throw new Error(`line ${i + 1}: no time_s column (columns: ${names.join(", ")})`);
  const columns = names.map((name) => {
    const m = /^(.*)_(rad|deg|Nm)$/.exec(name);
    return m ? { name, signal: m[1] === "steer_torque" ? "steer_torque" : m[1], unit: m[2] } : { name, signal: name, unit: name === "time_s" ? "s" : "" };
  });
  const time = [];
  const series = Object.fromEntries(columns.filter((c, k) => k !== timeCol).map((c) => [c.signal, []]));
  let truncated = false;
  for (let r = i + 1; r < lines.length; r++) {
    const line = lines[r].trim();
    if (!line || line.startsWith("#")) continue;
    if (time.length >= maxRows) { truncated = true; break; }
    const cells = line.split(sep);
    const t = Number(cells[timeCol]);
    if (!Number.isFinite(t)) throw new Error(`line ${r + 1}: time_s is not a number (${cells[timeCol]})`);
    time.push(t);
    columns.forEach((c, k) => {
      if (k === timeCol) return;
      const x = Number(cells[k]);
      series[c.signal].push(Number.isFinite(x) ? x * (UNITS[c.unit] ?? 1) : NaN);
    });
  }
  if (time.length < 2) throw new Error("fewer than two samples");
  return { header, columns, time_s: time, series, truncated };
}

/** Centred moving average over n samples (shorter at the ends); NaN samples count as 0. */
function movingAverage(x, n) {
  const h = Math.floor(n / 2);
  const c = [0];
  for (const v of x) c.push(c[c.length - 1] + (Number.isFinite(v) ? v : 0));
  return x.map((_, k) => {
    const a = Math.max(0, k - h);
    const b = Math.min(x.length, k + h + 1);
    return (c[b] - c[a]) / (b - a);
  });
}

/** An estimate of the hit and of the free-decay window from the preview's samples (the stored log's summary,
 *  made by the service, replaces it): the hit where the torque first exceeds 10 % of its peak, else where the
 *  steer rate (11 ms moving average) starts the first lobe above half its largest value; the window from 5 ms
 *  after the steer angle's first extremum that follows, to the end of the record. */
export function estimateHit(p) {
  const t = p.time_s;
  const dt = (t[t.length - 1] - t[0]) / (t.length - 1);
  const torque = p.series.steer_torque;
  let k0 = -1;
  let source = "";
  if (torque && torque.some((x) => x !== 0)) {
    const peak = Math.max(...torque.map(Math.abs).filter(Number.isFinite));
    k0 = torque.findIndex((x) => Math.abs(x) > 0.1 * peak);
    source = "steer_torque";
  }
  const delta = p.series.steer_angle;
  if (!delta) return null;
  if (k0 < 0) {
    const rate = movingAverage(delta.map((x, k) => (k === 0 ? 0 : (x - delta[k - 1]) / dt)), Math.max(3, Math.round(0.011 / dt)));
    const peak = Math.max(...rate.map(Math.abs));
    const k1 = rate.findIndex((x) => Math.abs(x) > 0.5 * peak);
    if (k1 < 0) return null;
    k0 = k1;
    while (k0 > 0 && Math.abs(rate[k0 - 1]) > 0.1 * peak && Math.sign(rate[k0 - 1]) === Math.sign(rate[k1])) k0--;
    source = "steer rate";
  }
  let k = k0 + 1;
  while (k < delta.length - 1 && !((delta[k] - delta[k - 1]) * (delta[k + 1] - delta[k]) <= 0 && Math.abs(delta[k] - delta[k0]) > 0)) k++;
  const start = Math.min(t[t.length - 1], t[k] + 0.005);
  return { hit_s: t[k0], window: [start, t[t.length - 1]], source };
}

function thin(n) {
  const step = Math.max(1, Math.floor(n / PREVIEW_POINTS));
  return (arr) => arr.filter((_, k) => k % step === 0);
}

/** Draw the preview: the angle channels in degrees (and the torque), the hit and the window. */
export function drawPreview(node, p, marks, title) {
  const th = thin(p.time_s.length);
  const x = th(p.time_s);
  const traces = [];
  for (const [sig, ys] of Object.entries(p.series)) {
    const isTorque = sig === "steer_torque";
    traces.push({ type: "scattergl", mode: "lines", x, y: th(ys).map((v) => (isTorque ? v : v * DEG)), yaxis: isTorque ? "y2" : "y",
                  name: isTorque ? "steering torque [N m]" : `${CHANNEL_LABEL[sig] || sig} [deg]`,
                  line: { width: 1, color: CHANNEL_COLOURS[sig] || (isTorque ? "#555" : undefined) }, meta: { channel: sig } });
  }
  const shapes = [];
  const annotations = [];
  const detected = marks.some((m) => m.kind === "detected");
  for (const m of marks) {
    if (m.window) {
      shapes.push({ type: "rect", xref: "x", yref: "paper", x0: m.window[0], x1: m.window[1], y0: 0, y1: 1, layer: "below",
                    fillcolor: m.kind === "detected" ? "#2c9f2c" : "#9aa6b2", opacity: 0.12, line: { width: 0 } });
    }
    if (m.hit_s !== null && m.hit_s !== undefined) {
      shapes.push({ type: "line", xref: "x", yref: "paper", x0: m.hit_s, x1: m.hit_s, y0: 0, y1: 1,
                    line: { color: m.kind === "detected" ? "#b3261e" : "#888", width: 1.5, dash: m.kind === "detected" ? "solid" : "dot" } });
      if (detected && m.kind !== "detected") continue;  // one label: the service's
      annotations.push({ xref: "x", yref: "paper", x: m.hit_s, y: 1, yanchor: "bottom", showarrow: false, font: { size: 10 },
                         text: `${m.kind === "detected" ? "hit (detected)" : "hit (estimate)"} ${fmt(m.hit_s, 4)} s` });
    }
  }
  const hasTorque = "steer_torque" in p.series;
  draw(node, traces, layout({
    title: { text: title, font: { size: 12 } }, shapes, annotations, legend: { orientation: "h", x: 0, y: -0.2 },
    xaxis: axis("Time [s]"), yaxis: axis("Angle [deg]", hasTorque ? { domain: [0, 0.7] } : {}),
    ...(hasTorque ? { yaxis2: axis("Torque [N m]", { domain: [0.75, 1] }) } : {}),
    margin: { l: 60, r: 16, t: 34, b: 70 },
    meta: { marks },
  }), "log-preview");
}

/** The channel table of the preview: column, signal, unit in the file, samples, range in degrees (or N m). */
export function channelTable(p) {
  return table(["column", "unit", "samples", "min", "max"], p.columns.filter((c) => c.name !== "time_s").map((c) => {
    const ys = p.series[c.signal].filter(Number.isFinite);
    const f = c.signal === "steer_torque" ? 1 : DEG;
    return [c.name, c.unit || "?", ys.length, Math.min(...ys) * f, Math.max(...ys) * f];
  }));
}

/** Install the drop zone on the upload form: a dropped or chosen file is previewed; `onFile(file, preview)`
 *  is told (preview null for .mat or an unreadable CSV, with `error`). */
export function installDropZone(form, fileInput, onFile) {
  const zone = el("div", { class: "dropzone", id: "log-drop", tabindex: "0", title: "Drop a CSV or .mat log here" },
    el("b", { text: "Drop a log file here" }), el("span", { class: "hint", text: " or choose one below; its channels are previewed before it is stored" }));
  form.prepend(zone);
  const take = async (file) => {
    if (!file) return;
    let preview = null;
    let error = null;
    if (/\.mat$/i.test(file.name)) {
      error = "a .mat file is binary: its channels are shown once it is stored";
    } else {
      try {
        preview = parseCsvLog(await file.text());
      } catch (err) {
        error = err.message;
      }
    }
    onFile(file, preview, error);
  };
  for (const ev of ["dragenter", "dragover"]) {
    zone.addEventListener(ev, (e) => { e.preventDefault(); zone.classList.add("over"); });
  }
  zone.addEventListener("dragleave", () => zone.classList.remove("over"));
  zone.addEventListener("drop", (e) => {
    e.preventDefault();
    zone.classList.remove("over");
    const files = e.dataTransfer && e.dataTransfer.files;
    if (!files || !files.length) return;
    fileInput.files = files;  // the form sends what was dropped
    take(files[0]);
  });
  fileInput.addEventListener("change", () => take(fileInput.files[0]));
}

export { clear, message };
