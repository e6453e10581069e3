"""The TTW parameter sets (Amati 2011 Tables 1, 3, 4) reject impossible values naming the field."""

from __future__ import annotations

import math

import pytest
from pydantic import ValidationError

from ttw_core.params.presets import PRESETS, get_preset
from ttw_core.params.ttw import EquivalentMotorcycleParameters as P


def test_presets_reproduce_table_4():
    p = get_preset("ttw_ct29").params
    # Table 4: m = 301 kg, m1 = 48.5 kg, Jx = 128.984, Jz = 104.86, Jxz = -19.62 kg m^2, eta = 0.1442 rad,
    # e1 = 0.0287 m (from 29 mm ground trail), sigma = 0.0259 m, Fz1/Fz2 = 1744.2/1210.2 N
    assert (p.total_mass_kg, p.front_mass_kg, p.Jx_kgm2, p.Jz_kgm2, p.Jxz_kgm2) == (301.0, 48.5, 128.984, 104.86, -19.62)
    assert p.caster_angle_rad == 0.1442 and p.e1_m == pytest.approx(0.0287, abs=5e-5)
    assert (p.Fz1_N, p.Fz2_N) == (1744.2, 1210.2)
    assert [PRESETS[f"ttw_ct{c}"].params.castor_trail_m for c in (15, 29, 46)] == [0.015, 0.029, 0.046]
    assert p.chassis.torsional_stiffness_Nm_per_rad == 1.98e5          # Table 3
    assert p.vehicle.wheelbase_m == 1.74                              # Table 1


@pytest.mark.parametrize("field,value", [
    ("total_mass_kg", 0.0), ("total_mass_kg", -301.0), ("front_mass_kg", 0.0), ("Jz_kgm2", -1.0),
    ("front_Jz_kgm2", 0.0), ("h_m", 0.0), ("R01_m", -0.3), ("steer_damping_Nms_per_rad", -1.0),
    ("Jx_kgm2", math.nan), ("Fz1_N", math.inf), ("caster_angle_rad", 2.0), ("caster_angle_rad", -0.1),
    ("e_m", 1e300),
])
def test_impossible_values_are_rejected_naming_the_field(field, value):
    with pytest.raises(ValidationError, match=field):
        P(**{field: value})


def test_inertia_tensor_violating_the_triangle_inequality():
    with pytest.raises(ValidationError, match="triangle inequality"):
        P(Jy_kgm2=400.0)           # Jy > Jx + Jz for the principal moments
    with pytest.raises(ValidationError, match="positive definite"):
        P(Jxz_kgm2=200.0)          # |Jxz| > sqrt(Jx Jz)


def test_loads_that_do_not_match_the_masses():
    with pytest.raises(ValidationError, match="Fz1_N"):
        P(Fz1_N=2000.0)            # Fz1 + Fz2 != m g
    with pytest.raises(ValidationError, match="Fz1_N"):
        P(Fz1_N=1500.0, Fz2_N=1454.4)   # total right, but not where G is (m g b/(a+b) = 1745 N)


def test_body_masses_must_balance_about_g_and_front_mass_below_total():
    with pytest.raises(ValidationError, match="c1_m/c2_m"):
        P(c2_m=0.5)
    with pytest.raises(ValidationError, match="front_mass_kg"):
        P(front_mass_kg=400.0)


def test_unknown_keys_are_rejected_and_nested_overrides_merge():
    with pytest.raises(ValidationError, match="no_such_field"):
        P(no_such_field=1.0)
    p = get_preset("ttw_ct29").params.with_overrides({"tyre_shape": {"side_force_shape": 1.5}})
    assert p.tyre_shape.side_force_shape == 1.5 and p.tyre_shape.aligning_shape == 2.2
    with pytest.raises(ValidationError, match="side_force_shape"):
        get_preset("ttw_ct29").params.with_overrides({"tyre_shape": {"side_force_shape": 5.0}})
