// Root locus (paper Figs 13-14): POST /analyses/root-locus for the vehicle and each overlay.

import { $, el, fmt, message, num, table } from "../ui.js";
import { SYMBOLS, DASHES, draw, modeColour, modeName, rootLocusLayout, rootLocusTraces } from "../plots.js";
import { sweepView } from "./sweep.js";

const plot = $("#rl-plot");
const box = $("#rl-msg");

function render(results) {
  const showNeutral = $("#rl-neutral").checked;
  const traces = [];
  results.forEach(({ spec, result }, i) => {
    const t = rootLocusTraces(result, { vehicle: spec.name, symbol: SYMBOLS[i % SYMBOLS.length], showNeutral,
                                        legendgroupSuffix: `#${i}` });
    for (const tr of t) tr.line.dash = DASHES[i % DASHES.length];
    traces.push(...t);
  });
  const lay = rootLocusLayout(`Root locus – ${results.map((r) => r.spec.name).join(" vs ")}  `
    + `(${fmt(results[0].result.speeds_kmh[0])}–${fmt(results[0].result.speeds_kmh.at(-1))} km/h)`, traces);
  const reMin = num($("#rl-remin"));
  if (reMin !== null) {
    const xmax = Math.max(0, ...traces.flatMap((t) => t.x.filter((x) => x !== null)));
    lay.xaxis.range = [reMin, xmax + 0.05 * (xmax - reMin)];
    lay.xaxis.title.text += "   (axis from " + reMin + "; blank 'Re axis from' shows all)";
  }
  draw(plot, traces, lay, "root-locus");
  const rows = [];
  for (const { spec, result } of results) {
    for (const c of result.critical_speeds) {
      rows.push([spec.name, el("span", {}, el("span", { class: "swatch", style: `background:${modeColour(c.label)}` }), modeName(c.label)),
                 c.speed_kmh, c.frequency_hz, c.direction]);
    }
  }
  $("#rl-critical").replaceChildren(rows.length ? table(["vehicle", "mode", "km/h", "f [Hz]", ""], rows)
    : el("p", { class: "hint", text: "No critical speed in this range." }));
  const untrusted = results[0].result.quasi_static_trusted.filter((t) => !t).length;
  message(box, untrusted ? "warn" : "", ...(untrusted
    ? [`Below about ${fmt(results[0].result.speeds_kmh[untrusted])} km/h the quasi-static tyre-lag expansion is not to be trusted (${untrusted} speed(s)).`]
    : []));
  $("#rl-csv").disabled = false;
}

export default sweepView({
  id: "root-locus", prefix: "rl", path: "/analyses/root-locus", trails: true, render,
  csv: {
    file: "root-locus.csv",
    header: ["vehicle", "model", "mode", "speed_kmh", "re_per_s", "im_per_s", "frequency_hz", "damping_ratio"],
    rows: (results) => results.flatMap(({ spec, result }) => result.modes.flatMap((m) => m.eigenvalues.map(
      (z, k) => [spec.name, result.model, m.label, result.speeds_kmh[k], z.re, z.im, m.frequency_hz[k],
                 m.damping_ratio[k]]))),
  },
});
