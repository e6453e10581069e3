"""Parameter studies through the REST API: a job, its stored result, CSV/JSON downloads, the
list, and 422s that name the field (and create no job)."""

from __future__ import annotations

import csv
import io

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers import API, assert_422_at, wait_for_job

from ttw_core.models import build_model
from ttw_core.params.presets import get_preset
from ttw_core.stability import eigen_sweep

URL = f"{API}/parameter-studies"

GRID = {"preset": "ttw_ct29", "kind": "grid", "modes": ["weave", "wobble"],
        "speeds_kmh": {"start": 20, "stop": 120, "step": 10},
        "grid": [{"parameter": "castor_trail_m", "values": [0.015, 0.046]},
                 {"parameter": "steer_damping_Nms_per_rad", "start": 0, "stop": 30, "num": 3}]}
UNC = {"preset": "ttw_ct29", "kind": "uncertainty", "modes": ["weave", "wobble"],
       "speeds_kmh": {"start": 30, "stop": 120, "step": 10},
       "uncertainty": {"n_samples": 16, "sampling": "lhs", "damping_speeds_kmh": [65],
                       "distributions": [{"parameter": "steer_damping_Nms_per_rad", "kind": "uniform",
                                          "low": 12, "high": 22}]}}


def _run(client, body):
    r = client.post(URL, json=body)
    assert r.status_code == 202, r.text
    job = wait_for_job(client, r.json()["status_url"], timeout_s=60)
    assert job["state"] == "succeeded", job
    return job["result"]


def test_grid_study_end_to_end(client):
    res = _run(client, GRID)
    g = res["grid"]
    assert g["shape"] == [2, 3] and [a["unit"] for a in g["axes"]] == ["m", "N m s/rad"]
    assert g["axes"][1]["values"] == [0.0, 15.0, 30.0]
    # point (46 mm, 15 Nms/rad) against a direct sweep of that vehicle
    p = get_preset("ttw_ct29")
    m = build_model(p.model, p.params.with_overrides(castor_trail_m=0.046, steer_damping_Nms_per_rad=15.0))
    sw = eigen_sweep(m, np.arange(20, 121, 10) / 3.6)
    point = g["points"][4]
    assert point["values"] == [0.046, 15.0]
    for item in point["max_real_part_per_s"]:
        mode = sw.mode(item["mode"])
        assert_allclose(item["value"], np.maximum(mode.eigenvalues.real, mode.partner.real).max(), atol=1e-9)
    # 15 mm, no damper: the wobble turns unstable in the band; the stable band ends at its critical speed
    p0 = g["points"][0]
    assert p0["max_real_part_per_s"][1]["value"] > 0
    crit = [c["speed_kmh"] for c in p0["critical_speeds"] if c["mode"] == "wobble" and c["direction"] == "destabilising"]
    assert len(crit) == 1 and p0["stable_bands_kmh"] == [[20.0, pytest.approx(crit[0], abs=1e-9)]]

    # stored: GET by id, repeat POST answers 200 cached, list, downloads
    got = client.get(f"{URL}/{res['id']}")
    assert got.status_code == 200 and got.json()["cached"] is True and got.json()["grid"] == g
    again = client.post(URL, json=GRID)
    assert again.status_code == 200 and again.json()["cached"] is True
    listing = client.get(URL).json()
    assert listing["total"] == 1 and listing["items"][0]["id"] == res["id"]
    assert listing["items"][0]["kind"] == "grid" and listing["items"][0]["state"] == "succeeded"
    text = client.get(f"{URL}/{res['id']}/download", params={"format": "csv"})
    assert text.status_code == 200 and text.headers["content-type"].startswith("text/csv")
    rows = list(csv.reader(io.StringIO(text.text)))
    assert rows[0][:2] == ["castor_trail_m [m]", "steer_damping_Nms_per_rad [N m s/rad]"] and len(rows) == 1 + 6
    assert float(rows[5][2]) == pytest.approx(point["max_real_part_per_s"][0]["value"])
    js = client.get(f"{URL}/{res['id']}/download", params={"format": "json"})
    assert "attachment" in js.headers["content-disposition"] and js.json()["grid"] == g


def test_uncertainty_study_end_to_end(client):
    res = _run(client, UNC)
    u = res["uncertainty"]
    assert u["n_samples"] == 16 and u["n_invalid"] == 0 and "correlation ratio" in u["sensitivity_estimator"]
    out = {o["key"]: o for o in u["outputs"]}
    wob = out["damping_ratio:wobble@65"]
    assert wob["speed_kmh"] == 65 and sum(wob["histogram"]["counts"]) == 16
    assert wob["sensitivity"][0]["parameter"] == "steer_damping_Nms_per_rad" and wob["sensitivity"][0]["first_order"] > 0.9
    assert 65.0 in res["speeds_kmh"]
    assert [q["q"] for q in wob["quantiles"]] == [0.05, 0.25, 0.5, 0.75, 0.95]
    rows = list(csv.reader(io.StringIO(client.get(f"{URL}/{res['id']}/download").text)))
    assert rows[0][0] == "steer_damping_Nms_per_rad" and len(rows) == 17
    k = rows[0].index("damping_ratio:wobble@65")
    column = sorted(float(r[k]) for r in rows[1:])
    assert column == pytest.approx(sorted(v[k - 1] for v in u["samples"]["values"]), rel=1e-15)
    assert np.quantile(column, 0.5) == pytest.approx(wob["quantiles"][2]["value"], rel=1e-12)


