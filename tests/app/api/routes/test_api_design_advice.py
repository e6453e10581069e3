"""Design advice through the REST API: a job with a known answer, its stored result, the list,
and 422s that name the field."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize

from helpers import API, assert_422_at, wait_for_job

from ttw_core.models import build_model
from ttw_core.params.presets import get_preset
from ttw_core.stability import eigen_sweep

URL = f"{API}/design-advice"
BODY = {"preset": "ttw_ct29", "parameters": {"steer_damping_Nms_per_rad": 5.0},
        "speeds_kmh": {"start": 20, "stop": 120, "step": 10},
        "target": {"modes": ["wobble"], "min_decay_rate_per_s": 4.0},
        "variables": [{"parameter": "steer_damping_Nms_per_rad", "low": 0, "high": 40, "cost_per_unit": 1}],
        "n_starts": 2}


def _worst_wobble(c: float) -> float:
    p = get_preset("ttw_ct29")
    m = build_model(p.model, p.params.with_overrides(steer_damping_Nms_per_rad=c))
    mode = eigen_sweep(m, np.arange(20, 121, 10) / 3.6, critical_speeds=False).mode("wobble")
    return float(np.max(np.maximum(mode.eigenvalues.real, mode.partner.real)))


def test_advice_end_to_end(client):
    r = client.post(URL, json=BODY)
    assert r.status_code == 202, r.text
    job = wait_for_job(client, r.json()["status_url"], timeout_s=60)
    assert job["state"] == "succeeded", job
    res = job["result"]
    c_star = scipy.optimize.brentq(lambda c: _worst_wobble(c) + 4.0, 5.0, 40.0, xtol=1e-10)
    (value,) = res["values"]
    assert res["feasible"] and value["nominal"] == 5.0
    assert value["advised"] == pytest.approx(c_star, abs=1e-3) and res["cost"] == pytest.approx(c_star - 5.0, abs=1e-3)
    assert res["nominal_margins"][0]["margin"] < 0 <= res["worst_margin"] + 1e-3
    assert res["margins"][0]["mode"] == "wobble" and "SLSQP" in res["method"]
    got = client.get(f"{URL}/{res['id']}")
    assert got.status_code == 200 and got.json()["values"] == res["values"]
    again = client.post(URL, json=BODY)
    assert again.status_code == 200 and again.json()["cached"] is True
    listing = client.get(URL).json()
    assert listing["total"] == 1 and listing["items"][0]["id"] == res["id"]


def test_infeasible_ranges_are_an_answer_not_an_error(client):
    body = {**BODY, "variables": [{"parameter": "steer_damping_Nms_per_rad", "low": 0, "high": 8}]}
    job = wait_for_job(client, client.post(URL, json=body).json()["status_url"], timeout_s=60)
    res = job["result"]
    assert job["state"] == "succeeded" and res["feasible"] is False
    assert res["values"][0]["advised"] == pytest.approx(8.0, abs=1e-6) and res["worst_margin"] < 0


@pytest.mark.parametrize("change, loc", [
    ({"variables": [{"parameter": "steer_damping", "low": 0, "high": 40}]}, ("body", "variables", 0, "parameter")),
    ({"variables": [{"parameter": "steer_damping_Nms_per_rad", "low": -5, "high": 40}]}, ("body", "variables", 0, "low")),
    ({"variables": [{"parameter": "steer_damping_Nms_per_rad", "low": 10, "high": 5}]}, ("body", "variables", 0, "high")),
    ({"variables": [{"parameter": "steer_damping_Nms_per_rad", "low": 0, "high": 5, "cost_per_unit": 0}]},
     ("body", "variables", 0, "cost_per_unit")),
    ({"target": {"modes": ["wobble", "shimmy"], "min_decay_rate_per_s": 1}}, ("body", "target", "modes", 1)),
    ({"target": {"modes": ["wobble"]}}, ("body", "target")),
    ({"speeds_kmh": [5, 50]}, ("body", "speeds_kmh", 0)),
])
def test_bad_requests_are_422_naming_the_field(client, change, loc):
    before = client.get(f"{API}/jobs").json()["total"]
    assert_422_at(client.post(URL, json={**BODY, **change}), *loc)
    assert client.get(f"{API}/jobs").json()["total"] == before


def test_unknown_ids(client):
    assert client.get(f"{URL}/{'a' * 64}").status_code == 404
    assert client.get(f"{URL}/nothex").status_code == 422
