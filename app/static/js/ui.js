// Small DOM helpers shared by the views: elements, messages, 422 placement, progress, tables, CSV.

export const $ = (sel, root = document) => root.querySelector(sel);
export const $$ = (sel, root = document) => Array.from(root.querySelectorAll(sel));

/** el("td", {class: "num", text: "1.2"}, child, ...) */
export function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k === "text") node.textContent = v;
    else if (k === "class") node.className = v;
    else if (k === "dataset") Object.assign(node.dataset, v);
    else if (k.startsWith("on") && typeof v === "function") node.addEventListener(k.slice(2), v);
    else if (v === true) node.setAttribute(k, "");
    else node.setAttribute(k, String(v));
  }
  for (const c of children.flat()) {
    if (c === null || c === undefined || c === false) continue;
    node.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return node;
}

export const DEG = 180 / Math.PI;

// -- numbers: the one place that decides how many digits a number shows ----------------------------

/** A number for display: `digits` significant digits (trailing zeros dropped), '–' for null/NaN,
 *  exponent notation outside 1e-3..1e5. Every table, label and hover of the dashboard goes through it. */
export function fmt(x, digits = 4) {
  if (x === null || x === undefined || (typeof x === "number" && !Number.isFinite(x))) return "–";
  if (typeof x !== "number") return String(x);
  if (x === 0) return "0";
  const a = Math.abs(x);
  if (a >= 1e5 || a < 1e-3) return Number(x.toExponential(digits - 1)).toExponential().replace("e+", "e");
  return String(Number(x.toPrecision(digits)));
}

/** The decimal places that show `se` to one significant digit (two when it starts with 1 or 2). */
function seDecimals(se) {
  const e = Math.floor(Math.log10(se));
  const lead = Math.floor(se / 10 ** e + 1e-9);
  return -(e - (lead <= 2 ? 1 : 0));
}

/** "x ± se" with the standard error rounded to its one (or two) meaningful digits and x to the same
 *  decimal place: pm(2.1, 5e-4) -> "2.1000 ± 0.0005"; pm(21690, 62) -> "21690 ± 60". Without a finite
 *  positive se: fmt(x, digits). */
export function pm(x, se, digits = 4) {
  if (x === null || x === undefined || !Number.isFinite(x)) return fmt(x, digits);
  if (se === null || se === undefined || !Number.isFinite(se) || se <= 0) return fmt(x, digits);
  const d = seDecimals(se);
  if (d > 0 && d <= 12) return `${x.toFixed(d)} ± ${se.toFixed(d)}`;
  if (d > 12) return `${x.toExponential(2)} ± ${se.toExponential(0)}`;
  const step = 10 ** -d;
  return `${(Math.round(x / step) * step).toFixed(0)} ± ${(Math.round(se / step) * step).toFixed(0)}`;
}

/** Significant digits a stored value carries (its shortest decimal form), within [lo, hi]:
 *  0.029 -> 2, 128.984 -> 6, 0.14420000000000002 -> 6 (float noise is cut at hi). */
export function carriedDigits(x, lo = 3, hi = 6) {
  if (typeof x !== "number" || !Number.isFinite(x) || x === 0) return lo;
  const m = Math.abs(x).toExponential().split("e")[0].replace(".", "").replace(/0+$/, "");
  return Math.min(hi, Math.max(lo, m.length));
}

/** A value converted for display (e.g. rad -> deg) with the digits its SI source carries:
 *  0.1442 rad -> "8.262" deg, not "8.26205140579". */
export function fmtConverted(si, factor = 1) {
  if (typeof si !== "number") return si === null || si === undefined ? "" : String(si);
  return fmt(si * factor, carriedDigits(si));
}

/** A message box: kind in info|ok|warn|error; text or nodes. Empty clears it. */
export function message(box, kind, ...content) {
  if (!box) return;
  box.replaceChildren(...content.flat().filter((c) => c !== null && c !== undefined));
  box.className = `msg ${content.length ? kind : ""}`;
  box.hidden = content.length === 0;
}

export function clearErrors(root) {
  for (const e of $$(".field-error", root)) e.remove();
  for (const e of $$(".invalid", root)) e.classList.remove("invalid");
}

