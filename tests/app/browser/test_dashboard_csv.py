"""CSV export in the browser (issue 12, 6): a vehicle named like a formula is written with a
leading apostrophe, so a spreadsheet shows it as text; the numbers stay numbers."""

from __future__ import annotations

import csv
import io

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.timeout(120)]


def test_decay_rate_csv_neutralises_formula_names(dash):
    name = '=HYPERLINK("http://example.invalid","x")'
    v = dash.server.api("POST", "/vehicles", {"name": name, "preset": "ttw_ct29"})
    dash.open("decay-rate", preset=None)
    dash.choose(f"vehicle:{v['id']}")
    page = dash.page
    page.fill("#dr-start", "20")
    page.fill("#dr-stop", "60")
    page.fill("#dr-step", "10")
    page.click("#dr-run")
    dash.wait_plot("#dr-plot")
    page.wait_for_selector("#dr-csv:not([disabled])")
    with page.expect_download() as info:
        page.click("#dr-csv")
    text = open(info.value.path(), encoding="utf-8").read()
    rows = list(csv.reader(io.StringIO(text)))
    assert rows[0] == ["vehicle", "model", "mode", "speed_kmh", "real_part_per_s"]
    names = {r[0] for r in rows[1:]}
    assert names == {"'" + name}
    assert any(float(r[4]) < 0 for r in rows[1:])    # negative numbers are not prefixed
    dash.server.api("DELETE", f"/vehicles/{v['id']}")  # the session's server is shared: leave no such name behind
