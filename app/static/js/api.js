// The REST client of the dashboard: every call goes through /api/v1 (no private back door).
//
// * call(method, path, {json, form, query, progress}) -> parsed body; throws ApiError on >= 400.
//   A 202 (background job) is followed: /jobs/{id} is polled, `progress(fraction, state)` is called,
//   and the job's result is returned (or its error thrown as the ApiError the synchronous call would give).
// * A bearer token (TTW_API_TOKEN on the server) is asked for on the first 401 and kept for the tab;
//   it goes with every request (reads need it too when the server has TTW_API_TOKEN_READS=true).

export const API = document.body.dataset.api || "/api/v1";

export class ApiError extends Error {
  constructor(status, detail, path) {
    super(ApiError.text(status, detail, path));
    this.status = status;
    this.detail = detail;
    this.path = path;
  }

  /** 422 items ({loc, msg, type}) or []. */
  get items() {
    return Array.isArray(this.detail) ? this.detail : [];
  }

  static text(status, detail, path) {
    if (Array.isArray(detail)) {
      return detail.map((d) => `${(d.loc || []).filter((p) => p !== "body").join(".") || "request"}: ${d.msg}`).join("; ");
    }
    if (status === 0) return `no answer from the server (${path})`;
    const text = typeof detail === "string" ? detail : JSON.stringify(detail);
    return `${status}: ${text}`;
  }
}

let token = sessionStorage.getItem("ttw-token") || "";
/** Whether requests carry a bearer token (a link opened in a new tab would not). */
export const hasToken = () => token !== "";

export function setToken(value) {
  token = value || "";
  if (token) sessionStorage.setItem("ttw-token", token);
  else sessionStorage.removeItem("ttw-token");
}

function url(path, query) {
  const base = path.startsWith("/api/") || path.startsWith("/openapi") ? path : API + path;
  if (!query) return base;
  const q = new URLSearchParams();
  for (const [k, v] of Object.entries(query)) if (v !== undefined && v !== null) q.set(k, String(v));
  const s = q.toString();
  return s ? `${base}?${s}` : base;
}

async function raw(method, path, { json, form, query } = {}) {
  const headers = {};
  let body;
  if (json !== undefined) {
    headers["Content-Type"] = "application/json";
    body = JSON.stringify(json);
  } else if (form !== undefined) {
    body = form;
  }
  // Every method: with TTW_API_TOKEN_READS the server wants the token on reads too.
  if (token) headers.Authorization = `Bearer ${token}`;
  let response;
  try {
    response = await fetch(url(path, query), { method, headers, body });
  } catch (err) {
    throw new ApiError(0, String(err), path);
  }
  const type = response.headers.get("content-type") || "";
  let data = null;
  if (response.status !== 204) data = type.includes("json") ? await response.json() : await response.text();
  return { status: response.status, data, headers: response.headers };
}

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

/** Poll a job until it ends; returns its result. */
export async function waitForJob(statusUrl, progress) {
  let delay = 150;
  for (;;) {
    const r = await raw("GET", statusUrl);
    if (r.status >= 400) throw new ApiError(r.status, r.data && r.data.detail, statusUrl);
    const job = r.data;
    if (progress) progress(job.progress ?? 0, job.state, job);
    if (job.state === "succeeded") return job.result;
    if (job.state === "failed" || job.state === "cancelled") {
      const e = job.error || {};
      throw new ApiError(e.status_code || 500, e.detail ?? "job failed", statusUrl);
    }
    await sleep(delay);
    delay = Math.min(1000, delay * 1.5);
  }
}

let askToken = null; // set by main.js: () => Promise<string|null>
export function onTokenNeeded(fn) { askToken = fn; }

export async function call(method, path, opts = {}) {
  let r = await raw(method, path, opts);
  if (r.status === 401 && askToken) {
    const t = await askToken();
    if (t) {
      setToken(t);
      r = await raw(method, path, opts);
    }
  }
  if (r.status === 202 && r.data && r.data.status_url) {
    if (opts.progress) opts.progress(0, r.data.state, r.data);
    const result = await waitForJob(r.data.status_url, opts.progress);
    return opts.withJob ? { result, job: r.data } : result;
  }
  if (r.status >= 400) throw new ApiError(r.status, r.data && typeof r.data === "object" ? r.data.detail : r.data, path);
  return opts.withJob ? { result: r.data, job: null } : r.data;
}

export const get = (path, query) => call("GET", path, { query });
export const post = (path, json, opts = {}) => call("POST", path, { ...opts, json });
