// Mode shapes at one speed (POST /analyses/mode-shapes): a phasor (compass) plot of each mode's coordinates,
// magnitude and phase relative to the steer angle δ (the API normalises every shape to δ = 1), and a small
// animated sketch of the vehicle seen from behind and from above moving in the chosen mode (plotly frames).
//
// The view builds its own markup (one <section> in <main>); the page only holds its nav entry.

import { ApiError, post } from "../api.js";
import { $, DEG, busy, clearErrors, el, fmt, message, num, placeErrors, table } from "../ui.js";
import { label, specBody, state, vehicleStamp } from "../state.js";
import { axis, clear, draw, layout, modeColour, modeName } from "../plots.js";
import { showParameterErrors } from "./vehicle.js";

/** Frames per period of the animation, and the time each is shown [ms]. */
export const FRAMES = 24;
const FRAME_MS = 70;
/** The largest angle of the animated sketch [rad] (the shape's scale is arbitrary; 12 degrees reads well). */
const SKETCH_ANGLE_RAD = 12 / DEG;
/** Sketch dimensions [m] when the parameter set has no a_m / b_m / h_m: not to scale, a drawing aid only. */
const SKETCH = { a_m: 0.7, b_m: 0.9, height_m: 1.2, front_wheel_m: 0.32 };
const Plotly = window.Plotly;
const COORDINATE_LABEL = { y: "y lateral", psi: "ψ yaw", phi: "φ roll", delta: "δ steer" };

let section = null;
let result = null;
let drawnKey = null;
let playing = false;

function markup() {
  section = el("section", { class: "view", id: "view-mode-shapes", dataset: { view: "mode-shapes" }, hidden: true },
    el("aside", { class: "controls" },
      el("h2", { text: "Mode shapes" }),
      el("p", { class: "hint", text: "Each mode's coordinates at one speed as phasors relative to the steer angle δ "
        + "(δ = 1 at phase 0): length = magnitude, angle = phase lead over δ. Rates and lag states are left out." }),
      el("form", { id: "ms-form", novalidate: true },
        el("label", { class: "field" }, "Speed [km/h] ", el("input", { id: "ms-speed", type: "number", step: "any", value: "60", dataset: { loc: "speed_kmh" } })),
        el("label", { class: "check" }, el("input", { type: "checkbox", id: "ms-neutral" }), " neutral (zero) modes"),
        el("div", { class: "buttons" }, el("button", { id: "ms-run", class: "primary", type: "submit", text: "Plot" }))),
      el("div", { id: "ms-msg", class: "msg", hidden: true }),
      el("h3", { text: "Modes" }),
      el("div", { id: "ms-modes", class: "tablewrap" }),
      el("fieldset", { class: "field" }, el("legend", { text: "Animation" }),
        el("label", { class: "field" }, "mode ", el("select", { id: "ms-anim-mode" })),
        el("div", { class: "buttons" }, el("button", { id: "ms-play", type: "button", text: "Pause" })),
        el("p", { class: "hint", text: "Seen from behind (roll φ, lateral y) and from above (yaw ψ, steer δ, y); "
          + "one period, damping left out, amplitude scaled to 12° for the largest angle; not to scale." }))),
    el("div", { class: "main ms" },
      el("div", { id: "ms-phasors", class: "plot phasors" }),
      el("div", { id: "ms-anim", class: "plot anim" })));
  $("main").append(section);
}

const box = () => $("#ms-msg");

function request() {
  return { ...specBody(), speed_kmh: num($("#ms-speed")) };
}

function key() {
  try { return JSON.stringify([vehicleStamp(), request(), $("#ms-neutral").checked]); } catch (err) { return null; }
}

/** The coordinates of a mode (no rates, no lag states): the states whose rate is also a state. */
function coordinates(mode, names) {
  const all = new Set(names);
  return mode.shape.filter((c) => all.has(`${c.state}_dot`));
}

function shown(r) {
  return r.modes.filter((m) => $("#ms-neutral").checked || !m.label.startsWith("neutral"));
}