def test_declared_uncertainties_are_the_default(client):
    body = {**UNC, "uncertainty": {"n_samples": 8, "sampling": "sobol"}, "modes": ["wobble"]}
    res = _run(client, body)
    u = res["uncertainty"]
    assert {d["parameter"] for d in u["distributions"]} == set(get_preset("ttw_ct29").params.uncertainty)
    assert u["n_evaluations"] == 8 * (12 + 2) and "Saltelli" in u["sensitivity_estimator"]


@pytest.mark.parametrize("change, loc", [
    ({"grid": [{"parameter": "castor_trail_mm", "values": [1, 2]}]}, ("body", "grid", 0, "parameter")),
    ({"grid": [{"parameter": "castor_trail_m", "values": [0.01, 0.7]}]}, ("body", "grid", 0, "values")),
    ({"grid": [{"parameter": "tyre_shape", "values": [1.0]}]}, ("body", "grid", 0, "parameter")),
    ({"modes": ["weave", "wibble"]}, ("body", "modes", 1)),
    ({"speeds_kmh": [20]}, ("body", "speeds_kmh")),
    ({"speeds_kmh": [5, 20, 40]}, ("body", "speeds_kmh", 0)),           # below the model's 12.6 km/h
    ({"grid": None}, ("body",)),
    ({"grid": [{"parameter": "castor_trail_m", "values": [0.02], "num": 3}]}, ("body", "grid", 0)),
])
def test_bad_grid_requests_are_422_naming_the_field(client, change, loc):
    before = client.get(f"{API}/jobs").json()["total"]
    assert_422_at(client.post(URL, json={**GRID, **change}), *loc)
    assert client.get(f"{API}/jobs").json()["total"] == before          # nothing half-stored


@pytest.mark.parametrize("change, loc", [
    ({"n_samples": 100, "sampling": "sobol"}, ("body", "uncertainty", "n_samples")),
    ({"damping_speeds_kmh": [150]}, ("body", "uncertainty", "damping_speeds_kmh", 0)),
    ({"distributions": [{"parameter": "h_m", "kind": "normal", "mean": 0.05, "sd": 0.01}]},
     ("body", "uncertainty", "distributions", 0)),
    ({"distributions": [{"parameter": "h_m", "kind": "uniform", "low": 0.6}]},
     ("body", "uncertainty", "distributions", 0)),
    ({"distributions": [{"parameter": "nope", "kind": "uniform", "low": 0, "high": 1}]},
     ("body", "uncertainty", "distributions", 0)),
])
def test_bad_uncertainty_requests_are_422_naming_the_field(client, change, loc):
    body = {**UNC, "uncertainty": {**UNC["uncertainty"], **change}}
    assert_422_at(client.post(URL, json=body), *loc)


def test_size_limits_are_422_naming_the_field(make_client):
    client = make_client(max_study_points=5, max_study_eigen_analyses=1000)
    assert_422_at(client.post(URL, json=GRID), "body", "grid")                       # 6 points > 5
    big = {**UNC, "uncertainty": {**UNC["uncertainty"], "n_samples": 200}}
    r = client.post(URL, json=big)
    assert_422_at(r, "body", "uncertainty", "n_samples")
    assert "TTW_MAX_STUDY" in r.text


def test_unknown_and_malformed_ids(client):
    assert client.get(f"{URL}/{'0' * 64}").status_code == 404
    assert client.get(f"{URL}/{'0' * 64}/download").status_code == 404
    assert client.get(f"{URL}/xyz").status_code == 422
    assert client.get(URL).json() == {"items": [], "total": 0, "limit": 100, "offset": 0}


def test_chunks_go_through_the_job_engine_map(client, monkeypatch):
    """Grid points are handed to app.services.parallel.parallel_map in chunks (Dask workers in a Dask job)."""
    from app.services import parameter_studies

    calls = []
    real = parameter_studies.parallel_map

    def recording(fn, items, *, progress=None):
        items = list(items)
        calls.append(len(items))
        return real(fn, items, progress=progress)

    monkeypatch.setattr(parameter_studies, "parallel_map", recording)
    body = {**GRID, "speeds_kmh": [30, 60, 90],
            "grid": [{"parameter": "castor_trail_m", "start": 0.01, "stop": 0.05, "num": 5},
                     {"parameter": "steer_damping_Nms_per_rad", "start": 5, "stop": 35, "num": 4}]}
    res = _run(client, body)
    assert len(res["grid"]["points"]) == 20 and calls == [2]              # 16 points per chunk
