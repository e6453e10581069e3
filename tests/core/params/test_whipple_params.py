"""Meijaard2007Parameters: documented fields, Table 1 defaults, impossible sets rejected by name."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from ttw_core.params.whipple import Meijaard2007Parameters

#: Meijaard 2007 Table 1 symbols (the 25 design parameters plus g; v is the model's argument).
SYMBOLS = {"w", "c", "lambda", "g", "rR", "mR", "IRxx", "IRyy", "xB", "zB", "mB", "IBxx", "IByy", "IBzz", "IBxz",
           "xH", "zH", "mH", "IHxx", "IHyy", "IHzz", "IHxz", "rF", "mF", "IFxx", "IFyy"}

POSITIVE_FIELDS = [n for n, f in Meijaard2007Parameters.model_fields.items()
                   if any(getattr(m, "gt", None) == 0 for m in f.metadata)]


def test_every_field_is_documented():
    fields = Meijaard2007Parameters.physical_fields()
    assert len(fields) == 26
    symbols = set()
    for name, info in fields.items():
        extra = info.json_schema_extra
        assert isinstance(extra, dict), name
        assert extra["unit"] in {"m", "rad", "kg", "kg m^2", "m/s^2"}, name
        assert extra["source"].startswith("Meijaard 2007 Table 1"), name
        assert info.description and "[" in info.description, name
        symbols.add(extra["symbol"])
        # names carry their unit
        suffix = {"m": "_m", "rad": "_rad", "kg": "_kg", "kg m^2": "_kgm2", "m/s^2": "_mps2"}[extra["unit"]]
        assert name.endswith(suffix), name
    assert symbols == SYMBOLS
    schema = Meijaard2007Parameters.model_json_schema()
    assert schema["properties"]["steer_axis_tilt_rad"]["symbol"] == "lambda"


def test_defaults_are_valid_and_frozen():
    p = Meijaard2007Parameters()
    assert p.steer_axis_tilt_rad == math.pi / 10
    assert p.rear_body_cm_z_m == -0.9 and p.front_frame_Ixz_kgm2 == -0.00756
    with pytest.raises(ValidationError):
        p.trail_m = 0.1  # type: ignore[misc]


def test_meijaard_symbol_round_trip():
    p = Meijaard2007Parameters()
    d = p.to_meijaard()
    assert set(d) == SYMBOLS
    assert Meijaard2007Parameters.from_meijaard(d) == p
    d2 = dict(d)
    d2["lam"] = d2.pop("lambda")              # BicycleParameters spelling
    d2["IRzz"], d2["IFzz"] = d2["IRxx"], d2["IFxx"]  # axisymmetric wheels: accepted when equal
    assert Meijaard2007Parameters.from_meijaard(d2) == p
    assert Meijaard2007Parameters.from_meijaard({"c": 0.1}).trail_m == 0.1


def test_from_meijaard_rejects_unknown_symbols_and_asymmetric_wheels():
    with pytest.raises(ValueError, match="'v'"):
        Meijaard2007Parameters.from_meijaard({"v": 4.6})
    with pytest.raises(ValueError, match="IRzz"):
        Meijaard2007Parameters.from_meijaard({"IRxx": 0.0603, "IRzz": 0.07})


@pytest.mark.parametrize("overrides, expected", [
    # zero / negative masses
    ({"rear_wheel_mass_kg": 0.0}, ["rear_wheel_mass_kg", "greater than 0"]),
    ({"rear_body_mass_kg": -85.0}, ["rear_body_mass_kg"]),
    ({"front_frame_mass_kg": 0.0}, ["front_frame_mass_kg"]),
    ({"front_wheel_mass_kg": -1.0}, ["front_wheel_mass_kg"]),
    # radii, wheelbase, gravity
    ({"rear_wheel_radius_m": 0.0}, ["rear_wheel_radius_m"]),
    ({"front_wheel_radius_m": -0.35}, ["front_wheel_radius_m"]),
    ({"wheelbase_m": 0.0}, ["wheelbase_m"]),
    ({"gravity_mps2": -9.81}, ["gravity_mps2"]),
    # non-positive inertias
    ({"rear_wheel_Ixx_kgm2": 0.0}, ["rear_wheel_Ixx_kgm2"]),
    ({"front_wheel_Iyy_kgm2": -0.28}, ["front_wheel_Iyy_kgm2"]),
    ({"rear_body_Iyy_kgm2": 0.0}, ["rear_body_Iyy_kgm2"]),
    ({"front_frame_Izz_kgm2": -0.00708}, ["front_frame_Izz_kgm2"]),
    # wheels: triangle inequality with Izz = Ixx, and mass inside the radius
    ({"rear_wheel_Iyy_kgm2": 0.13}, ["rear_wheel_Iyy_kgm2", "rear_wheel_Ixx_kgm2", "triangle"]),
    ({"front_wheel_Ixx_kgm2": 0.1}, ["front_wheel_Iyy_kgm2", "front_wheel_Ixx_kgm2", "triangle"]),
    ({"rear_wheel_mass_kg": 1.0}, ["rear_wheel_Iyy_kgm2", "rear_wheel_mass_kg", "rear_wheel_radius_m"]),
    ({"front_wheel_radius_m": 0.25}, ["front_wheel_Iyy_kgm2", "front_wheel_radius_m"]),
    # body tensors: not positive definite, triangle inequality
    ({"rear_body_Ixz_kgm2": 6.0}, ["rear_body_Ixz_kgm2", "positive definite"]),
    ({"rear_body_Iyy_kgm2": 13.0}, ["rear_body_Iyy_kgm2", "triangle"]),
    ({"front_frame_Ixz_kgm2": -0.03}, ["front_frame_Ixz_kgm2", "positive definite"]),
    ({"front_frame_Iyy_kgm2": 0.07}, ["front_frame_Iyy_kgm2", "triangle"]),
    # NaN and inf
    ({"trail_m": float("nan")}, ["trail_m", "finite"]),
    ({"rear_body_cm_x_m": float("inf")}, ["rear_body_cm_x_m", "finite"]),
    ({"front_frame_Ixz_kgm2": float("-inf")}, ["front_frame_Ixz_kgm2", "finite"]),
    ({"rear_wheel_mass_kg": float("nan")}, ["rear_wheel_mass_kg"]),
    # steer axis tilt outside [0, pi/2)
    ({"steer_axis_tilt_rad": -0.01}, ["steer_axis_tilt_rad"]),
    ({"steer_axis_tilt_rad": math.pi / 2}, ["steer_axis_tilt_rad"]),
    ({"steer_axis_tilt_rad": 3.0}, ["steer_axis_tilt_rad"]),
    # mass centres on or below the ground (z down: must be < 0)
    ({"rear_body_cm_z_m": 0.0}, ["rear_body_cm_z_m"]),
    ({"front_frame_cm_z_m": 0.2}, ["front_frame_cm_z_m"]),
    # unknown key, wrong type
    ({"wheel_base_m": 1.0}, ["wheel_base_m", "Extra inputs are not permitted"]),
    ({"rear_body_mass_kg": "heavy"}, ["rear_body_mass_kg"]),
])
def test_impossible_parameter_sets_are_rejected_naming_the_field(overrides, expected):
    for build in (lambda: Meijaard2007Parameters(**overrides),
                  lambda: Meijaard2007Parameters.model_validate(overrides),
                  lambda: Meijaard2007Parameters().with_overrides(overrides)):
        with pytest.raises(ValueError) as info:
            build()
        for text in expected:
            assert text in str(info.value), (overrides, str(info.value))


@pytest.mark.parametrize("overrides", [
    {"rear_wheel_Iyy_kgm2": 2 * 0.0603},                   # thin disc: Iyy = 2 Ixx exactly
    {"rear_wheel_Ixx_kgm2": 0.09, "rear_wheel_Iyy_kgm2": 0.18},  # thin ring: Iyy = 2 Ixx = mR rR^2 (both limits)
    {"steer_axis_tilt_rad": 0.0},
    {"trail_m": -0.05},                                    # negative trail is a valid (if odd) design
    {"rear_body_cm_x_m": -0.2},                            # mass centre behind the rear contact
    {"rear_body_Ixz_kgm2": -2.4},                          # the sign of a product of inertia is free
    {"gravity_mps2": 1.62},
])
def test_unusual_but_possible_sets_are_accepted(overrides):
    p = Meijaard2007Parameters(**overrides)
    for key, value in overrides.items():
        assert getattr(p, key) == value


@settings(max_examples=40, deadline=None)
@given(field=st.sampled_from(POSITIVE_FIELDS), value=st.floats(max_value=0.0, allow_nan=False))
def test_any_non_positive_value_of_a_positive_field_names_it(field, value):
    with pytest.raises(ValidationError) as info:
        Meijaard2007Parameters(**{field: value})
    assert field in str(info.value)


@settings(max_examples=40, deadline=None)
@given(k=st.floats(0.01, 100.0))
def test_scaled_benchmark_stays_valid(k):
    # Scaling every mass and inertia by the same factor keeps a possible body possible.
    p = Meijaard2007Parameters()
    names = [n for n in Meijaard2007Parameters.model_fields if n.endswith(("_kg", "_kgm2"))]
    q = p.with_overrides({n: getattr(p, n) * k for n in names})
    assert q.rear_body_mass_kg == pytest.approx(85.0 * k)
