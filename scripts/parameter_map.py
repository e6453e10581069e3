"""Castor trail x steering damping map of ttw_ct29 and the design advisor's answer for keeping
weave and wobble damped (decay rate <= -1 1/s, i.e. Re <= -1 1/s) over 20-120 km/h
(Amati 2011 conclusion 4: the "fine analysis of the castor trail").

Prints, for trail 5-60 mm x steering damping 0-40 N m s/rad, the worst (largest) real part of
weave and of wobble over 20-120 km/h, marks the points that meet the target, and the
advisor's answer from ttw_ct29 (Table 4) and from ttw_ct46 (which misses it). With
``--png docs/figures/parameter_map_ttw_ct29.png`` it also writes the map as a picture
(plotly rendered by headless Chromium; needs /usr/bin/chromium and playwright).

Run: ``OPENBLAS_NUM_THREADS=1 python scripts/parameter_map.py [--png PATH]``
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from ttw_core.models import build_model
from ttw_core.params.presets import get_preset
from ttw_core.studies import DesignVariable, GridAxis, Target, advise, grid_study

TRAILS_M = np.round(np.arange(0.005, 0.0601, 0.005), 4)            # 5-60 mm, 12 values
DAMPING = np.arange(0.0, 40.01, 5.0)                                 # 0-40 N m s/rad, 9 values
SPEEDS_KMH = np.arange(20.0, 120.01, 2.0)
SIGMA_MIN = 1.0
MODES = ("weave", "wobble")
#: Costs of a unit change: 1 per mm of trail (1000 per m), 1 per N m s/rad of damping.
VARIABLES = (DesignVariable("castor_trail_m", 0.005, 0.060, 1000.0),
             DesignVariable("steer_damping_Nms_per_rad", 0.0, 40.0, 1.0))


def table(g) -> str:
    worst = g.max_real_part_per_s.max(axis=-1)
    head = "trail mm \\ c_delta | " + " ".join(f"{c:6.0f}" for c in DAMPING)
    lines = [head, "-" * len(head)]
    for i, tr in enumerate(TRAILS_M):
        cells = []
        for j in range(len(DAMPING)):
            w = worst[i, j]
            mark = "*" if w <= -SIGMA_MIN else " "
            cells.append(f"{w:5.2f}{mark}")
        lines.append(f"{tr * 1000:18.0f} | " + " ".join(cells))
    return "\n".join(lines)


def advice_text(name: str, a) -> str:
    rows = [f"{name}: {'feasible' if a.feasible else 'NOT feasible'} - {a.message}"]
    for m in a.margins:
        rows.append(f"  {m.label}: largest real part {m.max_real_part_per_s:.3f} 1/s at {m.at_speed_mps * 3.6:.0f} km/h, "
                    f"smallest damping ratio {m.min_damping_ratio:.3f} at {m.min_damping_at_speed_mps * 3.6:.0f} km/h")
    rows.append(f"  ({a.n_evaluations} tracked sweeps; {a.method})")
    return "\n".join(rows)


def write_png(g, path: Path) -> None:
    from playwright.sync_api import sync_playwright

    worst = g.max_real_part_per_s.max(axis=-1)
    fig = {"data": [
        {"type": "heatmap", "x": (DAMPING).tolist(), "y": (TRAILS_M * 1000).tolist(), "z": worst.tolist(),
         "colorscale": "RdBu", "zmid": 0, "colorbar": {"title": {"text": "worst Re 1/s"}}},
        {"type": "contour", "x": DAMPING.tolist(), "y": (TRAILS_M * 1000).tolist(), "z": worst.tolist(),
         "contours": {"start": -SIGMA_MIN, "end": -SIGMA_MIN, "size": 1, "coloring": "none",
                      "showlabels": True}, "line": {"color": "black", "width": 3}, "showscale": False,
         "name": "Re = -1 1/s", "showlegend": False},
        {"type": "scatter", "mode": "markers+text", "x": [17.0], "y": [29.0], "text": ["ttw_ct29 (Table 4)"],
         "textposition": "top right", "marker": {"symbol": "x", "size": 12, "color": "black"}, "showlegend": False}],
        "layout": {"title": {"text": "ttw_ct29: worst real part of weave and wobble, 20-120 km/h "
                                     "(black line: Re = -1 1/s; the target is met where Re < -1)"},
                   "xaxis": {"title": {"text": "steering damping [N m s/rad]"}},
                   "yaxis": {"title": {"text": "castor trail [mm]"}}, "width": 900, "height": 600}}
    import plotly   # the bundle the dashboard serves as /static/vendor/plotly.min.js

    plotly_js = Path(plotly.__file__).parent / "package_data" / "plotly.min.js"
    html = (f"<html><body style='margin:0'><div id='p'></div><script>{plotly_js.read_text()}</script>"
            f"<script>Plotly.newPlot('p', {json.dumps(fig['data'])}, {json.dumps(fig['layout'])})"
            ".then(() => document.title = 'done');</script></body></html>")
    path.parent.mkdir(parents=True, exist_ok=True)
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path="/usr/bin/chromium")
        page = browser.new_page(viewport={"width": 900, "height": 600})
        page.set_content(html)
        page.wait_for_function("document.title === 'done'")
        page.screenshot(path=str(path))
        browser.close()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--png", type=Path, default=None, help="write the map here (e.g. docs/figures/parameter_map_ttw_ct29.png)")
    args = ap.parse_args()
    p = get_preset("ttw_ct29")
    model = build_model(p.model, p.params)
    v = SPEEDS_KMH / 3.6
    t0 = time.perf_counter()
    g = grid_study(model, (GridAxis("castor_trail_m", tuple(TRAILS_M)), GridAxis("steer_damping_Nms_per_rad", tuple(DAMPING))),
                   v, MODES)
    t_map = time.perf_counter() - t0
    print(f"ttw_ct29 (sharp71_equivalent), {SPEEDS_KMH[0]:g}-{SPEEDS_KMH[-1]:g} km/h every {SPEEDS_KMH[1] - SPEEDS_KMH[0]:g} km/h; "
          f"{g.all_stable.size} grid points in {t_map:.1f} s")
    print(f"worst real part of weave and wobble over the band [1/s]; * = meets Re <= -{SIGMA_MIN:g} 1/s")
    print(table(g))
    meets = g.max_real_part_per_s.max(axis=-1) <= -SIGMA_MIN
    binding = np.argmax(g.max_real_part_per_s, axis=-1)
    print(f"{int(meets.sum())} of {meets.size} points meet the target; the worse mode is the weave at "
          f"{int((binding == 0).sum())} points, the wobble at {int((binding == 1).sum())}")
    target = Target(MODES, tuple(v.tolist()), min_decay_rate_per_s=SIGMA_MIN)
    for preset in ("ttw_ct29", "ttw_ct46"):
        q = get_preset(preset)
        t0 = time.perf_counter()
        a = advise(build_model(q.model, q.params), VARIABLES, target)
        print(advice_text(f"{preset} (trail {q.params.castor_trail_m * 1000:.0f} mm, c_delta "
                          f"{q.params.steer_damping_Nms_per_rad:g} N m s/rad), {time.perf_counter() - t0:.1f} s", a))
    if args.png is not None:
        write_png(g, args.png)
        print(f"wrote {args.png}")


if __name__ == "__main__":
    main()
