"""End to end through the REST API on the shipped synthetic studies (the validation loop): upload the
study's logs through the generic ``POST /logs``, see the base model fail (or not), diagnose (a job), check
the verdict and that it names the truth first (an effect, or the one wrong parameter for the recalibration
studies, or the model move), accept it, and see the error fall to the noise level in the history.

The studies were made by a truth that is not the code path under test (see
``ttw_core.validation.studies`` and ``ttw_core.validation.truths``): solve_ivp on the continuous
pulse at 10 kHz, decimated, quantised, with noise, drift and an offset; the vehicle is evaluated
by the linear ZOH/FOH recursion on sampled torque.

The default run takes this loop on the control (``adequate``) and on one hidden-effect study
(``add_effect``), with the expected candidate and a rival or two (``LOOP``); the same loop for a
recalibration is test_api_validation.py::test_recalibration_loop_end_to_end and for a model move
test_api_multibody.py::test_move_to_the_multibody_model_end_to_end (slow set). The reduced diagnosis of every study
(the expected candidate against its strongest rivals) is tests/core/validation/test_diagnose_studies.py.
The full diagnosis of every study (every registered effect, every declared parameter), on all its logs,
through the REST API, is marked ``slow``.
"""

from __future__ import annotations

import pytest

from helpers import API, upload_study, wait_for_job

from ttw_core.validation.studies import available_studies, load_study_meta

SHIPPED = available_studies()

#: The studies the default run takes through the loop, and the candidates their diagnoses try.
LOOP: dict[str, dict[str, list[str]]] = {
    "control": {"effects": ["rider_lean"], "recalibrate": ["Jp2_kgm2"]},
    "hidden_tyre_relaxation_lag": {"effects": ["tyre_relaxation_lag", "tyre_carcass_compliance"],
                                   "recalibrate": ["steer_damping_Nms_per_rad"]},
}
#: The kind of the expected candidate of each verdict.
KIND = {"add_effect": "effect", "recalibrate": "parameter", "change_model": "model"}


def _full_request(meta: dict) -> dict:
    """The full diagnosis: the service's defaults (every applicable effect, every declared parameter). Model
    moves are tried only when asked for: a study that calls for one asks for every move that applies (null)."""
    return {"models": None} if meta["expected_verdict"] == "change_model" else {}


def _run(client, name: str, reduced: bool) -> None:
    meta = load_study_meta(name)
    vid, _ = upload_study(client, name)
    body = {"vehicle_id": vid, **(LOOP[name] if reduced else _full_request(meta))}
    r = client.post(f"{API}/diagnoses", json=body)
    assert r.status_code == 202, r.text
    job = wait_for_job(client, r.json()["status_url"], timeout_s=600)
    assert job["state"] == "succeeded", job
    diag = job["result"]
    expected = meta["expected_verdict"]
    ranking = [(c["name"], round(c["criterion_difference"], 1), round(c["error_after"], 4)) for c in diag["candidates"]]
    assert diag["verdict"] == expected, (diag["explanation"], ranking)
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
    assert best["name"] == meta["expected_candidate"], ranking
    assert best["kind"] == KIND[expected] and not best["rejected"]
    for key, true_value in meta["truth_parameters"].items():   # the wrong parameter, found again
        se = best["standard_errors"][key]
        assert abs(best["values"][key] - true_value) < max(5 * se, 0.02 * abs(true_value)), (best, true_value)
    acc = client.post(f"{API}/diagnoses/{diag['id']}/accept", json={"candidate": best["name"]})
    assert acc.status_code == 201, acc.text
    hist = client.get(f"{API}/vehicles/{vid}/history").json()
    errors = [h["total_error"] for h in hist["versions"]]
    assert len(errors) == 2 and errors[1] < errors[0]
    if expected == "change_model":   # the vehicle is now of the new model, without the old preset
        vehicle = client.get(f"{API}/vehicles/{vid}").json()
        assert vehicle["model"] == best["model"] == hist["versions"][1]["model"] and vehicle["preset"] is None
    assert errors[1] < 1.3 * floor, (errors, floor)   # down to the noise level


@pytest.mark.parametrize("name", sorted(LOOP))
def test_study_end_to_end_reduced(client, name):
    _run(client, name, reduced=True)


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED)
def test_study_end_to_end_full_diagnosis(client, name):
    _run(client, name, reduced=False)