function unitOf(stateName) {
  return stateName === "y" || stateName.endsWith("_z") || stateName === "z" ? "m/rad" : "rad/rad";
}

/** One polar subplot per mode: an arrow (line from the origin) per coordinate, lengths relative to the mode's
 *  largest coordinate (their units differ: m and rad per rad of steer; hover gives the magnitude). */
export function phasorFigure(r, modes) {
  const cols = Math.min(4, Math.max(1, modes.length));
  const rows = Math.ceil(modes.length / cols);
  const traces = [];
  // No title: the mode names and eigenvalues head each compass; the vehicle and speed are in the header.
  const lay = layout({ showlegend: false, margin: { l: 30, r: 30, t: 40, b: 10 },
                       meta: { vehicle: label(), speed_kmh: r.speed_kmh } });
  const palette = ["#1f6fb4", "#d62728", "#2c9f2c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf", "#7f7f7f"];
  modes.forEach((m, i) => {
    const polar = i === 0 ? "polar" : `polar${i + 1}`;
    const row = Math.floor(i / cols);
    const col = i % cols;
    const gap = 0.06;
    lay[polar] = {
      domain: { x: [col / cols + gap / 2, (col + 1) / cols - gap / 2], y: [1 - (row + 1) / rows + 0.02, 1 - row / rows - 0.16 / rows] },
      radialaxis: { range: [0, 1.05], showticklabels: false, ticks: "" },
      angularaxis: { direction: "counterclockwise", rotation: 0, tickfont: { size: 9 } },
    };
    const comps = coordinates(m, r.state_names);
    const biggest = Math.max(...comps.map((c) => c.magnitude), 1e-300);
    comps.forEach((c, k) => {
      traces.push({
        type: "scatterpolar", mode: "lines+markers", subplot: polar, r: [0, c.magnitude / biggest], theta: [0, c.phase_deg],
        line: { color: palette[k % palette.length], width: c.state === "delta" ? 3 : 2 },
        marker: { size: [0, 7], color: palette[k % palette.length] },
        name: `${modeName(m.label)}: ${c.state}`,
        hovertemplate: `<b>${COORDINATE_LABEL[c.state] || c.state}</b><br>${fmt(c.magnitude, 4)} ${unitOf(c.state)}<br>`
          + `phase ${fmt(c.phase_deg, 4)}°<extra>${modeName(m.label)}</extra>`,
        meta: { mode: m.label, state: c.state, magnitude: c.magnitude, phase_deg: c.phase_deg },
      });
      traces.push({ type: "scatterpolar", mode: "text", subplot: polar, r: [Math.min(1.0, c.magnitude / biggest + 0.08)],
                    theta: [c.phase_deg], text: [c.state], textfont: { size: 10, color: palette[k % palette.length] },
                    hoverinfo: "skip", showlegend: false });
    });
    lay.annotations = [...(lay.annotations || []), {
      xref: "paper", yref: "paper", x: (col + 0.5) / cols, y: 1 - row / rows, yanchor: "bottom", showarrow: false,
      text: `<b style="color:${modeColour(m.label)}">${modeName(m.label)}</b><br>${m.frequency_hz > 0 ? `${fmt(m.frequency_hz, 3)} Hz, ` : "real, "}`
        + `Re ${fmt(m.eigenvalue.re, 3)} 1/s`, font: { size: 11 } }];
  });
  return { traces, layout: lay };
}

/** The value of every coordinate at phase `t` (0..1 of the animation): Re(A e^{i 2π t}) for an oscillatory
 *  mode, A cos(2π t) for a real one (its shape only), scaled so that the largest angle is SKETCH_ANGLE_RAD. */
