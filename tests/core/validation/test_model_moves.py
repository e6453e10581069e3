"""Model moves in the validation loop: the equivalent model's vehicle tries the 16-DOF multibody
model (``ttw_core.validation.model_moves``), on the shipped study whose truth is the multibody
model (nonlinear, Radau) and on the control study whose truth is the equivalent model itself."""

from __future__ import annotations

import pytest

from ttw_core.models import build_model
from ttw_core.params.presets import get_preset
from ttw_core.validation import diagnose
from ttw_core.validation.model_moves import MOVES, SHARED_FIELDS, applicable_moves, multibody_counterpart
from ttw_core.validation.studies import load_study


def _equivalent(**overrides):
    p = get_preset("ttw_ct29")
    return build_model(p.model, p.params.with_overrides(overrides) if overrides else p.params)


def test_counterpart_carries_the_shared_values_and_the_preset_uncertainty():
    eq = _equivalent(castor_trail_m=0.046, steer_damping_Nms_per_rad=12.5, C1alpha_per_load=6.5)
    mb = multibody_counterpart(eq)
    assert mb.name == "ttw_multibody" and mb.effects == ()
    assert mb.params.castor_trail_m == 0.046 and mb.params.steer_damping_Nms_per_rad == 12.5
    assert mb.params.cornering_stiffness_per_load == 6.5
    assert mb.params.uncertainty == get_preset("ttw16_ct29").params.uncertainty
    # every shared field names a field of both sets
    assert all(name in type(eq.params).model_fields for name in SHARED_FIELDS)
    assert all(dst in type(mb.params).model_fields for dst in SHARED_FIELDS.values())
    # the default equivalent vehicle maps onto the multibody preset of the same trail
    same = multibody_counterpart(_equivalent())
    assert same.params == get_preset("ttw16_ct29").params


def test_rigid_frame_move_stiffens_only_the_joint():
    eq = _equivalent()
    soft, rigid = multibody_counterpart(eq), MOVES["ttw_multibody.rigid_frame"].build(eq)
    assert rigid.params.chassis.torsional_stiffness_Nm_per_rad == pytest.approx(
        100 * soft.params.chassis.torsional_stiffness_Nm_per_rad)
    assert rigid.params.chassis.lateral_stiffness_N_per_m == pytest.approx(100 * soft.params.chassis.lateral_stiffness_N_per_m)
    assert rigid.params.model_copy(update={"chassis": soft.params.chassis}) == soft.params


def test_bad_moves_name_the_argument():
    eq = _equivalent()
    with pytest.raises(ValueError, match=r"models\[1\]: unknown model move 'nope'"):
        applicable_moves(eq, ["ttw_multibody", "nope"])
    p = get_preset("ttw16_ct29")
    mb = build_model(p.model, p.params)
    assert applicable_moves(mb) == []
    with pytest.raises(ValueError, match=r"models\[0\]: the move 'ttw_multibody' does not apply to 'ttw_multibody'"):
        applicable_moves(mb, ["ttw_multibody"])
    with pytest.raises(ValueError, match="model: no multibody counterpart of 'ttw_multibody'"):
        multibody_counterpart(mb)


def test_multibody_truth_asks_for_the_multibody_model():
    """Three of the five logs (60-90 km/h) against one rival recalibration: the move wins by far,
    refits the truth's steering damping, and halves the error (README: the full diagnosis)."""
    meta, logs = load_study("multibody_truth")
    d = diagnose(_equivalent(), logs[2:], effects=[], recalibrate=["C1alpha_per_load"], models=["ttw_multibody"])
    assert d.verdict == "change_model", d.explanation
    best = d.best
    assert best.kind == "model" and best.name == "ttw_multibody"
    assert best.values["steer_damping_Nms_per_rad"] == pytest.approx(17.0, rel=0.05)
    assert best.error_after < 0.5 * d.baseline.total_error
    assert best.error_after < 1.3 * d.baseline.noise_floor      # these three logs are detected well
    rival = d.candidate("C1alpha_per_load")
    assert best.delta_bic < rival.delta_bic - 1000
    out = best.to_dict()
    assert out["model"] == "ttw_multibody" and out["parameters"]["steer_damping_Nms_per_rad"] == pytest.approx(
        best.values["steer_damping_Nms_per_rad"])
    assert "model" not in rival.to_dict()


def test_the_control_does_not_move():
    """The control's truth is the equivalent model itself: the move is no evidence (its criterion
    rises), and the verdict stays adequate."""
    meta, logs = load_study("control")
    d = diagnose(_equivalent(), logs[2:], effects=[], recalibrate=[], models=["ttw_multibody"])
    assert d.verdict == "adequate", d.explanation
    assert d.candidate("ttw_multibody").delta_bic > 0
