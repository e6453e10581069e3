"""Log upload by drag and drop: the channels are previewed before storing, with the estimated hit and window;
after storing, the service's detected hit and window are drawn on the same preview; a second drop of the same
bytes is recognised (409) and the stored log is offered."""

from __future__ import annotations

import uuid

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.timeout(120)]

DROP = """([name, text]) => {
  const dt = new DataTransfer();
  dt.items.add(new File([text], name, { type: "text/csv" }));
  const zone = document.querySelector("#log-drop");
  zone.dispatchEvent(new DragEvent("dragenter", { dataTransfer: dt, bubbles: true, cancelable: true }));
  zone.dispatchEvent(new DragEvent("drop", { dataTransfer: dt, bubbles: true, cancelable: true }));
}"""

#: The example log's header: "A 40 ms half-sine hit at t = 0.5 s" (ttw_core/io/examples/ct29_77kmh_synthetic.csv).
TRUE_HIT_S = 0.5


def _marks(dash):
    return dash.page.eval_on_selector("#log-preview", "d => d.layout.meta.marks")


def test_drop_preview_store_and_duplicate(dash, example_log):
    page = dash.page
    text = f"# drag-and-drop test {uuid.uuid4().hex}\n" + example_log.read_text()
    before = dash.server.api("GET", "/logs?limit=1000")["total"]
    dash.open("logs", preset="ttw_ct29")
    page.wait_for_selector("#log-drop")
    page.evaluate(DROP, ["dropped_77.csv", text])
    traces = dash.wait_plot("#log-preview", 2)
    assert {t["meta"]["channel"] for t in traces} == {"steer_angle", "tilt_lever_angle"}
    # degrees at the edge: the file's columns are in degrees, the preview shows them so
    table = dash.text("#log-preview-channels")
    assert "steer_angle_deg" in table and "tilt_lever_angle_deg" in table
    assert "77" in dash.text("#log-preview-what") and "ct29_77kmh_synthetic" in dash.text("#log-preview-what")
    estimate = _marks(dash)[0]
    assert estimate["kind"] == "estimate" and estimate["hit_s"] == pytest.approx(TRUE_HIT_S, abs=0.03)
    assert estimate["window"][0] > estimate["hit_s"]
    # nothing stored before Upload
    assert dash.server.api("GET", "/logs?limit=1000")["total"] == before
    assert page.eval_on_selector("#log-file", "i => i.files.length") == 1

    page.click("#log-send")
    page.wait_for_function("document.querySelector('#log-msg')?.textContent.includes('Stored log')")
    stored = dash.server.api("GET", "/logs?limit=1000")
    assert stored["total"] == before + 1
    log = max(stored["items"], key=lambda x: x["id"])
    page.wait_for_function("document.querySelector('#log-preview').layout.meta.marks.some(m => m.kind === 'detected')")
    detected = next(m for m in _marks(dash) if m["kind"] == "detected")
    assert detected["hit_s"] == pytest.approx(log["summary"]["impulse"]["time_s"], abs=1e-9)
    assert detected["window"] == pytest.approx(log["summary"]["free_decay_window_s"], abs=1e-9)
    assert abs(detected["hit_s"] - estimate["hit_s"]) < 0.03  # the estimate agrees with the service's detection
    dash.shot("logs-upload")

    # the same bytes again: the service answers 409, the dashboard offers the stored log
    page.evaluate(DROP, ["dropped_again.csv", text])
    page.wait_for_function("document.querySelector('#log-msg')?.textContent.includes('Previewing')")
    page.click("#log-send")
    page.wait_for_selector("#log-use-existing")
    assert f"#{log['id']}" in page.inner_text("#log-use-existing")
    page.click("#log-use-existing")
    page.wait_for_function("id => { const r = document.querySelector('#logs-list tr.selected'); return r && r.dataset.logId === id; }",
                           arg=str(log["id"]))
    assert dash.server.api("GET", "/logs?limit=1000")["total"] == before + 1


def test_an_unreadable_drop_says_why(dash):
    page = dash.page
    dash.open("logs", preset="ttw_ct29")
    page.wait_for_selector("#log-drop")
    page.evaluate(DROP, ["junk.csv", "a,b\n1,2\n"])
    page.wait_for_function("document.querySelector('#log-preview-channels')?.textContent.includes('No preview')")
    assert "time_s" in dash.text("#log-preview-channels")
