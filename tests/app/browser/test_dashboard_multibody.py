"""Dashboard: the root locus of the 16-DOF multibody model (ttw_multibody, preset ttw16_ct29) in a real
browser, with the eight labelled modes of Amati et al. 2011 Fig. 13 (issue 15) and its critical speeds.

Reference: the README's multibody section (29 mm): capsize unstable at every speed from 5 to 50 km/h,
wobble 3.77 Hz at 65 km/h.
"""

from __future__ import annotations

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.timeout(120)]

#: Fig. 13's eight labels and the names the dashboard's legend gives them (app/static/js/plots.js)
FIG13 = {"weave": "weave", "wobble": "wobble", "front_lateral": "front-frame lateral",
         "front_torsion": "front-frame torsion", "rear_wobble": "rear wobble",
         "front_vertical_antiphase": "front wheels vertical, antiphase", "rear_vertical": "rear vertical",
         "front_vertical_inphase": "front wheels vertical, in phase"}


def test_multibody_root_locus_shows_the_eight_fig13_modes(dash):
    page = dash.page
    dash.open("root-locus", preset="ttw16_ct29")
    traces = dash.wait_plot("#rl-plot", predicate="d.data.some(t => t.meta && t.meta.mode === 'front_torsion')")
    modes = {t["meta"]["mode"] for t in traces if t["meta"]}
    assert set(FIG13) <= modes, sorted(modes)
    assert not any(m.startswith("neutral") for m in modes), "neutral modes are hidden by default"
    eight = [t for t in traces if t["meta"] and t["meta"]["mode"] in FIG13]
    assert all(t["meta"]["vehicle"] == "ttw16_ct29" for t in eight)
    for mode in FIG13:                                        # a marker per speed of the sweep
        assert sum(t["n"] for t in eight if t["meta"]["mode"] == mode) >= 43, mode
    # the legend names them, in the browser's own rendering
    legend = page.eval_on_selector("#rl-plot", "d => Array.from(d.querySelectorAll('.legend .legendtext'))"
                                               ".map(e => e.textContent).join(' | ')")
    for mode, name in FIG13.items():
        assert name in legend, (mode, legend)
    # frequencies in Hz on the y axis: the frame modes far above the wobble (README: 5.4x and 12.4x at 65 km/h)
    wobble = next(t for t in eight if t["meta"]["mode"] == "wobble")
    torsion = next(t for t in eight if t["meta"]["mode"] == "front_torsion")
    assert max(torsion["y"]) > 5 * max(wobble["y"])
    dash.shot("root-locus-multibody")
