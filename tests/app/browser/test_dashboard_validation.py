"""Dashboard, validation loop: a shipped study loaded, compared, diagnosed (a job with a progress bar),
the best candidate accepted, and the error history falling from version 1 to version 2.

Reference: the shipped study ``steer_damping_mismatch`` (ttw_core/validation/studies.py) is made by a truth
whose steering damping is 11 N m s/rad instead of ttw_ct29's 17; its expected verdict is ``recalibrate``
with the candidate ``steer_damping_Nms_per_rad``.
"""

from __future__ import annotations

import re

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.timeout(150)]

STUDY = "steer_damping_mismatch"
#: One effect keeps the diagnosis short; rider_arms makes the criterion worse on this study (+6756, measured
#: 2026-12-25 in the screenshots; +6748 on 2026-12-15), so the ranking holds a rejected candidate.
EFFECTS = ("rider_arms",)
#: Recalibrations asked for (the default, every parameter the preset declares uncertain, is twelve more fits;
#: the REST loop, test_api_validation.py, has the truth compete with one of them, Jp1_kgm2).
RECALIBRATE = ("steer_damping_Nms_per_rad",)


def _items(body):
    return body["items"] if isinstance(body, dict) else body


def test_diagnosis_of_a_shipped_study_verdict_accept_and_error_history(dash, context):
    studies = {s["name"] for s in _items(dash.server.api("GET", "/studies"))}
    assert STUDY in studies
    page = dash.page
    dash.open("validation", preset="ttw_ct29")
    page.wait_for_function("s => Array.from(document.querySelectorAll('#study-select option')).some(o => o.value === s)",
                           arg=STUDY)
    page.select_option("#study-select", STUDY)
    assert "11 N m s/rad" in dash.text("#study-desc")
    # the button says what it does: the study becomes a new stored vehicle
    assert "new vehicle" in dash.text("#study-load").lower()
    page.click("#study-load")
    page.wait_for_function("document.querySelector('#val-msg')?.textContent.includes('Loaded study')")
    assert "new vehicle" in dash.text("#val-msg")
    assert dash.text("#vehicle-label").startswith("study")
    assert page.locator("#val-logs input:checked").count() == 5

    page.click("#val-compare")
    page.wait_for_selector("#val-total")
    baseline = float(dash.text("#val-total"))
    assert 0 < baseline < 1
    assert page.locator("#val-log-table tbody tr").count() == 5
    # per mode: a row per resolved Eq. 9 mode, or the statement that none was resolved
    assert page.locator("#val-mode-table tbody tr").count() >= 1 or "No pole comparison" in dash.text("#val-mode-table")
    # where it fails: grouped by log and channel, worst first, a few lines each
    groups = page.locator("#val-failures .failure-group").evaluate_all(
        "gs => gs.map(g => [g.dataset.log, g.dataset.channel, g.querySelectorAll(':scope > ul > li').length])")
    assert groups and len({(g[0], g[1]) for g in groups}) == len(groups)
    assert all(1 <= g[2] <= 3 for g in groups)
    dash.wait_plot("#val-windows")

    # a recalibration and an effect compete (every candidate is another joint fit over the five logs;
    # two keep the run short)
    page.click("#diag-effects-none")
    for effect in EFFECTS:
        page.check(f"#diag-effects input[value='{effect}']")
    page.fill("#diag-recal", ", ".join(RECALIBRATE))
    page.click("#val-diagnose")
    badge = page.locator("#diag-verdict-badge")
    badge.wait_for(timeout=90_000)
    assert page.locator("#val-progress").get_attribute("data-job") == "1"  # the job's progress was shown
    assert badge.inner_text().lower() == "recalibrate"
    verdict = dash.text("#diag-verdict-text")
    # named once ("Recalibrate X to X = 11 +- 0.021" repeated it), the value rounded to its standard error
    assert verdict.startswith("Recalibrate steer_damping_Nms_per_rad to ") and verdict.count("steer_damping_Nms_per_rad") == 1
    assert " ± " in verdict
    ranked = page.locator("#diag-candidates tbody tr").evaluate_all("rows => rows.map(r => r.dataset.candidate)")
    assert ranked[0] == "steer_damping_Nms_per_rad"
    # the two effects and one recalibration per parameter asked for
    assert sorted(ranked) == sorted([*EFFECTS, *RECALIBRATE])

    # rejected candidates: greyed with the reason; accepting one asks first (cancelled here: nothing stored)
    rows = page.locator("#diag-candidates tbody tr").evaluate_all(
        "rows => rows.map(r => [r.dataset.candidate, r.classList.contains('rejected'), r.cells[2].textContent])")
    rejected = [r for r in rows if r[1]]
    assert "rider_arms" in [r[0] for r in rejected]
    assert all("rejected:" in r[2] for r in rejected) and not rows[0][1]
    name = rejected[0][0]
    button = page.locator(f"#diag-candidates tr[data-candidate='{name}'] [data-accept]")
    assert "anyway" in button.inner_text()
    vid = int(page.eval_on_selector("#vehicle-select", "s => s.value").split(":")[1])
    button.click()
    page.wait_for_selector("#confirm-dialog[open]")
    assert name in dash.text("#confirm-dialog .confirm-text")
    page.click("#confirm-dialog button[value='no']")
    page.wait_for_function("document.querySelector('#val-msg')?.textContent.includes('not accepted')")
    assert dash.server.api("GET", f"/vehicles/{vid}")["version"] == 1

    best = page.locator("#diag-candidates tbody tr").first
    best.locator("[data-accept]").click()
    page.wait_for_function("document.querySelector('#val-msg')?.textContent.startsWith('Accepted')")
    history = dash.wait_plot("#hist-plot", predicate="d.dataset.points === '2'")
    total = history[-1]
    assert total["x"] == [1, 2]
    assert total["y"][1] < 0.8 * total["y"][0]
    assert total["y"][0] == pytest.approx(baseline, rel=1e-3)
    assert "version 2" in dash.text("#vehicle-info")
    dash.shot("validation")

    # the study report: one HTML file that opens with the network blocked and holds the plots
    with context.expect_page() as popup:
        page.click("#val-report")
    report = popup.value
    report.route("**/*", lambda route: route.continue_() if route.request.url.startswith(dash.server.url)
                 else route.abort("internetdisconnected"))
    report.wait_for_load_state()
    html = report.content()
    offline = context.new_page()
    try:
        offline.route("**/*", lambda route: route.abort("internetdisconnected"))
        offline.set_content(html)  # no server at all: the file on its own
        offline.wait_for_function("document.body.dataset.plots && Number(document.body.dataset.plots) >= 3")
        assert offline.evaluate("typeof Plotly.version") == "string"
        plots = offline.evaluate("Array.from(document.querySelectorAll('.plot')).filter(d => d.data).map(d => d.id)")
        assert "plot-history" in plots and any(p.startswith("plot-diagnosis-") for p in plots)
        hist = offline.evaluate("document.getElementById('plot-history').data.slice(-1)[0].y")
        assert hist == pytest.approx(total["y"], rel=1e-9)
        assert "steer_damping_Nms_per_rad" in offline.inner_text("#list-accepted")
    finally:
        offline.close()
        report.close()

    # time histories, version against version: the same log with the simulation of each version
    dash.go("time-histories")
    page.check("#th-versions")
    traces = dash.wait_plot("#th-plot", predicate="d.data.filter(t => t.meta && t.meta.source === 'version').length >= 4")
    versions = [t for t in traces if (t["meta"] or {}).get("source") == "version"]
    assert sorted({t["meta"]["version"] for t in versions}) == [1, 2]
    assert {(t["meta"] or {}).get("source") for t in traces} >= {"measured", "version"}
    assert all(t["meta"].get("pulse") for t in versions)  # each version driven by its comparison's fitted pulse
    # the error falling is visible in the signal: version 2's steer angle is closer to the measurement
    rms = page.evaluate("""() => {
      const d = document.querySelector('#th-plot').data;
      const meas = d.find(t => t.meta && t.meta.source === 'measured' && t.meta.channel === 'steer_angle');
      const out = {};
      for (const t of d.filter(t => t.meta && t.meta.source === 'version' && t.meta.channel === 'steer_angle')) {
        let s = 0, n = 0;
        const m = new Map(meas.x.map((x, k) => [Math.round(x * 1000), meas.y[k]]));
        t.x.forEach((x, k) => { const y = m.get(Math.round(x * 1000)); if (y !== undefined && x > 0) { s += (t.y[k] - y) ** 2; n += 1; } });
        out[t.meta.version] = Math.sqrt(s / n);
      }
      return out;
    }""")
    assert rms["2"] < rms["1"]
    dash.shot("time-histories-versions")

    # a second load of the same study picks a free name instead of a 409 ("study X (k)", k >= 2: other
    # browser tests on the same server may have loaded this study already)
    first = dash.text("#vehicle-label")
    dash.go("validation")
    page.select_option("#study-select", STUDY)
    page.click("#study-load")
    page.wait_for_function("n => document.querySelector('#val-msg').textContent.includes('Loaded study') && "
                           "/ \\(\\d+\\)/.test(document.querySelector('#vehicle-label').textContent) && "
                           "document.querySelector('#vehicle-label').textContent !== n", arg=first)
    k = re.search(r" \((\d+)\)", dash.text("#val-msg"))
    assert k and int(k.group(1)) >= 2, dash.text("#val-msg")
