"""Dashboard, stability views: vehicle form with the API's 422 next to the field, root locus, decay rate.

Reference values: ttw_ct29's weave becomes stable at 16.94 km/h, and ttw_ct46 is stable (every mode)
between 20.46 and 37.70 km/h (README, "sharp71_equivalent against the paper", from
scripts/compare_with_paper.py).
"""

from __future__ import annotations

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.timeout(120)]


def test_root_locus_of_ttw_ct29_shows_weave_and_wobble_and_overlays(dash):
    page = dash.page
    dash.open("root-locus", preset="ttw_ct29")
    traces = dash.wait_plot("#rl-plot", predicate="d.data.some(t => t.meta && t.meta.mode === 'wobble')")
    modes = {t["meta"]["mode"] for t in traces}
    assert {"weave", "wobble"} <= modes
    assert not any(m.startswith("neutral") for m in modes), "neutral modes are hidden by default"
    lay = dash.layout("#rl-plot")
    assert "Real part" in lay["xaxis"]["title"]["text"] and "[1/s]" in lay["xaxis"]["title"]["text"]
    assert "Frequency" in lay["yaxis"]["title"]["text"] and "[Hz]" in lay["yaxis"]["title"]["text"]
    weave = next(t for t in traces if t["meta"]["mode"] == "weave")
    wobble = next(t for t in traces if t["meta"]["mode"] == "wobble")
    assert weave["n"] == 43  # 15, 17.5, ..., 120 km/h: one marker per speed
    assert weave["colour"] != wobble["colour"]
    assert "16.94" in dash.text("#rl-critical") and "weave" in dash.text("#rl-critical")

    # hover names speed, mode, frequency and damping ratio
    template = page.eval_on_selector("#rl-plot", "d => d.data.find(t => t.meta.mode === 'weave').hovertemplate")
    assert all(word in template for word in ("km/h", "Hz", "ζ", "customdata[1]"))

    # castor trails overlaid: the other presets, same colour per mode, another symbol per vehicle
    page.check("#rl-overlays input[value='preset:ttw_ct15']")
    page.check("#rl-overlays input[value='preset:ttw_ct46']")
    page.click("#rl-run")
    traces = dash.wait_plot("#rl-plot", predicate="new Set(d.data.map(t => t.meta.vehicle)).size === 3")
    weaves = [t for t in traces if t["meta"]["mode"] == "weave"]
    assert {t["meta"]["vehicle"] for t in weaves} == {"ttw_ct29", "ttw_ct15", "ttw_ct46"}
    assert len({t["colour"] for t in weaves}) == 1 and len({t["symbol"] for t in weaves}) == 3
    dash.shot("root-locus")

    with page.expect_download() as download:
        page.click("#rl-csv")
    lines = open(download.value.path()).read().splitlines()
    assert lines[0] == "vehicle,model,mode,speed_kmh,re_per_s,im_per_s,frequency_hz,damping_ratio"
    assert any(line.startswith("ttw_ct46,sharp71_equivalent,wobble,") for line in lines)

    # castor trails of this vehicle (parameter overrides), instead of the presets
    page.uncheck("#rl-overlays input[value='preset:ttw_ct15']")
    page.uncheck("#rl-overlays input[value='preset:ttw_ct46']")
    page.fill("#rl-trails", "15, 46")
    page.click("#rl-run")
    traces = dash.wait_plot("#rl-plot", predicate="d.data.some(t => t.meta.vehicle === 'ttw_ct29, trail 46 mm')")
    assert {t["meta"]["vehicle"] for t in traces} == {"ttw_ct29", "ttw_ct29, trail 15 mm", "ttw_ct29, trail 46 mm"}


def test_a_long_sweep_runs_as_a_job_with_a_progress_bar(dash):
    """Above TTW_SYNC_SPEEDS_LIMIT (2000) speeds the API answers 202; the view follows the job."""
    page = dash.page
    dash.open("root-locus", preset="ttw_ct15")
    dash.wait_plot("#rl-plot")
    page.fill("#rl-step", "0.04")  # 15-120 km/h: 2626 speeds
    page.click("#rl-run")
    dash.wait_plot("#rl-plot", predicate="d.data[0].x.length === 2626")
    assert page.locator("#rl-progress").get_attribute("data-job") == "1"
    assert page.locator("#rl-progress").is_hidden()


def test_decay_rate_marks_critical_speeds_and_shades_stable_bands(dash):
    page = dash.page
    dash.open("root-locus", preset="ttw_ct46")
    dash.wait_plot("#rl-plot")
    dash.go("decay-rate")
    page.check("#dr-overlays input[value='preset:ttw_ct29']")
    page.click("#dr-run")
    traces = dash.wait_plot("#dr-plot", predicate="new Set(d.data.map(t => t.meta.vehicle)).size === 2")
    assert {"weave", "wobble", "capsize"} <= {t["meta"]["mode"] for t in traces}
    lay = dash.layout("#dr-plot")
    assert lay["xaxis"]["title"]["text"] == "Speed [km/h]" and "[1/s]" in lay["yaxis"]["title"]["text"]
    bands = [s for s in lay["shapes"] if s["type"] == "rect"]
    assert len(bands) == 1
    assert bands[0]["x0"] == pytest.approx(20.46, abs=0.02) and bands[0]["x1"] == pytest.approx(37.70, abs=0.02)
    lines = [s for s in lay["shapes"] if s["type"] == "line" and s["xref"] == "x"]
    assert sorted(round(s["x0"], 1) for s in lines) == [20.5, 37.7]
    assert "stable" in dash.text("#dr-bands") and "20.46–37.7 km/h stable" in dash.text("#dr-bands")
    dash.shot("decay-rate")
    with page.expect_download() as download:
        page.click("#dr-csv")
    assert open(download.value.path()).readline().strip() == "vehicle,model,mode,speed_kmh,real_part_per_s"


