// Decay rate vs speed (paper Fig. 16): POST /analyses/decay-rate; critical speeds marked, the speed
// bands where every (non-neutral) mode is stable shaded.

import { $, el, fmt, num, table } from "../ui.js";
import { DASHES, axis, draw, isNeutral, layout, modeColour, modeName } from "../plots.js";
import { sweepView } from "./sweep.js";

const plot = $("#dr-plot");

function interp(xs, ys, x) {
  if (x <= xs[0]) return ys[0];
  for (let k = 1; k < xs.length; k++) {
    if (x <= xs[k]) return ys[k - 1] + (ys[k] - ys[k - 1]) * (x - xs[k - 1]) / (xs[k] - xs[k - 1]);
  }
  return ys[ys.length - 1];
}

/** [{from, to, stable}] between the ends of the sweep and its critical speeds. */
export function stabilityBands(result) {
  const v = result.speeds_kmh;
  const modes = result.modes.filter((m) => !isNeutral(m.label));
  const cuts = [...new Set([v[0], ...result.critical_speeds.map((c) => c.speed_kmh).filter((s) => s > v[0] && s < v.at(-1)), v.at(-1)])]
    .sort((a, b) => a - b);
  const bands = [];
  for (let i = 0; i + 1 < cuts.length; i++) {
    const mid = (cuts[i] + cuts[i + 1]) / 2;
    const worst = Math.max(...modes.map((m) => interp(v, m.real_part_per_s, mid)));
    const stable = worst < 0;
    const prev = bands.at(-1);
    if (prev && prev.stable === stable) prev.to = cuts[i + 1];
    else bands.push({ from: cuts[i], to: cuts[i + 1], stable });
  }
  return bands;
}

function reRange(traces) {
  const reMin = num($("#dr-remin"));
  if (reMin === null) return {};
  const ymax = Math.max(0, ...traces.flatMap((t) => t.y));
  return { range: [reMin, ymax + 0.05 * (ymax - reMin)] };
}

function render(results) {
  const showNeutral = $("#dr-neutral").checked;
  const traces = [];
  results.forEach(({ spec, result }, i) => {
    for (const m of result.modes) {
      if (!showNeutral && isNeutral(m.label)) continue;
      traces.push({
        type: "scatter", mode: "lines+markers", x: result.speeds_kmh, y: m.real_part_per_s,
        name: `${modeName(m.label)} – ${spec.name}`, legendgroup: `${m.label}#${i}`,
        line: { color: modeColour(m.label), dash: DASHES[i % DASHES.length], width: 1.6 },
        marker: { size: 4, color: modeColour(m.label) },
        customdata: result.speeds_kmh.map(() => [modeName(m.label), spec.name]),
        hovertemplate: "%{customdata[1]}<br><b>%{customdata[0]}</b> at %{x:.1f} km/h<br>Re %{y:.3f} 1/s<extra></extra>",
        meta: { mode: m.label, vehicle: spec.name },
      });
    }
  });
  const primary = results[0].result;
  const bands = stabilityBands(primary);
  const shapes = bands.filter((b) => b.stable).map((b) => ({
    type: "rect", xref: "x", yref: "paper", x0: b.from, x1: b.to, y0: 0, y1: 1, fillcolor: "#2c9f2c", opacity: 0.12,
    line: { width: 0 }, layer: "below" }));
  const annotations = [];
  primary.critical_speeds.forEach((c, k) => {
    shapes.push({ type: "line", xref: "x", yref: "paper", x0: c.speed_kmh, x1: c.speed_kmh, y0: 0, y1: 1,
                  line: { color: modeColour(c.label), dash: "dot", width: 1.5 } });
    annotations.push({ x: c.speed_kmh, y: 1, xref: "x", yref: "paper", yanchor: "bottom", showarrow: false,
                       yshift: 2 + 12 * (k % 2), font: { size: 11, color: modeColour(c.label) },
                       text: `${modeName(c.label)} ${fmt(c.speed_kmh, 4)} km/h` });
  });
  shapes.push({ type: "line", xref: "paper", yref: "y", x0: 0, x1: 1, y0: 0, y1: 0, line: { color: "#444", width: 1 } });
  const lay = layout({
    title: { text: `Decay rate vs speed – ${results.map((r) => r.spec.name).join(" vs ")}`, font: { size: 13 }, y: 0.985 },
    margin: { l: 64, r: 16, t: 56, b: 48 },
    xaxis: axis("Speed [km/h]"),
    yaxis: axis("Real part Re(λ) [1/s]  (> 0 unstable)", reRange(traces)),
    shapes, annotations,
  });
  draw(plot, traces, lay, "decay-rate");
  const rows = [];
  for (const { spec, result } of results) {
    for (const c of result.critical_speeds) {
      rows.push([spec.name, el("span", {}, el("span", { class: "swatch", style: `background:${modeColour(c.label)}` }), modeName(c.label)),
                 c.speed_kmh, c.direction]);
    }
  }
  const bandText = bands.map((b) => `${fmt(b.from, 4)}–${fmt(b.to, 4)} km/h ${b.stable ? "stable" : "unstable"}`).join("; ");
  $("#dr-critical").replaceChildren(
    rows.length ? table(["vehicle", "mode", "km/h", ""], rows) : el("p", { class: "hint", text: "No critical speed in this range." }),
    el("p", { class: "summary", id: "dr-bands" }, el("b", { text: `${results[0].spec.name}: ` }), bandText,
       bands.some((b) => b.stable) ? "" : " (no speed with every mode stable)"));
  $("#dr-csv").disabled = false;
}

export default sweepView({
  id: "decay-rate", prefix: "dr", path: "/analyses/decay-rate", trails: false, render,
  csv: {
    file: "decay-rate.csv",
    header: ["vehicle", "model", "mode", "speed_kmh", "real_part_per_s"],
    rows: (results) => results.flatMap(({ spec, result }) => result.modes.flatMap((m) => m.real_part_per_s.map(
      (re, k) => [spec.name, result.model, m.label, result.speeds_kmh[k], re]))),
  },
});
