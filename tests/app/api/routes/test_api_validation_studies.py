"""End to end through the REST API, on every shipped synthetic study (the validation loop):
upload the study's logs through the generic ``POST /logs``, see the base model fail (or not),
diagnose, check the verdict and that it names the truth first (an effect, or the one wrong
parameter for the recalibration studies), accept it, and see the error fall to the noise level
in the history.

The studies were made by a truth that is not the code path under test (see
``ttw_core.validation.studies`` and ``ttw_core.validation.truths``): solve_ivp on the continuous
pulse at 10 kHz, decimated, quantised, with noise, drift and an offset; the vehicle is evaluated
by the linear ZOH/FOH recursion on sampled torque.

Every study runs in the default run in a reduced form: the diagnosis tries the expected
candidate against the strongest rivals (``RIVALS``: the candidates that came next in the full
diagnoses, see the README) instead of every registered effect and every declared parameter.
The friction study's reduced run also uses three of its five logs (``REDUCED_LOGS``). The full
diagnosis of every study, on all its logs, is marked ``slow``.
"""

from __future__ import annotations

import pytest

from helpers import API, wait_for_job
from test_api_validation import _upload_study

from ttw_core.validation.studies import STUDIES, available_studies, load_study_meta

SHIPPED = available_studies()

#: (effects, recalibrations) tried besides the expected candidate in the reduced run
RIVALS: dict[str, tuple[list[str], list[str]]] = {
    "control": (["rider_lean", "frame_torsional_compliance"], ["Jp2_kgm2", "castor_trail_m"]),
    "steer_damping_mismatch": (["tyre_carcass_compliance", "tyre_relaxation_lag"], ["Jp1_kgm2"]),
    "hidden_frame_torsional_compliance": (["speed_dependent_steering_damping", "rider_lean"],
                                          ["steer_damping_Nms_per_rad", "Jx_kgm2"]),
    "hidden_frame_lateral_compliance": (["tyre_carcass_compliance", "tyre_relaxation_lag"],
                                        ["steer_damping_Nms_per_rad"]),
    "hidden_rider_lean": (["frame_torsional_compliance", "speed_dependent_steering_damping"],
                          ["Jxz_kgm2", "h_m", "Jx_kgm2"]),
    "hidden_tyre_relaxation_lag": (["tyre_carcass_compliance", "frame_lateral_compliance"],
                                   ["steer_damping_Nms_per_rad", "Jp1_kgm2"]),
    "hidden_steering_coulomb_friction": (["rider_arms", "frame_torsional_compliance"], ["C1gamma_per_load"]),
    "roll_inertia_mismatch": (["speed_dependent_steering_damping", "rider_lean"],
                              ["h_m", "C1alpha_per_load", "Jp1_kgm2"]),
    "front_cornering_stiffness_mismatch": (["rider_lean", "speed_dependent_steering_damping"],
                                           ["h_m", "Jx_kgm2", "C1Mz_per_load_m"]),
    # the strongest rivals of the full diagnosis (README), beside the move and its rigid-frame variant
    "multibody_truth": (["rider_arms"], ["C1alpha_per_load"]),
}
#: The model moves a study's reduced run tries (the expected one first).
MODEL_MOVES: dict[str, list[str]] = {"multibody_truth": ["ttw_multibody", "ttw_multibody.rigid_frame"]}
#: The kind of the expected candidate of each verdict.
KIND = {"add_effect": "effect", "recalibrate": "parameter", "change_model": "model"}


#: Studies whose reduced run uses only some of the logs (indices into the study's logs): the
#: nonlinear friction fits integrate every log with solve_ivp at every evaluation.
REDUCED_LOGS: dict[str, tuple[int, ...]] = {"hidden_steering_coulomb_friction": (1, 2, 3)}


def test_every_study_is_shipped_and_has_a_reduced_form():
    assert set(SHIPPED) == set(STUDIES) == set(RIVALS)
    kinds = {load_study_meta(n)["expected_verdict"] for n in SHIPPED}
    assert kinds == {"adequate", "recalibrate", "add_effect", "change_model"}
    # the recalibration studies whose truth is only a wrong inertia or tyre stiffness
    assert load_study_meta("roll_inertia_mismatch")["expected_candidate"] == "Jx_kgm2"
    assert load_study_meta("front_cornering_stiffness_mismatch")["expected_candidate"] == "C1alpha_per_load"


def _reduced_request(name: str, meta: dict) -> dict:
    effects, recal = RIVALS[name]
    effects, recal = list(effects), list(recal)
    expected = meta["expected_candidate"]
    if name in MODEL_MOVES:
        return {"effects": effects, "recalibrate": recal, "models": MODEL_MOVES[name]}
    if expected is not None:
        (effects if meta["expected_verdict"] == "add_effect" else recal).insert(0, expected)
    return {"effects": effects, "recalibrate": recal}


def _run(client, name: str, reduced: bool) -> None:
    meta = load_study_meta(name)
    vid, log_ids = _upload_study(client, name)
    body = {"vehicle_id": vid}
    if reduced:
        body.update(_reduced_request(name, meta))
        if name in REDUCED_LOGS:
            body["log_ids"] = [log_ids[i] for i in REDUCED_LOGS[name]]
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


@pytest.mark.parametrize("name", SHIPPED)
def test_study_end_to_end_reduced(client, name):
    _run(client, name, reduced=True)


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED)
def test_study_end_to_end_full_diagnosis(client, name):
    _run(client, name, reduced=False)
