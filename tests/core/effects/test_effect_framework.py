"""The effects registry and the Effect base class (Issue 6 part 2: registry, declared
parameters with units/defaults/bounds, prefixed fittable names, JSON round trip)."""

from __future__ import annotations

import json
import math
import pickle

import pytest

from ttw_core.effects import (EFFECTS, Effect, EffectParameterError, catalogue, effect_from_dict, fit_parameters,
                              fittable_parameters,
                              get_effect, register, with_parameter_values)
from ttw_core.models import build_model
from ttw_core.params.presets import get_preset

REQUIRED = {"frame_torsional_compliance", "frame_lateral_compliance", "steering_coulomb_friction", "rider_lean",
            "tyre_relaxation_lag"}
P29 = get_preset("ttw_ct29").params


def test_registry_holds_the_required_effects_and_more():
    assert REQUIRED <= set(EFFECTS)
    assert {"speed_dependent_steering_damping", "rider_arms", "tyre_carcass_compliance"} <= set(EFFECTS)
    for name, cls in EFFECTS.items():
        assert cls.name == name and get_effect(name) is cls


def test_unknown_effect_name_lists_the_known_ones():
    with pytest.raises(KeyError, match="frame_torsional_compliance"):
        get_effect("frame_twist")


def test_registering_a_name_twice_raises():
    class Clash(Effect):
        name = "rider_lean"
        description = "x"

        def contributions(self):
            return ()

    with pytest.raises(ValueError, match="registered twice"):
        register(Clash)


@pytest.mark.parametrize("name", sorted(EFFECTS))
def test_every_effect_declares_documented_parameters(name):
    cls = EFFECTS[name]
    assert len(cls.description) > 200 and "\n" not in cls.description     # one paragraph
    assert isinstance(cls.linear, bool) and "sharp71_equivalent" in cls.applies_to
    assert cls.parameters
    for p in cls.parameters:
        assert p.unit and p.description and p.lower <= p.upper
        if p.default is not None:
            assert p.check(p.default, p.name) == p.default
    eff = cls()
    assert eff.has_linear_contribution in (True, False)
    assert len(cls.extra_dof_names) == len(cls.extra_dof_units)
    assert len(cls.extra_state_names) == len(cls.extra_state_units)


@pytest.mark.parametrize("name", sorted(EFFECTS))
def test_json_round_trip_and_repr(name):
    eff = EFFECTS[name]()
    data = json.loads(json.dumps(eff.to_dict()))
    assert data["name"] == name and set(data["parameters"]) == {p.name for p in eff.parameters}
    back = effect_from_dict(data)
    assert back == eff and hash(back) == hash(eff)
    assert type(eff).from_dict(data) == eff
    assert pickle.loads(pickle.dumps(eff)) == eff
    assert repr(eff).startswith(type(eff).__name__ + "(")
    z = EFFECTS[name].zero_strength()
    assert effect_from_dict(z.to_dict()) == z


def test_effects_are_frozen_and_with_values_revalidates():
    eff = get_effect("frame_torsional_compliance")()
    with pytest.raises(AttributeError, match="frozen"):
        eff.stiffness_Nm_per_rad = 1.0
    new = eff.with_values(stiffness_Nm_per_rad=1e5)
    assert new.stiffness_Nm_per_rad == 1e5 and eff.stiffness_Nm_per_rad == 1.98e5   # Table 3
    assert new.damping_Nms_per_rad == eff.damping_Nms_per_rad


@pytest.mark.parametrize("bad,match", [
    (float("nan"), "must be finite"), (float("inf"), "must be finite"), (-1.0, "outside its bounds"),
    (0.0, "outside its bounds"), ("stiff", "expected a number"), (True, "expected a number"),
])
def test_bad_values_raise_naming_the_prefixed_parameter(bad, match):
    with pytest.raises(EffectParameterError, match=match) as info:
        get_effect("frame_torsional_compliance")(stiffness_Nm_per_rad=bad)
    assert "frame_torsional_compliance.stiffness_Nm_per_rad" in str(info.value)
    assert isinstance(info.value, ValueError)


def test_unknown_parameter_and_bad_dict_raise():
    with pytest.raises(EffectParameterError, match="unknown parameter.*stiffness"):
        get_effect("frame_torsional_compliance")(stifness_Nm_per_rad=1.0)
    with pytest.raises(EffectParameterError, match="unknown key"):
        effect_from_dict({"name": "rider_lean", "parameters": {}, "extra": 1})
    with pytest.raises(KeyError, match="unknown effect"):
        effect_from_dict({"name": "nope", "parameters": {}})
    with pytest.raises(EffectParameterError, match="rider_lean.mass_kg"):
        effect_from_dict({"name": "rider_lean", "parameters": {"mass_kg": None}})


