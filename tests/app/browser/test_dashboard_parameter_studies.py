"""Parameter-study view: a small trail x damping map (heatmap + the Re = 0 and target contours), a small
uncertainty study (histogram, quantile table) and the advisor panel, each against the API's own answer."""

from __future__ import annotations

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.timeout(240)]


def _fill(page, values: dict[str, object]) -> None:
    for selector, value in values.items():
        page.fill(selector, str(value))


def test_map_distribution_and_advice(dash):
    page = dash.page
    dash.open("parameter-studies", preset="ttw_ct29")
    page.wait_for_selector("#view-parameter-studies", state="visible")
    # a 3 x 3 map, 20-120 km/h every 10 km/h (bounded run time)
    _fill(page, {"#ps-a0": 0.015, "#ps-b0": 0.045, "#ps-n0": 3, "#ps-a1": 5, "#ps-b1": 25, "#ps-n1": 3,
                 "#ps-v0": 20, "#ps-v1": 120, "#ps-dv": 10})
    page.click("#ps-run")
    traces = dash.wait_plot("#ps-plot", min_traces=3, predicate="d.data[0].type === 'heatmap'")
    api = dash.server.api("POST", "/parameter-studies", {
        "preset": "ttw_ct29", "kind": "grid", "modes": ["weave", "wobble"],
        "speeds_kmh": {"start": 20, "stop": 120, "step": 10},
        "grid": [{"parameter": "castor_trail_m", "start": 0.015, "stop": 0.045, "num": 3},
                 {"parameter": "steer_damping_Nms_per_rad", "start": 5, "stop": 25, "num": 3}]})
    assert api["cached"] is True                      # the view's request made and stored it
    heat = traces[0]
    assert heat["y"] == [0.015, 0.03, 0.045] and heat["x"] == [5, 15, 25]
    heat["z"] = page.eval_on_selector("#ps-plot", "d => d.data[0].z")
    contours = page.eval_on_selector("#ps-plot", "d => d.data.slice(1).map(t => t.contours.start)")
    for i in range(3):
        for j in range(3):
            point = api["grid"]["points"][3 * i + j]
            assert heat["z"][i][j] == pytest.approx(max(m["value"] for m in point["max_real_part_per_s"]), rel=1e-12)
    assert [t["type"] for t in traces[1:]] == ["contour", "contour"] and contours == [0, -1]
    csv_href = page.get_attribute("#ps-csv", "href")
    assert csv_href.endswith(f"/parameter-studies/{api['id']}/download?format=csv")
    assert "stored" not in dash.text("#ps-msg")      # it ran as a job
    page.click("#ps-run")                              # the same request again: answered from the store
    page.wait_for_function("document.querySelector('#ps-msg')?.textContent.includes('(stored)')")
    page.select_option("#ps-show", "wobble")
    page.wait_for_function("document.querySelector('#ps-plot').layout.title.text.includes('wobble')")
    dash.shot("parameter-map")

    # uncertainty: 16 Latin-hypercube samples of the declared uncertainties
    _fill(page, {"#pu-n": 16})
    page.select_option("#pu-sampling", "lhs")
    page.click("#pu-run")
    bars = dash.wait_plot("#pu-plot", predicate="d.data[0].type === 'bar'")
    assert sum(bars[0]["y"]) <= 16 and "q50" in dash.text("#pu-table")

    # advisor over the same ranges (trail 15-45 mm, damping 5-25): the nominal 29 mm, 17 N m s/rad lies inside
    # them and already keeps weave and wobble at Re <= -1 1/s over 20-120 km/h (scripts/parameter_map.py)
    page.click("#da-run")
    page.wait_for_function("document.querySelector('#da-result table') !== null", timeout=120_000)
    assert "no change needed" in dash.text("#da-msg")


def test_bad_parameter_name_is_shown_next_to_the_field(dash):
    page = dash.page
    dash.open("parameter-studies", preset="ttw_ct29")
    page.fill("#ps-p0", "castor_trail_mm")
    page.click("#ps-run")
    page.wait_for_selector("#ps-form .field-error")
    assert "castor_trail_mm" in dash.text("#ps-form .field-error")
