"""Study parameter names and ranges are checked against the parameter class, naming the field."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ttw_core.params.presets import get_preset
from ttw_core.params.ttw import EquivalentMotorcycleParameters
from ttw_core.studies.parameters import (Distribution, GridAxis, apply_values, declared_distributions,
                                         resolve_field)

P = EquivalentMotorcycleParameters


def test_resolve_field_reads_the_declared_bounds():
    b = resolve_field(P, "steer_damping_Nms_per_rad")        # ge=0, le=1e5
    assert (b.unit, b.lower, b.lower_inclusive, b.upper, b.upper_inclusive) == ("N m s/rad", 0.0, True, 1e5, True)
    nested = resolve_field(P, "tyre_shape.side_force_shape")  # gt=0, lt=2
    assert (nested.lower, nested.lower_inclusive, nested.upper, nested.upper_inclusive) == (0.0, False, 2.0, False)


@pytest.mark.parametrize("name, fragment", [
    ("castor_trail_mm", "no parameter 'castor_trail_mm'"),
    ("uncertainty", "no parameter 'uncertainty'"),
    ("tyre_shape", "not a numeric parameter"),
    ("castor_trail_m.x", "not a nested parameter set"),
    ("tyre_shape.peak", "no parameter 'peak' in tyre_shape"),
])
def test_unknown_or_non_numeric_names_are_refused_by_name(name, fragment):
    with pytest.raises(ValueError, match=fragment):
        resolve_field(P, name)


def test_grid_axis_values_outside_the_field_bounds_are_refused():
    with pytest.raises(ValueError, match=r"castor_trail_m: values\[1\] = 0.6 is outside"):
        GridAxis("castor_trail_m", (0.01, 0.6)).check(P)
    with pytest.raises(ValueError, match="steer_damping_Nms_per_rad: values\\[0\\] = -1.0"):
        GridAxis.linspace("steer_damping_Nms_per_rad", -1.0, 40.0, 3).check(P)
    GridAxis.linspace("steer_damping_Nms_per_rad", 0.0, 40.0, 3).check(P)   # ge=0 includes 0


def test_distribution_checks():
    with pytest.raises(ValueError, match="h_m: mean \\+ 6 sd|h_m: mean - 6 sd"):
        Distribution("h_m", "normal", mean=0.05, sd=0.01).check(P)          # gt=0: 0.05 - 0.06 < 0
    with pytest.raises(ValueError, match="needs a finite sd"):
        Distribution("h_m", "truncated_normal", mean=0.5, low=0.4, high=0.6).check(P)
    with pytest.raises(ValueError, match="high .* must be greater than low"):
        Distribution("h_m", "uniform", low=0.6, high=0.5).check(P)
    with pytest.raises(ValueError, match="unknown distribution"):
        Distribution("h_m", "lognormal", mean=0.5, sd=0.1).check(P)        # type: ignore[arg-type]
    d = Distribution("h_m", "truncated_normal", mean=0.587, sd=0.02, low=0.55, high=0.60)
    d.check(P)
    x = d.frozen().ppf(np.linspace(0.001, 0.999, 50))
    assert x.min() >= 0.55 and x.max() <= 0.60


def test_declared_distributions_follow_the_preset_and_the_field_bounds():
    params = get_preset("ttw_ct29").params
    ds = {d.name: d for d in declared_distributions(params)}
    assert set(ds) == set(params.uncertainty)
    steer = ds["steer_damping_Nms_per_rad"]                               # 17 +- 3 x 5
    assert (steer.mean, steer.low, steer.high) == (17.0, 2.0, 32.0)
    relax = ds["front_relaxation_length_m"]                               # 0.0259 - 0.03 < 0: cut at ge=0
    assert relax.low == 0.0 and math.isclose(relax.high, 0.0259 + 0.03)
    with pytest.raises(ValueError, match="total_mass_kg: no declared uncertainty"):
        declared_distributions(params, ["total_mass_kg"])


def test_apply_values_revalidates_cross_field_rules():
    params = get_preset("ttw_ct29").params
    q = apply_values(params, ["castor_trail_m", "tyre_shape.side_force_shape"], [0.04, 1.5])
    assert q.castor_trail_m == 0.04 and q.tyre_shape.side_force_shape == 1.5 and q.h_m == params.h_m
    with pytest.raises(ValueError, match="Fz1_N"):
        apply_values(params, ["Fz1_N"], [1900.0])                         # the loads no longer carry the weight
