"""Diagnosis cases with recalibration candidates only; the studies with hidden effects are in
test_studies.py.

``test_control_is_adequate`` and ``test_parameter_mismatch_asks_for_recalibration`` try every parameter the
preset declares uncertain (33 s of worker time on the two-core AMD EPYC, 2026-12-25): they are in the slow set.
Their smaller versions in the default run are the reduced diagnoses of the same two studies
(tests/core/validation/test_diagnose_studies.py, ``control`` and ``steer_damping_mismatch``)."""

from __future__ import annotations

import json

import pytest

from ttw_core.validation import compare, diagnose
from ttw_core.validation import studies as S


@pytest.fixture(scope="module")
def control():
    spec = S.STUDIES["control"]
    return S.vehicle_model(spec), S.generate(spec)


@pytest.fixture(scope="module")
def mismatch():
    spec = S.STUDIES["steer_damping_mismatch"]
    return S.vehicle_model(spec), S.generate(spec)


@pytest.mark.slow
def test_control_is_adequate(control):
    model, logs = control
    d = diagnose(model, logs, effects=[])
    assert d.verdict == "adequate", d.explanation
    assert all(c.delta_bic > -10 for c in d.candidates)
    json.dumps(d.to_dict())


@pytest.mark.slow
def test_parameter_mismatch_asks_for_recalibration(mismatch):
    model, logs = mismatch
    d = diagnose(model, logs, effects=[])
    assert d.verdict == "recalibrate", d.explanation
    best = d.candidates[0]
    assert best.kind == "parameter" and best.name == "steer_damping_Nms_per_rad"
    v, se = best.values["steer_damping_Nms_per_rad"], best.standard_errors["steer_damping_Nms_per_rad"]
    assert v == pytest.approx(11.0, abs=max(4 * se, 0.2))
    assert best.error_after < d.baseline.total_error
    assert best.error_after < 1.3 * d.baseline.noise_floor


def test_comparison_reports_where_the_model_fails(mismatch):
    model, logs = mismatch
    c = compare(model, logs)
    assert c.total_error > 1.3 * c.noise_floor
    assert c.failures, "a failing model must say where"
    assert any("steer_angle" in f for f in c.failures)
    d = c.to_dict()
    assert {"total_error", "noise_floor", "logs", "failures"} <= set(d)
    json.dumps(d)
    after = compare(model, logs, calibrate=["steer_damping_Nms_per_rad"])
    assert after.total_error < c.total_error


def test_a_recalibration_verdict_names_its_parameter_once():
    """Issue 14: "Recalibrate X to X = 11 +- 0.021" named the parameter twice."""
    from ttw_core.validation.diagnose import _fmt_values

    class C:
        name = "steer_damping_Nms_per_rad"
        values = {"steer_damping_Nms_per_rad": 11.013}
        standard_errors = {"steer_damping_Nms_per_rad": 0.021}
        priors = {}

    assert _fmt_values(C, bare=True) == "11.01 +- 0.021"
    assert _fmt_values(C) == "steer_damping_Nms_per_rad = 11.01 +- 0.021"
    C.values = {"a": 1.0, "b": 2.0}
    C.standard_errors = {"a": 0.1, "b": 0.2}
    assert _fmt_values(C, bare=True) == "a = 1 +- 0.1, b = 2 +- 0.2"
