// Vehicle view: the parameter form of the current preset / stored vehicle, built from the model's
// JSON schema (GET /models/{name}); every check is the API's: 422 `detail[].loc` -> the field.

import { ApiError, post, call } from "../api.js";
import { $, DEG, busy, clearErrors, el, fmt, fmtConverted, message, placeErrors } from "../ui.js";
import { modeName } from "../plots.js";
import { bus, deepMerge, getModel, hasEdits, refreshCatalog, select, setEdits, specBody, state, storedEffects, storedId } from "../state.js";

const form = $("#param-form");
const msg = $("#vehicle-msg");
let rows = [];          // [{path: [..], input, schema, isAngle}]
let built = null;       // selection value + version the form was built for

const isAngle = (schema) => schema.unit === "rad";
const unitOf = (schema) => (isAngle(schema) ? "deg" : (schema.unit ?? ""));

function resolveRef(root, schema) {
  if (schema && schema.$ref) return root.$defs[schema.$ref.split("/").pop()];
  return schema;
}

function leafType(schema) {
  if (schema.type) return schema.type;
  const alt = (schema.anyOf || []).find((a) => a.type && a.type !== "null");
  return alt ? alt.type : "string";
}

const nullable = (schema) => (schema.anyOf || []).some((a) => a.type === "null");

function getPath(obj, path) {
  return path.reduce((o, k) => (o === undefined || o === null ? undefined : o[k]), obj);
}

/** The text of a value in the form: the digits the stored value carries, at most six (5/6 -> "0.833333"); angles
 *  in degrees with the digits of their radians (0.1442 rad -> "8.262", not "8.26205140579"). An untouched
 *  field keeps the stored value exactly (collectEdits compares the text). */
function display(value, schema) {
  if (value === null || value === undefined) return "";
  if (typeof value === "number") return fmtConverted(value, isAngle(schema) ? DEG : 1);
  return String(value);
}

/** "Amati 2011 Table 4" -> "Table 4" (the paper is the source of most values; the tooltip has the full text). */
const shortSource = (source) => (source || "").replace(/^Amati(?: et al\.)? 2011,?\s*(?:VSD 49\(6\),?\s*)?/, "");

/** The SI value of an input: a number, null (empty & nullable), or the raw text for the API to reject. */
function parse(row) {
  if (row.type === "boolean") return row.input.checked;
  const text = row.input.value.trim();
  if (text === "") return nullable(row.schema) ? null : "";
  if (row.type !== "number" && row.type !== "integer") return text;
  const x = Number(text);
  if (!Number.isFinite(x)) return text;
  return row.isAngle ? x / DEG : x;
}

function same(a, b) {
  if (typeof a === "number" && typeof b === "number") return Math.abs(a - b) <= 1e-9 * Math.max(1, Math.abs(a), Math.abs(b));
  return a === b;
}

function collectEdits() {
  let edits = {};
  for (const row of rows) {
    // Untouched text is the stored value, whatever digits the display rounded it to.
    const v = row.type !== "boolean" && row.input.value === row.shown ? getPath(state.base, row.path) : parse(row);
    const base = getPath(state.base, row.path);
    const changed = !same(v, base ?? (row.type === "boolean" ? false : null));
    row.input.closest("tr").classList.toggle("changed", changed);
    if (!changed) continue;
    let node = { [row.path[row.path.length - 1]]: v };
    for (let i = row.path.length - 2; i >= 0; i--) node = { [row.path[i]]: node };
    edits = deepMerge(edits, node);
  }
  return edits;
}

function leafRow(root, name, schema, path) {
  const type = leafType(schema);
  const value = getPath(state.base, path);
  const input = type === "boolean"
    ? el("input", { type: "checkbox", checked: !!value })
    : el("input", { type: "text", inputmode: "decimal", value: display(value, schema), autocomplete: "off",
                    spellcheck: "false", placeholder: nullable(schema) ? "unset" : "" });
  input.dataset.loc = ["parameters", ...path].join(".");
  input.id = `param-${path.join("-")}`;
  input.setAttribute("aria-label", path.join("."));
  const tip = [schema.description, schema.source && `Source: ${schema.source}`,
               isAngle(schema) && "Shown in degrees; the API takes radians."].filter(Boolean).join("\n");
  const row = { path, input, schema, type, isAngle: isAngle(schema), shown: input.value };
  rows.push(row);
  return el("tr", { title: tip, dataset: { path: path.join(".") } },
    el("td", { class: "name" }, el("label", { for: input.id }, el("code", { text: name }))),
    el("td", { class: "sym", text: schema.symbol || "" }),
    el("td", { class: "value" }, el("div", { class: "field" }, input)),
    el("td", { class: "unit", text: unitOf(schema) }),
    el("td", { class: "src", title: schema.source || "", text: shortSource(schema.source) }));
}

