"""Mode-shape view: phasors of each mode's coordinates relative to the steer angle, and the animation advances."""

from __future__ import annotations

import cmath
import math

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.timeout(120)]


def test_phasors_match_the_api_and_the_animation_advances(dash):
    page = dash.page
    dash.open("mode-shapes", preset="ttw_ct29")
    traces = dash.wait_plot("#ms-phasors", predicate="d.data.some(t => t.meta && t.meta.mode === 'weave')")
    api = dash.server.api("POST", "/analyses/mode-shapes", {"preset": "ttw_ct29", "speed_kmh": 60})
    weave = next(m for m in api["modes"] if m["label"] == "weave")
    drawn = {t["meta"]["state"]: t for t in traces if t["meta"] and t["meta"].get("mode") == "weave"}
    assert set(drawn) == {"y", "psi", "phi", "delta"}  # coordinates only, no rates
    biggest = max(c["magnitude"] for c in weave["shape"] if c["state"] in drawn)
    for c in weave["shape"]:
        if c["state"] in drawn:
            assert drawn[c["state"]]["meta"]["phase_deg"] == pytest.approx(c["phase_deg"], abs=1e-9)
            r = page.eval_on_selector("#ms-phasors", "(d, s) => d.data.find(t => t.meta && t.meta.mode === 'weave' "
                                      "&& t.meta.state === s).r[1]", c["state"])
            assert r == pytest.approx(c["magnitude"] / biggest, rel=1e-9)
    # relative to the steer angle: delta is the reference, magnitude 1 at phase 0
    assert drawn["delta"]["meta"]["magnitude"] == pytest.approx(1.0) and abs(drawn["delta"]["meta"]["phase_deg"]) < 1e-6
    # the roll phasor's phase is arg(phi/delta) computed independently from re/im
    phi = next(c for c in weave["shape"] if c["state"] == "phi")
    assert math.degrees(cmath.phase(complex(phi["re"], phi["im"]))) == pytest.approx(drawn["phi"]["meta"]["phase_deg"], abs=1e-9)
    # no identifiers in the UI's mode table: human names (neutral modes hidden by default)
    assert "neutral" not in dash.text("#ms-modes")

    page.wait_for_function("document.querySelector('#ms-anim').dataset.frames === '24'")
    assert page.eval_on_selector("#ms-anim", "d => d.dataset.mode") == "weave"
    seen = set()
    for _ in range(30):
        seen.add(page.eval_on_selector("#ms-anim", "d => d.dataset.frame || ''"))
        if len(seen - {""}) >= 3:
            break
        page.wait_for_timeout(100)
    assert len(seen - {""}) >= 3, f"the animation did not advance: frames seen {seen}"
    x0 = page.eval_on_selector("#ms-anim", "d => d.data[1].x[1]")
    page.wait_for_timeout(350)
    assert page.eval_on_selector("#ms-anim", "d => d.data[1].x[1]") != x0  # the body moves on screen
    page.click("#ms-play")  # pause
    page.wait_for_timeout(200)
    frozen = page.eval_on_selector("#ms-anim", "d => d.dataset.frame")
    page.wait_for_timeout(400)
    assert page.eval_on_selector("#ms-anim", "d => d.dataset.frame") == frozen
    page.select_option("#ms-anim-mode", "wobble")
    page.wait_for_function("document.querySelector('#ms-anim').dataset.mode === 'wobble'")
    dash.shot("mode-shapes")


def test_speed_out_of_range_is_shown_next_to_the_field(dash):
    page = dash.page
    dash.open("mode-shapes", preset="ttw_ct29")
    dash.wait_plot("#ms-phasors")
    page.fill("#ms-speed", "5")
    page.click("#ms-run")
    page.wait_for_selector("#ms-form .field-error")
    assert "km/h" in dash.text("#ms-form .field-error")


@pytest.mark.parametrize("preset, coordinates", [
    ("meijaard2007_benchmark", {"phi", "delta"}),
    # slow set: the multibody model's views are in the default run's test_dashboard_multibody.py
    pytest.param("ttw16_ct29", {"phi", "delta", "tilt_lever"}, marks=pytest.mark.slow)])
def test_other_models(dash, preset, coordinates):
    """The Whipple bicycle (two coordinates) and the 16-DOF multibody model draw too, with their own coordinates."""
    page = dash.page
    dash.open("mode-shapes", preset=preset)
    page.fill("#ms-speed", "20")
    page.click("#ms-run")
    traces = dash.wait_plot("#ms-phasors", predicate="d.data.some(t => t.meta && t.meta.state === 'delta') && "
                            "d.layout.meta && d.layout.meta.speed_kmh === 20")
    drawn = {t["meta"]["state"] for t in traces if t["meta"]}
    assert coordinates <= drawn
    assert not any(s.endswith("_dot") for s in drawn)
    page.wait_for_function("document.querySelector('#ms-anim').dataset.frames === '24'")
