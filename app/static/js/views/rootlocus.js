// Root locus (paper Figs 13-14): POST /analyses/root-locus for the vehicle and each overlay.

import { $, clearErrors, download, el, fmt, message, num, table, toCsv } from "../ui.js";
import { bus, state, vehicleStamp } from "../state.js";
import { SYMBOLS, DASHES, draw, modeColour, modeName, rootLocusLayout, rootLocusTraces } from "../plots.js";
import { fillOverlays, runSweeps, speedRange, sweepError, sweepSpecs } from "./sweep.js";

const plot = $("#rl-plot");
const formNode = $("#rl-form");
const box = $("#rl-msg");
let last = null;      // {key, results}
let drawnKey = null;

function key() {
  try {
    return JSON.stringify([vehicleStamp(), sweepSpecs($("#rl-overlays"), $("#rl-trails")).map((s) => s.body), speedRange("rl")]);
  } catch (err) {
    return null;
  }
}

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

async function run() {
  clearErrors(formNode);
  message(box, "");
  let specs;
  try {
    specs = sweepSpecs($("#rl-overlays"), $("#rl-trails"));
  } catch (err) {
    message(box, "error", err.message);
    return;
  }
  const k = key();
  try {
    const results = await runSweeps("/analyses/root-locus", specs, speedRange("rl"), $("#rl-progress"));
    last = { key: k, results };
    drawnKey = k;
    render(results);
  } catch (err) {
    sweepError(err, formNode, box);
  }
}

function csv() {
  const header = ["vehicle", "model", "mode", "speed_kmh", "re_per_s", "im_per_s", "frequency_hz", "damping_ratio"];
  const rows = [];
  for (const { spec, result } of last.results) {
    for (const m of result.modes) {
      m.eigenvalues.forEach((z, k) => rows.push([spec.name, result.model, m.label, result.speeds_kmh[k], z.re, z.im,
                                                 m.frequency_hz[k], m.damping_ratio[k]]));
    }
  }
  download("root-locus.csv", toCsv(header, rows));
}

export default {
  id: "root-locus",
  init() {
    formNode.addEventListener("submit", (e) => { e.preventDefault(); run(); });
    $("#rl-neutral").addEventListener("change", () => last && render(last.results));
    $("#rl-remin").addEventListener("change", () => last && render(last.results));
    $("#rl-csv").addEventListener("click", csv);
    const refill = () => fillOverlays($("#rl-overlays"));
    bus.addEventListener("catalog", refill);
    bus.addEventListener("vehicle", refill);
    refill();
  },
  show() {
    if (state.selection && drawnKey !== key()) return run();
    return null;
  },
};