def test_vehicle_form_shows_the_api_422_next_to_the_field_and_stores_a_vehicle(dash):
    page = dash.page
    dash.open("vehicle", preset="ttw_ct29")
    trail = page.locator("#param-castor_trail_m")
    trail.wait_for()
    assert trail.input_value() == "0.029"
    # angles at the edge in degrees, with the digits the stored radians carry: Table 4's 0.1442 rad is
    # "8.262" (it read "8.26205140579")
    assert page.input_value("#param-castor_angle_rad") == "8.262"
    # each value's source (the paper's table or equation) is a column of the form
    assert "Table 1" in page.inner_text("tr[data-path='castor_trail_m'] td.src")
    assert page.locator("table.params thead th", has_text="source").count() >= 1
    trail.fill("0.9")
    page.click("#vehicle-check")
    error = page.locator("tr[data-path='castor_trail_m'] .field-error")
    error.wait_for()
    assert "less than 0.5" in error.inner_text()
    assert "marked fields" in dash.text("#vehicle-msg")
    assert page.locator(".field-error").count() == 1
    dash.shot("vehicle")

    # another vehicle: the previous one's error leaves the screen; back again, the form is clean
    dash.choose("preset:ttw_ct46")
    page.wait_for_function("document.querySelectorAll('.field-error').length === 0")
    assert page.locator("#vehicle-msg").is_hidden()
    dash.choose("preset:ttw_ct29")
    page.wait_for_function("document.querySelector('#param-castor_trail_m') && "
                           "document.querySelector('#param-castor_trail_m').value === '0.029'")
    trail.fill("0.9")
    page.click("#vehicle-check")
    error.wait_for()

    # the edit reaches the other views: a 422 there points back to the vehicle's field
    dash.go("root-locus")
    page.wait_for_function("document.querySelector('#rl-msg')?.textContent.includes('Vehicle view')")

    dash.go("vehicle")
    trail.fill("0.046")
    page.click("#vehicle-check")
    page.wait_for_function("document.querySelector('#vehicle-msg')?.textContent.startsWith('Accepted')")
    assert page.locator(".field-error").count() == 0
    page.fill("#vehicle-name", "CT29 with a 46 mm trail")
    page.click("#vehicle-save-new")
    page.wait_for_function("document.querySelector('#vehicle-label')?.textContent === 'CT29 with a 46 mm trail'")
    stored = [v for v in dash.server.api("GET", "/vehicles")["items"] if v["name"] == "CT29 with a 46 mm trail"]
    assert len(stored) == 1 and stored[0]["parameters"]["castor_trail_m"] == pytest.approx(0.046)
    assert page.eval_on_selector("#vehicle-select", "s => s.value") == f"vehicle:{stored[0]['id']}"


def test_number_formatting_and_mode_names(dash):
    """The one formatter of the dashboard (app/static/js/ui.js) and the human mode names (plots.js)."""
    dash.open(None, preset=None)
    out = dash.page.evaluate("""async () => {
      const ui = await import('/static/js/ui.js');
      const plots = await import('/static/js/plots.js');
      return {
        pm: [ui.pm(2.1, 5e-4), ui.pm(11.0, 0.021), ui.pm(21690, 62), ui.pm(-0.109, 0.02), ui.pm(1.4, null), ui.pm(7.596, 0.008)],
        fmt: [ui.fmt(8.26205140579), ui.fmt(0.0005), ui.fmt(123456), ui.fmt(null), ui.fmt(30.000000000000004)],
        conv: [ui.fmtConverted(0.1442, 180 / Math.PI), ui.fmtConverted(0.14420000000000002, 180 / Math.PI)],
        names: ['weave', 'y_mode', 'neutral_psi', 'phi_oscillation_2', 'front_torsion', 'castor'].map(plots.modeName),
      };
    }""")
    assert out["pm"] == ["2.1000 ± 0.0005", "11.000 ± 0.021", "21690 ± 60", "-0.109 ± 0.020", "1.4", "7.596 ± 0.008"]
    assert out["fmt"] == ["8.262", "5e-4", "1.235e5", "–", "30"]
    assert out["conv"] == ["8.262", "8.26205"]
    assert out["names"] == ["weave", "lateral (y) real mode", "neutral: yaw (psi)", "roll (phi) oscillation 2",
                            "front-frame torsion", "castor (real steer mode)"]