/** A map-valued parameter (e.g. ``uncertainty``: name -> standard deviation) shown read-only as
 * JSON: it is not a number to edit, and it is never sent back as an edit. */
function mapRow(name, schema, path) {
  const value = getPath(state.base, path);
  const keys = value ? Object.keys(value) : [];
  // One line in the form ("12 declared"); the full map (name: sd) in the tooltip.
  const text = keys.length ? `${keys.length} declared` : "none";
  const full = keys.map((k) => `${k}: ${value[k]}`).join("\n");
  return el("tr", { class: "map", title: [schema.description || "", full].filter(Boolean).join("\n"),
                    dataset: { path: path.join("."), loc: ["parameters", ...path].join(".") } },
    el("td", { class: "name" }, el("code", { text: name })),
    el("td", { class: "sym", text: "" }),
    el("td", { class: "value" }, el("code", { text })),
    el("td", { class: "unit", text: "read-only" }),
    el("td", { class: "src", text: shortSource(schema.source) }));
}

/** The API's plausibility warnings of a stored vehicle (possible but unusual values), next to the form. */
function showWarnings(v) {
  const box = $("#vehicle-warnings");
  const items = (v && v.warnings) || [];
  box.hidden = !items.length;
  box.replaceChildren(...(items.length ? [el("strong", { text: "Unusual values" }),
    el("ul", {}, items.map((w) => el("li", { text: `${w.message} (${(w.fields || []).join(", ")})` })))] : []));
}

function group(root, title, props, path, open) {
  const leaves = [];
  const nested = [];
  for (const [name, raw] of Object.entries(props)) {
    const schema = resolveRef(root, raw);
    if (schema && schema.properties) nested.push([name, schema]);
    else if (schema && ["object", "array"].includes(leafType(schema))) leaves.push(mapRow(name, schema, [...path, name]));
    else leaves.push(leafRow(root, name, raw, [...path, name]));
  }
  const body = el("table", { class: "params" },
    el("thead", {}, el("tr", {}, ["parameter", "symbol", "value", "unit", "source"].map((h) => el("th", { text: h })))),
    el("tbody", {}, leaves));
  const out = [];
  const head = el("summary", { title: title.description || "" }, title.name, title.description ? el("small", { text: ` – ${title.description.split(/(?<=\.)\s/)[0]}` }) : "");
  out.push(el("details", { class: "group", open, dataset: { loc: ["parameters", ...path].join(".") } }, head, body));
  for (const [name, schema] of nested) {
    out.push(...group(root, { name, description: schema.description }, schema.properties, [...path, name], false));
  }
  return out;
}

async function build() {
  const info = await getModel(state.model);
  const schema = info.parameter_schema;
  rows = [];
  form.replaceChildren(...group(schema, { name: `${info.name} parameters` }, schema.properties, [], true));
  built = `${state.selection.kind}:${state.selection.name ?? state.selection.id}@${state.version}`;
  const p = state.preset;
  const v = state.stored;
  const items = [
    ["model", info.name],
    ["defined above", `${fmt(info.min_speed_kmh, 4)} km/h (default parameters)`],
    ["states", info.states.map((s) => s.name).join(", ")],
    ...(p ? [["preset", p.name], ["source", p.source], ["about", p.description]] : []),
    ...(v ? [["stored", `#${v.id} ${v.name}${v.version ? `, version ${v.version}` : ""}`], ["based on", v.preset || "model defaults"],
             ["effects", (v.effects || []).length ? v.effects.map((e) => `${e.name}${Object.keys(e.parameters || {}).length ? ` (${Object.entries(e.parameters).map(([k, x]) => `${k} = ${fmt(x)}`).join(", ")})` : ""}`).join("; ") : "none"],
             ["overrides", Object.keys(v.overrides).length ? JSON.stringify(v.overrides) : "none"],
             ["logs", String(v.log_count)], ["updated", new Date(v.updated_at).toLocaleString()]] : []),
  ];
  $("#vehicle-info").replaceChildren(...items.flatMap(([k, val]) => [el("dt", { text: k }), el("dd", { text: val })]));
  showWarnings(v);
  $("#vehicle-name").value = v ? v.name : `${p ? p.name : info.name} (mine)`;
  $("#vehicle-save").disabled = !v;
  $("#vehicle-save-version").disabled = !v;
  clearErrors(form);
}

