"""Dashboard, Validation view: for every shipped study the per-mode table is filled (issue 11).

Each study (``ttw_core/validation/data/<study>/``, whatever studies are shipped) is loaded and compared
with its vehicle; the per-mode table must be filled: a weave row (the automatic Eq. 9 fit resolved the
weave and the comparison matched it to the model's) for all logs but at most one, and a wobble row for
all but at most two.

Measured (9 shipped studies): 7 have both rows for every log; ``hidden_steering_coulomb_friction`` (dry
friction: not the linear decay Eq. 9 describes) has no row at 45 km/h and no wobble at 30 km/h, and
``hidden_tyre_relaxation_lag`` has no row at 20 km/h (below the 30-100 km/h the fit is tested on).
"""

from __future__ import annotations

from pathlib import Path

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.timeout(240)]

DATA = Path(__file__).resolve().parents[3] / "ttw_core" / "validation" / "data"
STUDIES = sorted(p.parent.name for p in DATA.glob("*/study.json"))


@pytest.mark.parametrize("study", STUDIES)
def test_per_mode_table_is_filled_for_every_study(dash, study):
    server = dash.server
    if not (server.has("get", "/studies") and server.has("post", "/comparisons")):
        pytest.skip("this build of the service has no studies or comparisons endpoints")
    if study not in {s["name"] for s in server.api("GET", "/studies")}:
        pytest.skip(f"the service does not list the shipped study {study!r}")
    page = dash.page
    dash.open("validation", preset="ttw_ct29")
    page.wait_for_function("s => Array.from(document.querySelectorAll('#study-select option')).some(o => o.value === s)",
                           arg=study)
    page.select_option("#study-select", study)
    page.click("#study-load")
    page.wait_for_function("document.querySelector('#val-msg').textContent.includes('Loaded study')")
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
    assert sum("wobble" in labels for labels in by_log.values()) >= max(1, n_logs - 2), by_log
