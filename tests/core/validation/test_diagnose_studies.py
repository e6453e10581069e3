"""The diagnosis of every shipped study, in a reduced form (the validation loop, step 3).

Each study's logs (``ttw_core/validation/data/<study>/``, made by a truth that is not the code path under
test, see ``ttw_core.validation.studies``) are diagnosed against the study's vehicle: the expected candidate
competes with the strongest rivals (``RIVALS``: the candidates that came next in the full diagnoses, see the
README) instead of every registered effect and every declared parameter. The verdict must be the expected
one; the base model must fail visibly (or, for the control, not); the best candidate must be the truth (an
effect, the one wrong parameter, found again within its standard errors, or the model move) and bring the
error down to the noise level. The baseline comparison of the same run must hold the per-mode table the
dashboard shows (a weave row for all logs but at most one, a wobble row for all but at most two).

The default run diagnoses one study of each verdict (``DEFAULT_RUN``); the slow set the other six. Every
study's middle log is fitted in the default run (tests/core/fitting/test_eq9_study_logs.py). The full
diagnosis of every study, on all its logs, through the REST API (upload, job, accept, history), is
in the slow set (tests/app/api/routes/test_api_validation_studies.py); the default run takes that loop
through the REST API on one study of each verdict.
"""

from __future__ import annotations

import pytest

from ttw_core.validation import diagnose
from ttw_core.validation.studies import STUDIES, available_studies, load_study, vehicle_model

#: (effects, recalibrations) tried besides the expected candidate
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
#: Studies diagnosed on some of their logs (indices into the study's logs): the friction candidate integrates
#: every log with solve_ivp at every evaluation. The 45 and 60 km/h logs (measured 2026-12-15: friction first,
#: criterion -34197 against -5105 for rider_arms, error 0.115 at a noise floor of 0.115, 14 s of CPU; on the
#: 45, 60 and 75 km/h logs 28 s).
REDUCED_LOGS: dict[str, tuple[int, ...]] = {"hidden_steering_coulomb_friction": (1, 2)}
#: Studies whose measured wobble is no model mode's (the comparison pairs modes within 50 % in frequency):
#: the 16-DOF truth's wobble fits at 3.6-4.0 Hz, the equivalent vehicle's is at 5.9-6.6 Hz.
WOBBLE_NOT_COMPARED = {"multibody_truth"}
KIND = {"add_effect": "effect", "recalibrate": "parameter", "change_model": "model"}


def test_every_study_is_shipped_and_has_a_reduced_form():
    assert set(available_studies()) == set(STUDIES) == set(RIVALS)
    assert {s.expected_verdict for s in STUDIES.values()} == {"adequate", "recalibrate", "add_effect", "change_model"}
    # the recalibration studies whose truth is only a wrong inertia or tyre stiffness
    assert STUDIES["roll_inertia_mismatch"].expected_candidate == "Jx_kgm2"
    assert STUDIES["front_cornering_stiffness_mismatch"].expected_candidate == "C1alpha_per_load"


def reduced_candidates(name: str) -> dict[str, list[str]]:
    """``effects``, ``recalibrate`` and ``models`` of the reduced diagnosis of study ``name``."""
    spec = STUDIES[name]
    effects, recal = list(RIVALS[name][0]), list(RIVALS[name][1])
    if name not in MODEL_MOVES and spec.expected_candidate is not None:
        (effects if spec.expected_verdict == "add_effect" else recal).insert(0, spec.expected_candidate)
    return {"effects": effects, "recalibrate": recal, "models": MODEL_MOVES.get(name, [])}


#: One study of each verdict in the default run; the other six in the slow set (measured 2026-12-25 on the
#: two-core AMD EPYC: the ten took 150 s of worker time, these four 42 s; the dry-friction study alone 46 s).
DEFAULT_RUN = ("control", "steer_damping_mismatch", "hidden_tyre_relaxation_lag", "multibody_truth")


@pytest.mark.parametrize("name", [n if n in DEFAULT_RUN else pytest.param(n, marks=pytest.mark.slow)
                                  for n in sorted(STUDIES)])
def test_reduced_diagnosis_names_the_truth(name):
    spec = STUDIES[name]
    meta, logs = load_study(name)
    assert meta["expected_verdict"] == spec.expected_verdict and meta["expected_candidate"] == spec.expected_candidate
    logs = [logs[i] for i in REDUCED_LOGS.get(name, range(len(logs)))]
    d = diagnose(vehicle_model(spec), logs, **reduced_candidates(name))
    ranking = [(c.name, round(c.delta_bic, 1), round(c.error_after, 4)) for c in d.candidates]
    assert d.verdict == spec.expected_verdict, (d.explanation, ranking)

    base = d.baseline
    labels = [{m.label for m in lc.modes} for lc in base.logs]
    n = len(logs)
    assert sum("weave" in s for s in labels) >= max(1, n - 1), labels
    if name not in WOBBLE_NOT_COMPARED:
        assert sum("wobble" in s for s in labels) >= max(1, n - 2), labels

    floor = base.noise_floor
    if spec.expected_verdict == "adequate":
        assert base.total_error < 1.35 * floor          # the base model already explains the logs
        return
    # the base model fails visibly: its error is well above what noise alone leaves
    assert base.total_error > 1.2 * floor, (base.total_error, floor)
    best = d.candidates[0]
    assert best.name == spec.expected_candidate, ranking
    assert best.kind == KIND[spec.expected_verdict] and best.delta_bic < 0
    for key, true_value in spec.truth_parameters.items():   # the wrong parameter, found again
        se = best.standard_errors[key]
        assert abs(best.values[key] - true_value) < max(5 * se, 0.02 * abs(true_value)), (best.values, true_value)
    if spec.expected_verdict == "change_model":
        assert best.model == MODEL_MOVES[name][0]
    assert best.error_after < 1.3 * floor, (best.error_after, floor)   # down to the noise level