export function motion(mode, names, t) {
  const comps = coordinates(mode, names);
  const angles = comps.filter((c) => unitOf(c.state) === "rad/rad");
  const biggestAngle = Math.max(0, ...angles.map((c) => c.magnitude));
  // a mode without angles (a neutral lateral drift): 0.3 m for its largest displacement instead
  const scale = biggestAngle > 1e-12 ? SKETCH_ANGLE_RAD / biggestAngle
    : 0.3 / Math.max(1e-300, ...comps.map((c) => c.magnitude));
  const osc = Math.abs(mode.eigenvalue.im) > 1e-9;
  const out = {};
  for (const c of comps) {
    const phase = osc ? 2 * Math.PI * t : 0;
    const amp = osc ? 1 : Math.cos(2 * Math.PI * t);
    out[c.state] = scale * amp * (c.re * Math.cos(phase) - c.im * Math.sin(phase));
  }
  return out;
}

/** The sketch at one instant: rear view (x: lateral, screen right = vehicle's right; y: height) and top view
 *  (x: lateral, y: forward). ISO axes: y left, roll positive leaning right, yaw and steer positive to the left. */
export function sketch(q, dims) {
  const y = q.y || 0, phi = q.phi || 0, psi = q.psi || 0, delta = q.delta || 0;
  const H = dims.height_m;
  const rear = { x: [-y, -y + H * Math.sin(phi)], y: [0, H * Math.cos(phi)] };
  const ground = { x: [-y - 0.35, -y + 0.35], y: [0, 0] };
  const xr = -dims.b_m * Math.cos(psi), yr = y - dims.b_m * Math.sin(psi);
  const xf = dims.a_m * Math.cos(psi), yf = y + dims.a_m * Math.sin(psi);
  const w = dims.front_wheel_m / 2;
  const top = { x: [-yr, -yf], y: [xr, xf] };
  const wheel = { x: [-(yf - w * Math.sin(psi + delta)), -(yf + w * Math.sin(psi + delta))],
                  y: [xf - w * Math.cos(psi + delta), xf + w * Math.cos(psi + delta)] };
  return [ground, rear, { x: [rear.x[1]], y: [rear.y[1]] }, top, wheel];
}

function dims() {
  const p = state.base || {};
  return { ...SKETCH, a_m: p.a_m || SKETCH.a_m, b_m: p.b_m || SKETCH.b_m,
           height_m: p.h_m ? 2 * p.h_m : SKETCH.height_m };
}

function animate() {
  const node = $("#ms-anim");
  const m = result && result.modes.find((x) => x.label === $("#ms-anim-mode").value);
  if (!m) { clear(node); return; }
  const d = dims();
  const at = (t) => sketch(motion(m, result.state_names, t), d);
  const first = at(0);
  const colour = modeColour(m.label);
  const styles = [
    { xaxis: "x", yaxis: "y", line: { color: "#999", width: 2 }, mode: "lines", name: "ground" },
    { xaxis: "x", yaxis: "y", line: { color: colour, width: 5 }, mode: "lines", name: "body and rider (from behind)" },
    { xaxis: "x", yaxis: "y", marker: { color: colour, size: 16 }, mode: "markers", name: "rider" },
    { xaxis: "x2", yaxis: "y2", line: { color: colour, width: 5 }, mode: "lines", name: "vehicle (from above)" },
    { xaxis: "x2", yaxis: "y2", line: { color: "#111", width: 7 }, mode: "lines", name: "front wheel" },
  ];
  const traces = first.map((g, i) => ({ type: "scatter", x: g.x, y: g.y, hoverinfo: "skip", ...styles[i] }));
  const frames = Array.from({ length: FRAMES }, (_, k) => ({
    name: String(k), data: at(k / FRAMES).map((g) => ({ x: g.x, y: g.y })), traces: traces.map((_, i) => i) }));
  const span = Math.max(d.a_m, d.b_m) * 1.25;
  const lay = layout({
    title: { text: `${modeName(m.label)} at ${fmt(result.speed_kmh, 4)} km/h (${m.frequency_hz > 0 ? `${fmt(m.frequency_hz, 3)} Hz` : "real mode: its shape"})`, font: { size: 13 } },
    showlegend: false, margin: { l: 40, r: 10, t: 40, b: 40 },
    xaxis: axis("from behind: lateral [m], right →", { domain: [0, 0.45], range: [-0.9, 0.9], constrain: "domain" }),
    yaxis: axis("height [m]", { range: [-0.1, d.height_m * 1.15], scaleanchor: "x", constrain: "domain" }),
    xaxis2: axis("from above: lateral [m], right →", { domain: [0.55, 1], range: [-span, span], constrain: "domain" }),
    yaxis2: axis("forward [m]", { anchor: "x2", range: [-span, span], scaleanchor: "x2", constrain: "domain" }),
  });
  draw(node, traces, lay, "mode-shape-animation").then(() => Plotly.addFrames(node, frames)).then(() => {
    node.dataset.frames = String(FRAMES);
    node.dataset.mode = m.label;
    if (!node.dataset.listening) {
      node.dataset.listening = "1";
      node.on("plotly_animatingframe", (e) => { node.dataset.frame = e.name; });
      node.on("plotly_animated", () => { if (playing && !section.hidden) loop(); });
    }
    playing = true;
    $("#ms-play").textContent = "Pause";
    loop();
  });
}

