// plotly conventions of the dashboard: one colour per mode in every view, one marker symbol per
// vehicle in overlays, labelled axes with units, PNG export through plotly's own modebar button.

const Plotly = window.Plotly;

export const MODE_COLOURS = {
  weave: "#1f6fb4",
  wobble: "#d62728",
  capsize: "#2c9f2c",
  castor: "#9467bd",
};
const SPARE = ["#ff7f0e", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f"];
const assigned = new Map();

/** The colour of a mode label: fixed for the named modes, stable per session for the others. */
export function modeColour(label) {
  if (MODE_COLOURS[label]) return MODE_COLOURS[label];
  if (label.startsWith("neutral")) return "#a0a0a0";
  if (!assigned.has(label)) assigned.set(label, SPARE[assigned.size % SPARE.length]);
  return assigned.get(label);
}

/** Coordinates in words (Amati 2011 notation; the multibody model's bodies too). */
const COORDINATE_NAMES = {
  y: "lateral", psi: "yaw", phi: "roll", delta: "steer", z: "bounce", theta: "pitch", tilt_lever: "tilting lever",
  front_twist: "front-frame twist", front_lateral: "front-frame lateral", front_left_z: "front left wheel vertical",
  front_right_z: "front right wheel vertical", rear_z: "rear wheel vertical",
};
const MODE_NAMES = {
  weave: "weave", wobble: "wobble", capsize: "capsize", castor: "castor (real steer mode)",
  front_vertical_antiphase: "front wheels vertical, antiphase", front_vertical_inphase: "front wheels vertical, in phase",
  rear_vertical: "rear vertical", front_lateral: "front-frame lateral", front_torsion: "front-frame torsion",
  rear_wobble: "rear wobble",
};

/** The human name of a mode label, lower case as in running text (the API keeps the identifier):
 *  "y_mode" -> "lateral (y) real mode", "neutral_psi" -> "neutral: yaw (psi)",
 *  "phi_oscillation_2" -> "roll (phi) oscillation 2". */
export function modeName(label) {
  if (!label) return "–";
  const m = /^(.*?)(?:_(\d+))?$/.exec(label);
  const base = m[1];
  const n = m[2] ? ` ${m[2]}` : "";
  if (MODE_NAMES[base]) return MODE_NAMES[base] + n;
  const word = (c) => (COORDINATE_NAMES[c] ? `${COORDINATE_NAMES[c]} (${c})` : c.replace(/_/g, " "));
  let r;
  if ((r = /^neutral_(.+)$/.exec(base))) return `neutral: ${word(r[1])}${n}`;
  if ((r = /^(.+)_oscillation$/.exec(base))) return `${word(r[1])} oscillation${n}`;
  if ((r = /^(.+)_mode$/.exec(base))) return `${word(r[1])} real mode${n}`;
  return base.replace(/_/g, " ") + n;
}

export const SYMBOLS = ["circle", "square", "diamond", "triangle-up", "cross", "x", "triangle-down", "star"];
export const DASHES = ["solid", "dash", "dot", "dashdot", "longdash", "longdashdot"];
export const MEASURED = "#111111";
/** Channel colours of time histories and residuals (not mode colours: a channel mixes every mode). */
export const CHANNEL_COLOURS = { steer_angle: "#00897b", tilt_lever_angle: "#c2185b", roll_angle: "#c2185b" };
export const FIT = "#e08a00";

export const isNeutral = (label) => label.startsWith("neutral");

export function layout(extra = {}) {
  return {
    margin: { l: 64, r: 16, t: 34, b: 48 },
    font: { family: "system-ui, -apple-system, 'Segoe UI', Roboto, sans-serif", size: 12 },
    hovermode: "closest",
    legend: { orientation: "v", x: 1.01, y: 1, font: { size: 11 } },
    paper_bgcolor: "#fff",
    plot_bgcolor: "#fff",
    ...extra,
  };
}

export function axis(title, extra = {}) {
  return { title: { text: title }, zeroline: false, showline: true, linecolor: "#888", mirror: true,
           gridcolor: "#e6e6e6", ticks: "outside", ...extra };
}

export function config(filename) {
  return {
    responsive: true,
    displaylogo: false,
    modeBarButtonsToRemove: ["lasso2d", "select2d"],
    toImageButtonOptions: { format: "png", filename, width: 1200, height: 700, scale: 1 },
  };
}

export function draw(node, traces, lay, filename) {
  node.classList.add("has-plot");
  return Plotly.react(node, traces, lay, config(filename));
}

export function clear(node) {
  if (node.classList.contains("has-plot")) Plotly.purge(node);
  node.classList.remove("has-plot");
}

/**
 * Root-locus traces of one /analyses/root-locus result (paper Figs 13-14): x = Re(lambda) [1/s],
 * y = frequency [Hz]; one marker per speed (size grows with speed), one trace per mode.
 * Split real pairs (partner with Im = 0) are drawn as a second branch of the same mode.
 */
export function rootLocusTraces(result, { vehicle, symbol = "circle", showNeutral = false, faint = false,
                                          legendgroupSuffix = "" } = {}) {
  const speeds = result.speeds_kmh;
  const lo = Math.min(...speeds);
  const hi = Math.max(...speeds);
  const size = (v) => (hi > lo ? 4 + 6 * (v - lo) / (hi - lo) : 7);
  const traces = [];
  for (const mode of result.modes) {
    if (!showNeutral && isNeutral(mode.label)) continue;
    const colour = modeColour(mode.label);
    const branches = [{ roots: mode.eigenvalues, suffix: "" }];
    if (mode.partner && mode.partner.some((z) => z.im === 0 && z.re !== 0)) {
      branches.push({ roots: mode.partner.map((z) => (z.im === 0 ? z : null)), suffix: " (2nd real root)" });
    }
    branches.forEach((b, bi) => {
      const x = [], y = [], custom = [], sizes = [];
      b.roots.forEach((z, k) => {
        if (!z) { x.push(null); y.push(null); custom.push(null); sizes.push(0); return; }
        const f = Math.abs(z.im) / (2 * Math.PI);
        const mag = Math.hypot(z.re, z.im);
        x.push(z.re);
        y.push(f);
        custom.push([speeds[k], modeName(mode.label), mag > 0 ? -z.re / mag : null, vehicle || result.model]);
        sizes.push(size(speeds[k]));
      });
      traces.push({
        type: "scatter", mode: "lines+markers", x, y, customdata: custom,
        name: `${modeName(mode.label)}${b.suffix}${vehicle ? ` – ${vehicle}` : ""}`,
        legendgroup: mode.label + legendgroupSuffix, showlegend: bi === 0,
        line: { color: colour, width: faint ? 0.8 : 1.2 },
        marker: { color: colour, symbol, size: sizes, opacity: faint ? 0.35 : 0.9,
                  line: { width: 0.5, color: "#fff" } },
        opacity: faint ? 0.5 : 1,
        hovertemplate: "%{customdata[3]}<br><b>%{customdata[1]}</b> at %{customdata[0]:.1f} km/h<br>"
          + "Re %{x:.3f} 1/s<br>f %{y:.3f} Hz<br>ζ %{customdata[2]:.3f}<extra></extra>",
        meta: { mode: mode.label, vehicle: vehicle || result.model },
      });
    });
  }
  return traces;
}

export function rootLocusLayout(title, traces = []) {
  // Shade the unstable half-plane (Re > 0) only as far as the data reach (shapes take part in autorange).
  let xmax = 0;
  for (const t of traces) for (const x of t.x || []) if (x !== null && x > xmax) xmax = x;
  const shapes = xmax > 0 ? [{ type: "rect", xref: "x", yref: "paper", x0: 0, x1: xmax * 1.05, y0: 0, y1: 1,
                               fillcolor: "#d62728", opacity: 0.06, line: { width: 0 }, layer: "below" }] : [];
  return layout({
    title: { text: title, font: { size: 13 } },
    xaxis: axis("Real part Re(λ) [1/s]  (> 0 unstable)", { zeroline: true, zerolinecolor: "#555", zerolinewidth: 1 }),
    yaxis: axis("Frequency Im(λ)/2π [Hz]", { rangemode: "tozero" }),
    shapes,
  });
}
