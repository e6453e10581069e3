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
    assert p.castor_angle_rad == 0.1442 and p.e1_m == pytest.approx(0.0287, abs=5e-5)
    assert (p.Fz1_N, p.Fz2_N) == (1744.2, 1210.2)
    assert [PRESETS[f"ttw_ct{c}"].params.castor_trail_m for c in (15, 29, 46)] == [0.015, 0.029, 0.046]
    assert p.chassis.torsional_stiffness_Nm_per_rad == 1.98e5          # Table 3
    assert p.vehicle.wheelbase_m == 1.74                              # Table 1


@pytest.mark.parametrize("field,value", [
    ("total_mass_kg", 0.0), ("total_mass_kg", -301.0), ("front_mass_kg", 0.0), ("Jz_kgm2", -1.0),
    ("front_Jz_kgm2", 0.0), ("h_m", 0.0), ("R01_m", -0.3), ("steer_damping_Nms_per_rad", -1.0),
    ("Jx_kgm2", math.nan), ("Fz1_N", math.inf), ("castor_angle_rad", 2.0), ("castor_angle_rad", -0.1),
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


# -- reference points of the inertias and physical plausibility --------------------------

def test_inertias_are_realisable_with_every_moment_about_g():
    """Table 4's Jx, Jy about the ground below G; central set (25.3, 118.9, 104.86), Ixz +19.62.

    The old validator took Jy as central and Jx not; read both about the same ground axes,
    the central values pass the triangle inequality: 25.27 + 104.86 >= 118.93.
    """
    p = get_preset("ttw_ct29").params
    Ic = p.central_inertia_kgm2
    mh2 = 301.0 * 0.587 ** 2
    assert Ic[0, 0] == pytest.approx(128.984 - mh2) and Ic[0, 0] == pytest.approx(25.27, abs=0.01)
    assert Ic[1, 1] == pytest.approx(222.65 - mh2) and Ic[2, 2] == 104.86
    assert Ic[0, 2] == pytest.approx(19.62)               # z-up tensor entry = -product
    # roll radius of gyration about G: 0.29 m (a motorcycle with rider), not 0.655 m
    assert math.sqrt(Ic[0, 0] / 301.0) == pytest.approx(0.290, abs=0.001)
    # A Jx smaller than m h^2 leaves a negative central roll inertia: impossible, named.
    with pytest.raises(ValidationError, match="Jx_kgm2"):
        P(Jx_kgm2=90.0)


def test_table_4_is_plausible_and_the_other_readings_are_flagged():
    p = get_preset("ttw_ct29").params
    assert p.plausibility() == ()
    mh2 = p.total_mass_kg * p.h_m ** 2
    # Entering a central Jx where this model reads it about the ground (the old reading in reverse):
    # k_x = 0.655 m > h = 0.587 m, and the roll inertia exceeds the yaw inertia.
    as_central = p.with_overrides(Jx_kgm2=p.Jx_kgm2 + mh2)
    fields = {f for w in as_central.plausibility() for f in w.fields}
    assert {"Jx_kgm2", "h_m", "Jz_kgm2"} <= fields
    assert any("0.655" in w.message for w in as_central.plausibility())
    # Jxz entered as the z-up tensor entry (+19.62): opposite sign to the two-body layout (-8.4).
    flipped = p.with_overrides(Jxz_kgm2=19.62)
    (w,) = flipped.plausibility()
    assert w.fields == ("Jxz_kgm2",) and "-8.37" in w.message
    for name in ("ttw_ct15", "ttw_ct46"):
        assert PRESETS[name].params.plausibility() == ()


def test_layout_product_of_inertia_has_the_sign_of_table_4():
    from ttw_core.params.ttw import layout_product_of_inertia_kgm2
    p = get_preset("ttw_ct29").params
    # G1 0.693 m ahead of G and 0.209 m below it; G2 0.133 m behind and 0.038 m above.
    assert layout_product_of_inertia_kgm2(p) == pytest.approx(-8.37, abs=0.01)
    assert layout_product_of_inertia_kgm2(p) * p.Jxz_kgm2 > 0


def test_uncertainty_declarations_are_checked_by_name():
    p = get_preset("ttw_ct29").params
    q = p.with_overrides(uncertainty={"Jx_kgm2": 10.0, "tyre_shape.side_force_shape": 0.1})
    assert q.uncertainty["Jx_kgm2"] == 10.0
    for bad, word in (({"no_such": 1.0}, "no_such"), ({"Jx_kgm2": -1.0}, "Jx_kgm2"),
                      ({"Jx_kgm2": math.nan}, "uncertainty"), ({"tyre_shape": 1.0}, "tyre_shape"),
                      ({"vehicle.nope": 1.0}, "vehicle.nope")):
        with pytest.raises(ValidationError, match=word):
            p.with_overrides(uncertainty=bad)


@pytest.mark.parametrize("build", [
    lambda: P(caster_angle_rad=0.15),
    lambda: get_preset("ttw_ct29").params.with_overrides({"caster_angle_rad": 0.15}),
    lambda: get_preset("ttw16_ct29").params.with_overrides({"caster_angle_rad": 0.15}),
])
def test_the_old_spelling_caster_is_refused_with_the_new_name(build):
    """``caster_angle_rad`` became ``castor_angle_rad``: refused at the old name, saying the new one
    (not "extra inputs are not permitted" there plus "field required" at the new name)."""
    with pytest.raises(ValidationError) as info:
        build()
    errors = info.value.errors()
    assert [(e["loc"], e["type"], e["msg"]) for e in errors] == [
        (("caster_angle_rad",), "renamed", "renamed to castor_angle_rad")]


def test_an_uncertainty_under_the_old_name_says_the_new_one():
    with pytest.raises(ValidationError, match=r"uncertainty\['caster_angle_rad'\].*renamed to castor_angle_rad"):
        get_preset("ttw_ct29").params.with_overrides({"uncertainty": {"caster_angle_rad": 0.01}})