/**
 * Put each 422 item next to the input whose data-loc is the longest prefix of its loc
 * (loc without "body", joined by "."; `normalize(loc)` may rewrite it first, e.g. to drop the tag of a
 * discriminated union). Returns the items that found no field.
 */
export function placeErrors(root, items, { note, normalize } = {}) {
  const fields = $$("[data-loc]", root);
  const left = [];
  for (const item of items) {
    let loc = (item.loc || []).filter((p) => p !== "body").map(String);
    if (normalize) loc = normalize(loc);
    let best = null;
    let bestLen = -1;
    for (const f of fields) {
      const parts = f.dataset.loc.split(".");
      if (parts.length > loc.length || parts.length <= bestLen) continue;
      if (parts.every((p, i) => p === loc[i])) {
        best = f;
        bestLen = parts.length;
      }
    }
    if (!best) {
      left.push(item);
      continue;
    }
    best.classList.add("invalid");
    const extra = note ? note(best, item) : "";
    const text = (bestLen < loc.length ? `${loc.slice(bestLen).join(".")}: ` : "") + item.msg + extra;
    const anchor = best.closest(".field") || best;
    anchor.append(el("div", { class: "field-error", role: "alert", text }));
  }
  return left;
}

/** Progress bar wrapper: show(fraction, text), done(). */
export function progressBar(node) {
  const bar = $("progress", node);
  const label = $(".progress-label", node);
  return {
    start(text = "working") {
      node.hidden = false;
      node.dataset.seen = "1";
      bar.removeAttribute("value");
      label.textContent = text;
    },
    update(fraction, text) {  // a background job reported progress
      node.hidden = false;
      node.dataset.seen = "1";
      node.dataset.job = "1";
      bar.max = 1;
      bar.value = Math.max(0, Math.min(1, fraction || 0));
      label.textContent = `${text || ""} ${Math.round((fraction || 0) * 100)} %`.trim();
    },
    done() {
      node.hidden = true;
    },
  };
}

/** table(["a", "b"], [[1, 2]], {numeric: [1]}) -> <table> */
export function table(header, rows, { className = "data", title } = {}) {
  const thead = el("thead", {}, el("tr", {}, header.map((h) => el("th", { text: h }))));
  const tbody = el("tbody", {}, rows.map((r) => el("tr", r.attrs || {}, (r.cells || r).map((c) =>
    c instanceof Node ? el("td", {}, c) : el("td", { class: typeof c === "number" ? "num" : "", text: typeof c === "number" ? fmt(c) : (c ?? "–") })))));
  return el("table", { class: className, title }, thead, tbody);
}

/** One CSV cell. Text that a spreadsheet would run as a formula (first character = + - @, tab or CR:
 * vehicle and log names may start so) gets a leading apostrophe; numbers are written as numbers. */
export function csvCell(v) {
  if (v === null || v === undefined || (typeof v === "number" && !Number.isFinite(v))) return "";
  let s = String(v);
  if (typeof v !== "number" && /^[=+\-@\t\r]/.test(s)) s = `'${s}`;
  return /[",\n\r]/.test(s) ? `"${s.replace(/"/g, '""')}"` : s;
}

export function toCsv(header, rows) {
  return [header, ...rows].map((r) => r.map(csvCell).join(",")).join("\n") + "\n";
}

export function download(filename, text, type = "text/csv") {
  const blob = new Blob([text], { type });
  const a = el("a", { href: URL.createObjectURL(blob), download: filename });
  document.body.append(a);
  a.click();
  setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
}

export function num(input) {
  const v = input.value.trim();
  return v === "" ? null : Number(v);
}

/** "15, 29 46" -> [15, 29, 46]; throws on junk. */
export function numberList(text) {
  const parts = text.split(/[\s,;]+/).filter(Boolean);
  const out = parts.map(Number);
  if (out.some((x) => !Number.isFinite(x))) throw new Error(`not a list of numbers: ${text}`);
  return out;
}

/** Run an async action with a busy button; errors go to `onError`. */
export async function busy(button, action, onError) {
  if (button) button.disabled = true;
  try {
    return await action();
  } catch (err) {
    if (onError) onError(err);
    else throw err;
  } finally {
    if (button) button.disabled = false;
  }
}