function loop() {
  const node = $("#ms-anim");
  // An animation interrupted by the next one (pause, another mode) rejects: that is not an error.
  Promise.resolve(Plotly.animate(node, null, { frame: { duration: FRAME_MS, redraw: false }, transition: { duration: 0 },
                                               mode: "immediate" })).catch(() => {});
}

function modesTable(r) {
  return table(["mode", "f [Hz]", "Re [1/s]", "ζ"], shown(r).map((m) => ({
    attrs: { title: m.label }, cells: [el("span", {}, el("span", { class: "swatch", style: `background:${modeColour(m.label)}` }), modeName(m.label)),
      m.frequency_hz, m.eigenvalue.re, m.damping_ratio] })));
}

async function run() {
  clearErrors(section);
  message(box(), "");
  try {
    const k = key();
    const r = await post("/analyses/mode-shapes", request());
    result = r;
    drawnKey = k;
    const modes = shown(r);
    const fig = phasorFigure(r, modes);
    draw($("#ms-phasors"), fig.traces, fig.layout, "mode-shapes");
    $("#ms-modes").replaceChildren(modesTable(r));
    const sel = $("#ms-anim-mode");
    const keep = sel.value;
    const osc = modes.filter((m) => m.frequency_hz > 0);
    sel.replaceChildren(...modes.map((m) => el("option", { value: m.label, text: modeName(m.label) })));
    sel.value = modes.some((m) => m.label === keep) ? keep : (osc[0] || modes[0] || {}).label || "";
    animate();
  } catch (err) {
    if (err instanceof ApiError && err.status === 422) {
      const own = err.items.filter((i) => (i.loc || [])[1] !== "parameters");
      const left = placeErrors($("#ms-form"), own);
      const lines = [];
      if (showParameterErrors(err)) lines.push("The vehicle's parameters were rejected: see the Vehicle view.");
      if (left.length) lines.push(ApiError.text(422, left));
      else if (own.length) lines.push("See the marked fields.");
      message(box(), "error", lines.join("\n"));
    } else {
      message(box(), "error", err.message);
    }
  }
}

export default {
  id: "mode-shapes",
  init() {
    markup();
    $("#ms-form").addEventListener("submit", (e) => { e.preventDefault(); busy($("#ms-run"), run); });
    $("#ms-neutral").addEventListener("change", () => run());
    $("#ms-anim-mode").addEventListener("change", animate);
    $("#ms-play").addEventListener("click", () => {
      playing = !playing;
      $("#ms-play").textContent = playing ? "Pause" : "Play";
      if (playing) loop();
      else Promise.resolve(Plotly.animate($("#ms-anim"), [], { mode: "next" })).catch(() => {});
    });
  },
  async show() {
    if (state.selection && drawnKey !== key()) return run();
    if (result && !playing) return null;
    if (result) loop();
    return null;
  },
};
