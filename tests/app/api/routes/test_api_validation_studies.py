"""End to end through the REST API, on every shipped synthetic study (issue: the validation
loop, step 5): upload the study's logs, see the base model fail (or not), diagnose, check the
verdict names the hidden effect first (``adequate`` / ``recalibrate`` for the control cases),
accept it, and see the error fall to the noise level in the history.

The studies were made by a truth that is not the code path under test (see
``ttw_core.validation.studies``): solve_ivp on the continuous pulse at 10 kHz, decimated,
quantised, with noise, drift and an offset; the vehicle is evaluated by the linear ZOH/FOH
recursion on sampled torque.
"""

from __future__ import annotations

import pytest

from conftest import API, wait_for_job
from test_api_validation import _upload_study

from ttw_core.validation.studies import available_studies, load_study_meta

STUDIES = available_studies()


@pytest.mark.parametrize("name", STUDIES)
def test_study_end_to_end(client, name):
    meta = load_study_meta(name)
    vid, log_ids = _upload_study(client, name)
    r = client.post(f"{API}/diagnoses", json={"vehicle_id": vid})
    assert r.status_code == 202, r.text
    job = wait_for_job(client, r.json()["status_url"], timeout_s=300)
    assert job["state"] == "succeeded", job
    diag = job["result"]
    expected = meta["expected_verdict"]
    assert diag["verdict"] == expected, diag["explanation"]
    hist = client.get(f"{API}/vehicles/{vid}/history").json()
    before = hist["versions"][0]["total_error"]
    assert before is not None
    floor = diag["noise_floor"]
    if expected == "adequate":
        assert before < 1.35 * floor          # the base model already explains the logs
        return
    # the base model fails visibly: its error is well above what noise alone leaves
    assert before > 1.2 * floor, (before, floor)
    best = diag["candidates"][0]
    assert best["name"] == meta["expected_candidate"], [(c["name"], c["criterion_difference"]) for c in diag["candidates"]]
    acc = client.post(f"{API}/diagnoses/{diag['id']}/accept", json={"candidate": best["name"]})
    assert acc.status_code == 201, acc.text
    hist = client.get(f"{API}/vehicles/{vid}/history").json()
    errors = [h["total_error"] for h in hist["versions"]]
    assert len(errors) == 2 and errors[1] < errors[0]
    assert errors[1] < 1.3 * floor, (errors, floor)   # down to the noise level
