"""GET /vehicles/{id}/report: one self-contained HTML file with the validation story and its plots."""

from __future__ import annotations

import json
import re

import pytest

API = "/api/v1"


def _data(html: str, element_id: str):
    m = re.search(rf'<script type="application/json" id="{element_id}">(.*?)</script>', html, flags=re.S)
    assert m, f"no {element_id} in the report"
    return json.loads(m.group(1))


@pytest.fixture
def compared_vehicle(client, synthetic_log_csv):
    """A ttw_ct29 vehicle with the synthetic 77 km/h log, compared at version 1 and (damping changed) version 2."""
    r = client.post(f"{API}/vehicles", json={"name": "report </script> <b>test</b>", "preset": "ttw_ct29"})
    assert r.status_code == 201, r.text
    vid = r.json()["id"]
    r = client.post(f"{API}/logs", files={"file": ("run77.csv", synthetic_log_csv, "text/csv")},
                    data={"vehicle_id": str(vid)})
    assert r.status_code == 201, r.text
    r = client.post(f"{API}/comparisons", json={"vehicle_id": vid})
    assert r.status_code in (200, 201), r.text
    r = client.post(f"{API}/vehicles/{vid}/versions", json={"parameters": {"steer_damping_Nms_per_rad": 12.0},
                                                          "note": "more steering damping"})
    assert r.status_code == 201, r.text
    return vid


def test_report_holds_the_history_versions_and_plots(client, compared_vehicle):
    vid = compared_vehicle
    r = client.get(f"{API}/vehicles/{vid}/report")
    assert r.status_code == 200, r.text
    assert r.headers["content-type"].startswith("text/html")
    assert r.headers["content-disposition"].startswith("inline; filename=\"ttw-report-")
    html = r.text
    # self-contained: plotly.js inlined, nothing loaded from elsewhere
    assert "plotly.js v" in html[:20000] or "plotly.js v" in html
    assert not re.search(r'<(script|link|img)[^>]+(src|href)=', html)
    # the vehicle's name is escaped (it holds markup and a closing script tag)
    assert "<b>test</b>" not in html and "&lt;b&gt;test&lt;/b&gt;" in html
    data = _data(html, "report-data")
    history = client.get(f"{API}/vehicles/{vid}/history").json()
    by_version = {h["version"]: h["total_error"] for h in history["versions"]}
    assert {h["version"]: h["total_error"] for h in data["history"]} == by_version
    assert len(by_version) == 2 and all(e is not None for e in by_version.values())
    assert data["versions"][1]["changed_parameters"]["steer_damping_Nms_per_rad"][1] == 12.0
    assert data["software"]["ttw"] and data["software"]["numpy"]
    assert len(data["comparisons"]) == 2 and data["comparisons"][0]["logs"][0]["log"].startswith("run77")
    figures = _data(html, "report-figures")
    assert "plot-history" in figures
    assert figures["plot-history"]["data"][-1]["y"] == [by_version[1], by_version[2]]
    assert {f"plot-comparison-{c['id']}" for c in data["comparisons"]} <= set(figures)
    for fid in figures:
        assert f'id="{fid}"' in html
    r = client.get(f"{API}/vehicles/{vid}/report", params={"download": "true"})
    assert r.headers["content-disposition"].startswith("attachment;")


def test_report_of_an_unknown_vehicle_is_404(client):
    r = client.get(f"{API}/vehicles/987654/report")
    assert r.status_code == 404
    assert "vehicle" in r.text


def test_report_of_a_vehicle_without_comparisons(client):
    vid = client.post(f"{API}/vehicles", json={"name": "Dreirad Größe 試験 \"1\"", "preset": "ttw_ct15"}).json()["id"]
    r = client.get(f"{API}/vehicles/{vid}/report")
    assert r.status_code == 200
    assert r.headers["content-disposition"] == 'inline; filename="ttw-report-Dreirad_Gr__e_____1_-v1.html"'
    assert "Dreirad Größe 試験" in r.text
    assert "No comparison yet." in r.text and "No diagnosis yet." in r.text
    assert _data(r.text, "report-figures") == {}


def test_report_formatting_doctests():
    import doctest

    from app.services import reports

    result = doctest.testmod(reports)
    assert result.attempted > 0 and result.failed == 0
