"""Dashboard, measured data: upload a log and see its Eq. 9 fit and poles; time histories with a log overlaid.

Reference values: the shipped example log (ttw_core/io/examples/ct29_77kmh_synthetic.csv) was made with
two modes, 2.1 Hz / decay 1.4 1/s and 7.6 Hz / decay 5.5 1/s (its header).
"""

from __future__ import annotations

import re

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.timeout(120)]


def test_upload_a_log_and_see_its_fit_residual_and_poles(dash, example_log):
    page = dash.page
    dash.open("logs", preset="ttw_ct29")
    page.set_input_files("#log-file", str(example_log))

    # a bad speed: the API's 422 is shown next to the speed field
    page.fill("#log-speed", "0")
    page.click("#log-send")
    error = page.locator("#log-upload .field-error")
    error.wait_for()
    assert "greater than 0" in error.inner_text()
    assert page.locator("#log-speed").evaluate("i => i.classList.contains('invalid')")

    page.fill("#log-speed", "77")
    page.fill("#log-name", "example CT29 77 km/h")
    page.click("#log-send")
    page.wait_for_function("document.querySelector('#log-msg')?.textContent.includes('Stored log')")
    assert page.locator("#logs-list tr.selected").inner_text().count("example CT29 77 km/h") == 1

    traces = dash.wait_plot("#fit-plot", predicate="d.data.some(t => t.meta && t.meta.source === 'residual')")
    sources = {(t["meta"] or {}).get("source") for t in traces}
    assert {"fit", "residual"} <= sources
    assert any(t["name"] == "steer_angle measured" for t in traces)
    poles = dash.wait_plot("#fit-poles", predicate="d.data.some(t => t.meta && t.meta.source === 'fit')")
    fitted = [t for t in poles if (t["meta"] or {}).get("source") == "fit"]
    at_speed = [t for t in poles if (t["meta"] or {}).get("source") == "model-at-speed"]
    assert len(fitted) == 2
    assert {t["meta"]["mode"] for t in at_speed} >= {"weave", "wobble"}
    f = sorted(t["y"][0] for t in fitted)
    real_parts = sorted(t["x"][0] for t in fitted)
    assert f == pytest.approx([2.1, 7.6], rel=0.03)
    assert real_parts == pytest.approx([-5.5, -1.4], rel=0.08)
    table = dash.text("#fit-modes")
    assert re.search(r"\b2\.(1|09\d*)\b", table) and "weave" in table
    assert "R²" in dash.text("#fit-summary")
    dash.shot("logs")

    with page.expect_download() as download:
        page.click("#fit-csv")
    text = open(download.value.path()).read()
    assert "time_s,steer_angle_observed_deg,steer_angle_fitted_deg,steer_angle_residual_deg" in text


def test_time_history_of_the_steering_pulse_with_a_measured_log(dash, example_log):
    # the same bytes may be stored already by another test of the session: a second copy on purpose
    log = dash.server.upload_log(example_log, 77, name="overlay CT29 77 km/h", allow_duplicate="true")
    page = dash.page
    dash.open("time-histories", preset="ttw_ct29")
    traces = dash.wait_plot("#th-plot", 3)
    assert {(t["meta"] or {}).get("channel") for t in traces} >= {"steer_angle", "tilt_lever_angle"}
    lay = dash.layout("#th-plot")
    assert lay["yaxis"]["title"]["text"] == "δ steer [deg]" and "[deg]" in lay["yaxis2"]["title"]["text"]
    assert lay["xaxis"]["title"]["text"] == "Time [s]"

    page.wait_for_function("id => Array.from(document.querySelectorAll('#th-log option')).some(o => o.value === id)",
                           arg=str(log["id"]))
    page.select_option("#th-log", str(log["id"]))
    traces = dash.wait_plot("#th-plot", 5, predicate="d.data.some(t => t.meta && t.meta.source === 'measured')")
    measured = [t for t in traces if (t["meta"] or {}).get("source") == "measured"]
    assert {t["meta"]["channel"] for t in measured} == {"steer_angle", "tilt_lever_angle"}
    # aligned to the log: its speed and the detected hit
    assert page.input_value("#th-speed") == "77"
    assert float(page.input_value("#th-start")) == pytest.approx(log["summary"]["impulse"]["time_s"], abs=1e-3)
    dash.shot("time-histories")

    # a 422 goes next to its field
    page.fill("#th-pulse", "-1")
    page.click("#th-run")
    page.locator("#th-form .field-error").wait_for()
    assert page.locator("#th-pulse").evaluate("i => i.classList.contains('invalid')")
