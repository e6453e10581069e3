"""Dashboard, validation loop: a shipped study loaded, compared, diagnosed (a job with a progress bar),
the best candidate accepted, and the error history falling from version 1 to version 2.

Reference: the shipped study ``steer_damping_mismatch`` (ttw_core/validation/studies.py) is made by a truth
whose steering damping is 11 N m s/rad instead of ttw_ct29's 17; its expected verdict is ``recalibrate``
with the candidate ``steer_damping_Nms_per_rad``.
"""

from __future__ import annotations

import json

import pytest

from ttw_core.params.presets import get_preset

pytestmark = [pytest.mark.browser, pytest.mark.timeout(150)]

STUDY = "steer_damping_mismatch"
EFFECTS = ("tyre_relaxation_lag", "frame_lateral_compliance")
VALIDATION_PATHS = ("/api/v1/studies", "/api/v1/comparisons", "/api/v1/diagnoses", "/api/v1/effects",
                    "/api/v1/studies/{name}/load", "/api/v1/diagnoses/{diagnosis_id}/accept",
                    "/api/v1/vehicles/{vehicle_id}/history", "/api/v1/vehicles/{vehicle_id}/versions")


def _needs_the_validation_endpoints(server):
    missing = [p for m, p in (("post", "/comparisons"), ("post", "/diagnoses"), ("get", "/studies"),
                              ("post", "/studies/{name}/load")) if not server.has(m, p)]
    if missing:
        pytest.skip(f"this build of the service has no {', '.join(missing)} yet")
    studies = {s["name"] for s in server.api("GET", "/studies")}
    if STUDY not in studies:
        pytest.skip(f"the shipped study {STUDY!r} is not in this build (studies: {sorted(studies)})")


def test_diagnosis_of_a_shipped_study_verdict_accept_and_error_history(dash):
    _needs_the_validation_endpoints(dash.server)
    page = dash.page
    dash.open("validation", preset="ttw_ct29")
    page.wait_for_function("s => Array.from(document.querySelectorAll('#study-select option')).some(o => o.value === s)",
                           arg=STUDY)
    page.select_option("#study-select", STUDY)
    assert "11 N m s/rad" in dash.text("#study-desc")
    page.click("#study-load")
    page.wait_for_function("document.querySelector('#val-msg').textContent.includes('Loaded study')")
    assert dash.text("#vehicle-label").startswith("study")
    assert page.locator("#val-logs input:checked").count() == 5

    page.click("#val-compare")
    page.wait_for_selector("#val-total")
    baseline = float(dash.text("#val-total"))
    assert 0 < baseline < 1
    assert page.locator("#val-log-table tbody tr").count() == 5
    # per mode: a row per resolved Eq. 9 mode, or the statement that none was resolved
    assert page.locator("#val-mode-table tbody tr").count() >= 1 or "No pole comparison" in dash.text("#val-mode-table")
    assert page.locator("#val-failures li").count() >= 1  # where it fails
    dash.wait_plot("#val-windows")

    # the recalibrations of the declared uncertain parameters and two linear effects compete (every
    # candidate is another joint fit over the five logs; two effects keep the run short)
    page.click("#diag-effects-none")
    for effect in EFFECTS:
        page.check(f"#diag-effects input[value='{effect}']")
    page.click("#val-diagnose")
    badge = page.locator("#diag-verdict-badge")
    badge.wait_for(timeout=90_000)
    assert page.locator("#val-progress").get_attribute("data-job") == "1"  # the job's progress was shown
    assert badge.inner_text().lower() == "recalibrate"
    assert "steer_damping_Nms_per_rad" in dash.text("#diag-verdict")
    ranked = page.locator("#diag-candidates tbody tr").evaluate_all("rows => rows.map(r => r.dataset.candidate)")
    assert ranked[0] == "steer_damping_Nms_per_rad"
    # the two effects and one recalibration per parameter the preset declares uncertain
    declared = get_preset("ttw_ct29").params.uncertainty
    assert set(EFFECTS) <= set(ranked) and set(declared) <= set(ranked) and len(ranked) == len(EFFECTS) + len(declared)
    best = page.locator("#diag-candidates tbody tr").first

    best.locator("[data-accept]").click()
    page.wait_for_function("document.querySelector('#val-msg').textContent.startsWith('Accepted')")
    history = dash.wait_plot("#hist-plot", predicate="d.dataset.points === '2'")
    total = history[-1]
    assert total["x"] == [1, 2]
    assert total["y"][1] < 0.8 * total["y"][0]
    assert total["y"][0] == pytest.approx(baseline, rel=1e-3)
    assert "version 2" in dash.text("#vehicle-info")
    dash.shot("validation")


def test_validation_view_says_what_is_missing_without_the_endpoints(dash):
    """Against a server without the validation loop (its paths removed from /openapi.json): a clear message."""
    page = dash.page

    def without_validation(route):
        response = route.fetch()
        schema = response.json()
        for path in VALIDATION_PATHS:
            schema["paths"].pop(path, None)
        route.fulfill(response=response, body=json.dumps(schema), headers={"content-type": "application/json"})

    page.route("**/openapi.json", without_validation)
    dash.open("validation", preset="ttw_ct29")
    note = page.locator("#val-missing")
    note.wait_for()
    text = note.inner_text()
    assert "Not available on this server yet" in text
    assert "POST /api/v1/diagnoses" in text and "GET /api/v1/vehicles/{id}/history" in text
    assert page.locator("#val-diagnose").is_disabled() and page.locator("#val-compare").is_disabled()
    # the other views still work
    dash.go("root-locus")
    dash.wait_plot("#rl-plot")
