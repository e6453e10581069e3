// Entry point: header (vehicle picker, tabs, health), hash routing between the views.

import { get, onTokenNeeded } from "./api.js";
import { $, $$, el, message } from "./ui.js";
import { bus, label, refreshCatalog, select, selectionValue, state } from "./state.js";
import vehicle from "./views/vehicle.js";
import rootLocus from "./views/rootlocus.js";
import decayRate from "./views/decay.js";
import timeHistories from "./views/timehistory.js";
import logs from "./views/logs.js";
import validation from "./views/validation.js";
import modeShapes from "./views/modeshapes.js";
import parameterStudies from "./views/studies.js";

const VIEWS = [vehicle, rootLocus, decayRate, modeShapes, timeHistories, logs, validation, parameterStudies];
const DEFAULT_VIEW = "root-locus";
const picker = $("#vehicle-select");

function fillPicker() {
  const current = selectionValue(state.selection);
  const presets = el("optgroup", { label: "Presets" },
    state.presets.map((p) => el("option", { value: `preset:${p.name}`, title: p.description, text: `${p.name}  (${p.model})` })));
  const stored = el("optgroup", { label: "Stored vehicles" },
    state.vehicles.map((v) => el("option", { value: `vehicle:${v.id}`, text: `${v.name}  (#${v.id})` })));
  picker.replaceChildren(presets, ...(state.vehicles.length ? [stored] : []));
  if (current) picker.value = current;
}

function showLabel() {
  const node = $("#vehicle-label");
  node.textContent = label();
  node.dataset.selection = selectionValue(state.selection) || "";   // what it shows, once loaded (tests wait on it)
}

let active = null;
function route() {
  const name = (location.hash || "").slice(1) || DEFAULT_VIEW;
  const view = VIEWS.find((v) => v.id === name) || VIEWS.find((v) => v.id === DEFAULT_VIEW);
  for (const section of $$("section.view")) section.hidden = section.dataset.view !== view.id;
  for (const a of $$("#tabs a")) a.classList.toggle("active", a.dataset.view === view.id);
  active = view;
  document.title = `ttw – ${$(`#tabs a[data-view="${view.id}"]`).textContent}`;
  Promise.resolve(view.show()).catch((err) => message($("#global-msg"), "error", String(err)));
}

async function health() {
  const node = $("#health");
  try {
    const h = await get("/health");
    node.className = `health ${h.status === "ok" ? "ok" : "bad"}`;
    node.textContent = `ttw ${h.version} · db ${h.database}`;
    node.title = `API ${h.api_version}, ttw ${h.version}, database ${h.database}`;
  } catch (err) {
    node.className = "health bad";
    node.textContent = `API unreachable (${err.message})`;
  }
}

function tokenDialog() {
  const dialog = $("#token-dialog");
  return new Promise((resolve) => {
    $("#token-input").value = "";
    dialog.addEventListener("close", () => resolve(dialog.returnValue === "ok" ? $("#token-input").value : null), { once: true });
    dialog.showModal();
  });
}

async function start() {
  if (!window.Plotly) message($("#global-msg"), "error", "plotly.js did not load (/static/vendor/plotly.min.js): plots cannot be drawn.");
  onTokenNeeded(tokenDialog);
  health();
  try {
    await refreshCatalog();
  } catch (err) {
    message($("#global-msg"), "error", `Cannot read the catalog from the API: ${err.message}`);
    return;
  }
  fillPicker();
  bus.addEventListener("catalog", fillPicker);
  bus.addEventListener("vehicle", () => { showLabel(); picker.value = selectionValue(state.selection); });
  picker.addEventListener("change", async () => {
    try {
      await select(picker.value);
    } catch (err) {
      message($("#global-msg"), "error", `Cannot load ${picker.value}: ${err.message}`);
    }
  });
  for (const v of VIEWS) v.init();
  const saved = localStorage.getItem("ttw-selection");
  const first = [saved, "preset:ttw_ct29", picker.options[0] && picker.options[0].value]
    .find((v) => v && Array.from(picker.options).some((o) => o.value === v));
  if (first) await select(first).catch(() => select("preset:ttw_ct29"));
  window.addEventListener("hashchange", route);
  route();
  document.body.dataset.ready = "1";
}

/** Another vehicle: the error messages and field errors of the previous one leave the screen. */
function clearStaleErrors() {
  for (const box of $$(".msg.error, .msg.warn")) {
    if (!box.id || box.id === "vehicle-warnings") continue;  // server notices; the new vehicle's own warnings
    message(box, "");
  }
  for (const e of $$(".field-error")) e.remove();
  for (const e of $$(".invalid")) e.classList.remove("invalid");
}

// A newly selected vehicle: the visible view recomputes (each view skips work that is up to date).
bus.addEventListener("vehicle", (e) => {
  if (e.detail.reason === "select") clearStaleErrors();
  if (active && e.detail.reason === "select") Promise.resolve(active.show()).catch((err) => message($("#global-msg"), "error", String(err)));
});

start();
