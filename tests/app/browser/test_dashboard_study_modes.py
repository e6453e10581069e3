"""Dashboard, Validation view: a shipped study loaded and compared, its per-mode table filled (issue 11).

The study is loaded as a new vehicle and compared with its logs; the per-mode table must be filled: a weave
row (the automatic Eq. 9 fit resolved the weave and the comparison matched it to the model's) for all logs but
at most one, and a wobble row for all but at most two.

The browser takes the two studies whose tables have the most gaps (``STUDIES``; measured):
``hidden_steering_coulomb_friction`` (dry friction: not the linear decay Eq. 9 describes) has no row at 45 km/h
and no wobble at 30 km/h; ``multibody_truth`` has weave rows on 4 of 5 logs (its 30 km/h record holds 0.78 s
of free decay, less than half a weave period) and no wobble row (``WOBBLE_NOT_COMPARED``). The table of every
study (``hidden_tyre_relaxation_lag`` has no row at 20 km/h, below the 30-100 km/h the fit is tested on; the
other seven have both rows for every log) is checked without the browser, on the baseline comparison of the
study's diagnosis, in tests/core/validation/test_diagnose_studies.py.
"""

from __future__ import annotations

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.timeout(240)]

STUDIES = ["hidden_steering_coulomb_friction", "multibody_truth"]
#: Studies whose measured wobble is no model mode's: the comparison (MATCH_FRACTION 50 %) does not pair them.
#: multibody_truth (measured 2026-12-15): the 16-DOF truth's wobble fits at 3.6-4.0 Hz on the 45-90 km/h logs,
#: the equivalent vehicle's is at 5.9-6.6 Hz (55-65 % away); the study exists to call for a model change.
WOBBLE_NOT_COMPARED = {"multibody_truth"}


@pytest.mark.parametrize("study", [
    # the default run takes one study (13 s of worker time each on the two-core AMD EPYC, 2026-12-25)
    pytest.param(STUDIES[0], marks=pytest.mark.slow), STUDIES[1]])
def test_per_mode_table_is_filled(dash, study):
    server = dash.server
    if not (server.has("get", "/studies") and server.has("post", "/comparisons")):
        pytest.skip("this build of the service has no studies or comparisons endpoints")
    listing = server.api("GET", "/studies")
    items = listing["items"] if isinstance(listing, dict) else listing      # the {items, total} list envelope
    if study not in {s["name"] for s in items}:
        pytest.skip(f"the service does not list the shipped study {study!r}")
    page = dash.page
    dash.open("validation", preset="ttw_ct29")
    page.wait_for_function("s => Array.from(document.querySelectorAll('#study-select option')).some(o => o.value === s)",
                           arg=study)
    page.select_option("#study-select", study)
    page.click("#study-load")
    page.wait_for_function("document.querySelector('#val-msg')?.textContent.includes('Loaded study')")
    n_logs = page.locator("#val-logs input:checked").count()
    assert n_logs >= 1
    page.click("#val-compare")
    page.wait_for_selector("#val-total", timeout=180_000)
    assert "No pole comparison" not in dash.text("#val-mode-table")
    rows = page.locator("#val-mode-table tbody tr").evaluate_all(
        "rows => rows.map(r => Array.from(r.cells).map(c => c.textContent.trim()))")
    logs = page.locator("#val-log-table tbody tr").evaluate_all("rows => rows.map(r => r.cells[0].textContent.trim())")
    assert len(logs) == n_logs
    by_log = {name: {r[1] for r in rows if r[0] == name} for name in logs}
    assert sum("weave" in labels for labels in by_log.values()) >= max(1, n_logs - 1), by_log
    if study in WOBBLE_NOT_COMPARED:
        return
    assert sum("wobble" in labels for labels in by_log.values()) >= max(1, n_logs - 2), by_log
