// Shared by the root-locus and decay-rate views: speed range, overlays, running one sweep per vehicle.

import { ApiError, post } from "../api.js";
import { $, clearErrors, download, el, message, num, numberList, placeErrors, progressBar, toCsv } from "../ui.js";
import { bus, label, nameOf, selectionValue, specBody, state, vehicleStamp } from "../state.js";
import { showParameterErrors } from "./vehicle.js";

export function speedRange(prefix) {
  return { start: num($(`#${prefix}-start`)), stop: num($(`#${prefix}-stop`)), step: num($(`#${prefix}-step`)) };
}

/** Fill a checklist with every preset and stored vehicle but the current one, keeping ticks. */
export function fillOverlays(node) {
  const ticked = new Set(Array.from(node.querySelectorAll("input:checked")).map((i) => i.value));
  const current = selectionValue(state.selection);
  const values = [...state.presets.map((p) => `preset:${p.name}`), ...state.vehicles.map((v) => `vehicle:${v.id}`)]
    .filter((v) => v !== current);
  node.replaceChildren(...values.map((v) => el("label", {},
    el("input", { type: "checkbox", value: v, checked: ticked.has(v), dataset: { name: nameOf(v) } }), " ", nameOf(v))));
  if (!values.length) node.append(el("span", { class: "hint", text: "no other vehicles" }));
}

/** [{name, body}] : the current vehicle first, then castor-trail variants, then ticked overlays. */
export function sweepSpecs(overlayNode, trailsInput) {
  const specs = [{ name: label(), body: specBody(), primary: true }];
  if (trailsInput && trailsInput.value.trim()) {
    for (const mm of numberList(trailsInput.value)) {
      specs.push({ name: `${label()}, trail ${mm} mm`, body: specBody({ castor_trail_m: mm / 1000 }), trail: true });
    }
  }
  for (const input of overlayNode.querySelectorAll("input:checked")) {
    const v = input.value;
    const s = v.split(":");
    specs.push({ name: nameOf(v), body: s[0] === "preset" ? { preset: s[1] } : { vehicle_id: Number(s[1]) } });
  }
  return specs;
}

/**
 * POST `path` for every spec with `speeds_kmh`; background jobs show in the progress bar.
 * Returns [{spec, result}] or throws the first error, tagged with the vehicle's name.
 */
export async function runSweeps(path, specs, speeds, progressNode) {
  const bar = progressBar(progressNode);
  const fractions = specs.map(() => 0);
  let jobs = false;
  const report = (i) => (f, jobState) => {
    jobs = true;
    fractions[i] = f;
    bar.update(fractions.reduce((a, b) => a + b, 0) / specs.length, `${jobState || "running"}`);
  };
  const timer = setTimeout(() => { if (!jobs) bar.start("computing"); }, 300);
  try {
    return await Promise.all(specs.map(async (spec, i) => {
      try {
        return { spec, result: await post(path, { ...spec.body, speeds_kmh: speeds }, { progress: report(i) }) };
      } catch (err) {
        err.vehicle = spec;
        throw err;
      }
    }));
  } finally {
    clearTimeout(timer);
    bar.done();
  }
}

/** Show a sweep error: fields of the view's form, parameter fields of the Vehicle view, or a message. */
export function sweepError(err, formNode, box) {
  clearErrors(formNode);
  if (!(err instanceof ApiError) || err.status !== 422) {
    message(box, "error", err.vehicle ? `${err.vehicle.name}: ${err.message}` : err.message);
    return;
  }
  const spec = err.vehicle || {};
  const own = err.items.filter((i) => (i.loc || [])[1] !== "parameters" || spec.trail);
  const params = err.items.filter((i) => (i.loc || [])[1] === "parameters" && !spec.trail);
  const left = placeErrors(formNode, own);
  const lines = [];
  if (params.length && spec.primary) {
    showParameterErrors(err);
    lines.push("The vehicle's parameters were rejected: see the marked fields in the Vehicle view.");
  } else if (params.length) {
    lines.push(`${spec.name}: ${ApiError.text(422, params)}`);
  }
  if (left.length) lines.push(`${spec.name || "request"}: ${ApiError.text(422, left)}`);
  if (own.length > left.length) lines.push("See the marked fields.");
  message(box, "error", lines.join("\n"));
}

/**
 * The view object of a sweep view (root locus, decay rate): its form runs one sweep per vehicle at `path`, the
 * neutral and "Re axis from" controls redraw, the CSV button downloads `csv.rows(results)` under `csv.header`,
 * and showing the view reruns the sweep when the vehicle, overlays or speeds changed since it was drawn.
 * Elements are found by `prefix` (`#<prefix>-form`, `-msg`, `-overlays`, `-trails` when `trails`, `-progress`,
 * `-neutral`, `-remin`, `-csv`); `render(results)` draws.
 */
export function sweepView({ id, prefix, path, trails, render, csv }) {
  const node = (name) => $(`#${prefix}-${name}`);
  const formNode = node("form");
  const box = node("msg");
  const specsNow = () => sweepSpecs(node("overlays"), trails ? node("trails") : null);
  let last = null;      // {key, results}
  let drawnKey = null;

  function key() {
    try {
      return JSON.stringify([vehicleStamp(), specsNow().map((s) => s.body), speedRange(prefix)]);
    } catch (err) {
      return null;
    }
  }

  async function run() {
    clearErrors(formNode);
    message(box, "");
    let specs;
    try {
      specs = specsNow();
    } catch (err) {
      message(box, "error", err.message);
      return;
    }
    const k = key();
    try {
      const results = await runSweeps(path, specs, speedRange(prefix), node("progress"));
      last = { key: k, results };
      drawnKey = k;
      render(results);
    } catch (err) {
      sweepError(err, formNode, box);
    }
  }

  return {
    id,
    init() {
      formNode.addEventListener("submit", (e) => { e.preventDefault(); run(); });
      node("neutral").addEventListener("change", () => last && render(last.results));
      node("remin").addEventListener("change", () => last && render(last.results));
      node("csv").addEventListener("click", () => download(csv.file, toCsv(csv.header, csv.rows(last.results))));
      const refill = () => fillOverlays(node("overlays"));
      bus.addEventListener("catalog", refill);
      bus.addEventListener("vehicle", refill);
      refill();
    },
    show() {
      if (state.selection && drawnKey !== key()) return run();
      return null;
    },
  };
}