const angleNote = (input, item) => (input.dataset.loc && rows.find((r) => r.input === input && r.isAngle) ? " (API value in rad)" : "");

/** Show a failed request: 422 items go next to their fields; returns true when some did. */
export function showParameterErrors(err) {
  clearErrors(form);
  if (!(err instanceof ApiError) || err.status !== 422) return false;
  const left = placeErrors(form, err.items.filter((i) => (i.loc || [])[1] === "parameters"), { note: angleNote });
  return err.items.some((i) => (i.loc || [])[1] === "parameters") && left.length < err.items.length;
}

function fail(err, box = msg) {
  const placed = showParameterErrors(err);
  const store = $("#vehicle-store");
  clearErrors(store);
  const left = err instanceof ApiError && err.status === 422
    ? placeErrors(store, err.items.filter((i) => (i.loc || [])[1] !== "parameters")) : [];
  if (placed && !left.length) {
    message(box, "error", "The API rejected some values: see the marked fields.");
  } else {
    message(box, "error", err instanceof ApiError && err.status === 422 ? ApiError.text(422, left.length ? left : err.items) : err.message);
  }
}

function overridesForStore() {
  const v = state.stored;
  if (!v) return state.edits;
  // unchanged: keep the vehicle's own overrides; edited: its current parameter set with the edits
  return Object.keys(state.edits).length ? deepMerge(v.parameters, state.edits) : v.overrides;
}

function storeBody() {
  const body = { name: $("#vehicle-name").value, model: state.model, parameters: overridesForStore() };
  const preset = state.stored ? state.stored.preset : state.selection.name;
  if (preset) body.preset = preset;
  const effects = storedEffects();
  if (effects.length) body.effects = effects;
  return body;
}

async function check() {
  const body = { ...specBody(), speed_kmh: 60 };
  const r = await post("/analyses/mode-shapes", body);
  clearErrors(form);
  const modes = r.modes.filter((m) => !m.label.startsWith("neutral")).map((m) => `${modeName(m.label)} ${fmt(m.frequency_hz, 3)} Hz`);
  message(msg, "ok", `Accepted${hasEdits() ? " (edited values)" : ""}. At 60 km/h: ${modes.join(", ")}.`);
}

export default {
  id: "vehicle",
  init() {
    form.addEventListener("input", () => setEdits(collectEdits()));
    bus.addEventListener("vehicle", (e) => {
      if (e.detail.reason === "select") build().catch((err) => message(msg, "error", err.message));
      $("#vehicle-reset").disabled = !hasEdits();
    });
    $("#vehicle-check").addEventListener("click", (e) => busy(e.target, check, fail));
    $("#vehicle-reset").addEventListener("click", () => {
      setEdits({});
      build();
      message(msg, "info", "Edits discarded.");
    });
    $("#vehicle-save-new").addEventListener("click", (e) => busy(e.target, async () => {
      const v = await post("/vehicles", storeBody());
      await refreshCatalog();
      await select(`vehicle:${v.id}`);
      message(msg, "ok", `Stored as vehicle #${v.id} “${v.name}”.`);
    }, fail));
    $("#vehicle-save").addEventListener("click", (e) => busy(e.target, async () => {
      const id = storedId();
      const v = await call("PUT", `/vehicles/${id}`, { json: storeBody() });
      await refreshCatalog();
      await select(`vehicle:${v.id}`);
      message(msg, "ok", `Vehicle #${v.id} saved.`);
    }, fail));
    $("#vehicle-save-version").addEventListener("click", (e) => busy(e.target, async () => {
      const id = storedId();
      // VersionIn: parameters override the current version's set
      const r = await post(`/vehicles/${id}/versions`, { parameters: state.edits, note: "edited in the dashboard" });
      await refreshCatalog();
      await select(`vehicle:${id}`);
      message(msg, "ok", `Version ${r.version ?? r.number ?? "?"} of vehicle #${id} stored.`);
    }, fail));
  },
  show() {
    if (!built && state.selection) return build();
    return null;
  },
};
