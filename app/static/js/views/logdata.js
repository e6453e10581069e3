// Stored track logs, shared by the time-history, logs and validation views.

import { get } from "../api.js";
import { el, fmt } from "../ui.js";

const data = new Map();
export const logsBus = new EventTarget();

/** A log with its samples (GET /logs/{id}?include_data=true), fetched once. */
export function logWithData(id) {
  if (!data.has(id)) {
    const p = get(`/logs/${id}`, { include_data: true });
    p.catch(() => data.delete(id));
    data.set(id, p);
  }
  return data.get(id);
}

export function forget(id) {
  data.delete(id);
}

export async function listLogs(query = {}) {
  const page = await get("/logs", { limit: 1000, ...query });
  return page.items;
}

export function changed() {
  logsBus.dispatchEvent(new Event("logs"));
}

/** <option>s for a log select, keeping the chosen value when it still exists. */
export function fillLogSelect(select, logs, { none = "none" } = {}) {
  const keep = select.value;
  select.replaceChildren(el("option", { value: "", text: none }),
    ...logs.map((l) => el("option", { value: String(l.id), text: `#${l.id} ${l.name} – ${fmt(l.speed_kmh, 4)} km/h` })));
  if (logs.some((l) => String(l.id) === keep)) select.value = keep;
}

/** Angle channels in display order (delta first, then the tilting lever / roll). */
export const CHANNEL_ORDER = ["steer_angle", "tilt_lever_angle", "roll_angle"];
export const CHANNEL_LABEL = { steer_angle: "δ steer angle", tilt_lever_angle: "φl tilting-lever angle", roll_angle: "φ roll angle",
                               yaw_rate: "yaw rate", lateral_velocity: "lateral velocity" };
export const isAngleUnit = (u) => u === "rad";
