// The vehicle every view works on: a preset or a stored vehicle, plus the form's unsaved edits.
// Views listen to `bus` ("vehicle" events) and recompute when they are shown.

import { get } from "./api.js";

export const bus = new EventTarget();

export const state = {
  presets: [],      // PresetSummary[]
  vehicles: [],     // VehicleOut[]
  selection: null,  // {kind: "preset", name} | {kind: "vehicle", id}
  model: null,      // model name of the selection
  base: {},         // full parameter set the form starts from (SI)
  edits: {},        // nested overrides typed into the form (SI), {} when none
  stored: null,     // VehicleOut of a stored selection
  preset: null,     // PresetDetail of a preset selection
  version: 0,       // bumped on every change (views compare it to know they are stale)
};

const modelInfo = new Map();

export async function getModel(name) {
  if (!modelInfo.has(name)) modelInfo.set(name, get(`/models/${encodeURIComponent(name)}`));
  return modelInfo.get(name);
}

export const isObject = (v) => v !== null && typeof v === "object" && !Array.isArray(v);

export function deepMerge(a, b) {
  const out = { ...(a || {}) };
  for (const [k, v] of Object.entries(b || {})) out[k] = isObject(v) && isObject(out[k]) ? deepMerge(out[k], v) : v;
  return out;
}

export const selectionValue = (s) => (s ? (s.kind === "preset" ? `preset:${s.name}` : `vehicle:${s.id}`) : "");

export function parseSelection(value) {
  const [kind, rest] = String(value).split(/:(.*)/s);
  if (kind === "preset" && rest) return { kind, name: rest };
  if (kind === "vehicle" && rest) return { kind, id: Number(rest) };
  return null;
}

export function hasEdits() {
  return Object.keys(state.edits).length > 0;
}

/** Human label of the current vehicle. */
export function label() {
  const s = state.selection;
  if (!s) return "–";
  const name = s.kind === "preset" ? s.name : (state.stored ? state.stored.name : `vehicle ${s.id}`);
  return hasEdits() ? `${name} (edited)` : name;
}

/** The VehicleSpec fields (see SweepRequest) of the current vehicle, with `extra` overrides on top. */
export function specBody(extra = null) {
  const s = state.selection;
  if (!s) throw new Error("choose a vehicle first");
  const edits = extra ? deepMerge(state.edits, extra) : state.edits;
  const any = Object.keys(edits).length > 0;
  if (s.kind === "preset") return any ? { preset: s.name, parameters: edits } : { preset: s.name };
  const v = state.stored;
  if (!any) return { vehicle_id: v.id };
  // the full parameter set of the vehicle's current version (which may differ from preset + overrides)
  const body = { model: v.model, parameters: deepMerge(v.parameters, edits) };
  const effects = storedEffects();
  if (effects.length) body.effects = effects;
  return body;
}

/** The stored vehicle's enabled effects as EffectIn ({name, parameters}). */
export function storedEffects() {
  const v = state.stored;
  return v && Array.isArray(v.effects) ? v.effects.map((e) => ({ name: e.name, parameters: e.parameters || {} })) : [];
}

/** The spec of another preset or stored vehicle (overlays), from a selection value. */
export function specOf(value) {
  const s = parseSelection(value);
  if (!s) throw new Error(`not a vehicle: ${value}`);
  return s.kind === "preset" ? { preset: s.name } : { vehicle_id: s.id };
}

export function nameOf(value) {
  const s = parseSelection(value);
  if (!s) return value;
  if (s.kind === "preset") return s.name;
  const v = state.vehicles.find((x) => x.id === s.id);
  return v ? `${v.name} #${v.id}` : `vehicle #${s.id}`;
}

/** reason: "select" (a new vehicle: forms rebuild) or "edits" (the form's own edits). */
function changed(reason) {
  state.version += 1;
  bus.dispatchEvent(new CustomEvent("vehicle", { detail: { reason } }));
}

export async function refreshCatalog() {
  const [presets, vehicles] = await Promise.all([get("/presets"), get("/vehicles", { limit: 1000 })]);
  state.presets = Array.isArray(presets) ? presets : presets.items;  // {items, total} envelope (bare array before)
  state.vehicles = vehicles.items;
  bus.dispatchEvent(new CustomEvent("catalog", { detail: state }));
}

/** Select a preset or stored vehicle (drops unsaved edits). */
export async function select(value) {
  const s = parseSelection(value);
  if (!s) return;
  if (s.kind === "preset") {
    const p = await get(`/presets/${encodeURIComponent(s.name)}`);
    Object.assign(state, { selection: s, model: p.model, base: p.parameters, preset: p, stored: null, edits: {} });
  } else {
    const v = await get(`/vehicles/${s.id}`);
    Object.assign(state, { selection: s, model: v.model, base: v.parameters, preset: null, stored: v, edits: {} });
    const i = state.vehicles.findIndex((x) => x.id === v.id);
    if (i >= 0) state.vehicles[i] = v;
  }
  localStorage.setItem("ttw-selection", value);
  changed("select");
}

export function setEdits(edits) {
  state.edits = edits;
  changed("edits");
}

/** Changes whenever the vehicle's content may have (another selection, a new version, a save). */
export function vehicleStamp() {
  const v = state.stored;
  return `${selectionValue(state.selection)}|${v ? `${v.version ?? ""}|${v.updated_at}` : ""}`;
}

/** The stored vehicle id of the selection, or null. */
export function storedId() {
  return state.selection && state.selection.kind === "vehicle" ? state.selection.id : null;
}