def test_fit_parameters_are_prefixed_with_bounds_and_units():
    effects = (get_effect("frame_torsional_compliance")(), get_effect("tyre_relaxation_lag")())
    assert fittable_parameters(effects) == (
        "frame_torsional_compliance.stiffness_Nm_per_rad", "frame_torsional_compliance.damping_Nms_per_rad",
        "frame_torsional_compliance.axis_height_m", "tyre_relaxation_lag.front_relaxation_length_m",
        "tyre_relaxation_lag.rear_relaxation_length_m")
    assert effects[0].fittable_parameters() == fittable_parameters(effects)[:3]
    fit = fit_parameters(effects)
    names = [f.name for f in fit]
    assert "frame_torsional_compliance.stiffness_Nm_per_rad" in names
    f = fit[names.index("frame_torsional_compliance.stiffness_Nm_per_rad")]
    assert (f.value, f.default, f.unit, f.lower, f.upper) == (1.98e5, 1.98e5, "N m/rad", 0.0, 1e12)
    assert f.effect_name == "frame_torsional_compliance" and f.parameter_name == "stiffness_Nm_per_rad"
    lag = fit[names.index("tyre_relaxation_lag.front_relaxation_length_m")]
    assert lag.value is None and lag.default is None          # "from the parameter set"
    resolved = fit_parameters(effects, P29)
    assert resolved[names.index("tyre_relaxation_lag.front_relaxation_length_m")].value == 0.0259  # Table 4


def test_with_parameter_values_by_prefixed_name():
    effects = (get_effect("frame_torsional_compliance")(), get_effect("rider_lean")())
    new = with_parameter_values(effects, {"rider_lean.stiffness_Nm_per_rad": 2e4,
                                          "frame_torsional_compliance.axis_height_m": 0.1})
    assert new[1].stiffness_Nm_per_rad == 2e4 and new[0].axis_height_m == 0.1
    with pytest.raises(KeyError, match="not a prefixed parameter"):
        with_parameter_values(effects, {"tyre_relaxation_lag.front_relaxation_length_m": 0.1})
    with pytest.raises(KeyError, match="unknown parameter"):
        with_parameter_values(effects, {"rider_lean.mass": 1.0})
    with pytest.raises(EffectParameterError, match="rider_lean.stiffness_Nm_per_rad"):
        with_parameter_values(effects, {"rider_lean.stiffness_Nm_per_rad": math.nan})


def test_prefix_collision_and_duplicate_effects_raise():
    eff = get_effect("rider_arms")()
    with pytest.raises(ValueError, match="prefix collision"):
        fit_parameters((eff, eff.with_values(stiffness_Nm_per_rad=1.0)))
    with pytest.raises(ValueError, match="unique"):
        build_model("sharp71_equivalent", P29, effects=[eff, eff])


def test_model_rejects_effects_that_do_not_apply_or_conflict():
    whipple = get_preset("meijaard2007_benchmark")
    with pytest.raises(ValueError, match="does not apply to model 'whipple_benchmark'"):
        build_model(whipple.model, whipple.params, effects=[get_effect("rider_lean")()])
    with pytest.raises(ValueError, match="two effects define the tyre relaxation"):
        build_model("sharp71_equivalent", P29, effects=[get_effect("tyre_relaxation_lag")(),
                                                         get_effect("tyre_carcass_compliance")()])
    with pytest.raises(TypeError, match="Effect instances"):
        build_model("sharp71_equivalent", P29, effects=["rider_lean"])


def test_catalogue_is_json_and_says_which_effects_are_nonlinear():
    cat = json.loads(json.dumps(catalogue()))
    by_name = {c["name"]: c for c in cat}
    assert by_name["steering_coulomb_friction"]["linear"] is False
    assert by_name["frame_torsional_compliance"]["linear"] is True
    assert not get_effect("steering_coulomb_friction")().has_linear_contribution
    assert get_effect("steering_coulomb_friction")(equivalent_rate_amplitude_radps=1.0).has_linear_contribution
    assert by_name["frame_torsional_compliance"]["extra_dof_names"] == ["frame_twist"]
    friction = get_effect("steering_coulomb_friction")()
    assert friction.fittable_parameters() == ("steering_coulomb_friction.friction_torque_Nm",
                                              "steering_coulomb_friction.regularisation_rate_radps")
    units = {p["name"]: p["unit"] for p in by_name["frame_lateral_compliance"]["parameters"]}
    assert units == {"stiffness_N_per_m": "N/m", "damping_Ns_per_m": "N s/m"}
