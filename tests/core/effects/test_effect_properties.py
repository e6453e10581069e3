"""Property tests (hypothesis, bounded examples): effect order does not matter, a
zero-strength effect changes nothing, eigenvalues come in conjugate pairs, JSON and
prefixed-name round trips."""

from __future__ import annotations

import numpy as np
from hypothesis import assume, given, reject, settings, strategies as st
from numpy.testing import assert_allclose

from ttw_core.effects import EFFECTS, effect_from_dict, fit_parameters, get_effect, with_parameter_values
from ttw_core.models import build_model
from ttw_core.params.presets import get_preset

P29 = get_preset("ttw_ct29").params
P0 = P29.with_overrides(front_relaxation_length_m=0.0, rear_relaxation_length_m=0.0)
NAMES = sorted(EFFECTS)
LAGS = {"tyre_relaxation_lag", "tyre_carcass_compliance"}
SETTINGS = settings(max_examples=20, deadline=None)


@st.composite
def effect(draw, name):
    """An effect with every parameter drawn from a plausible range around its default."""
    cls = get_effect(name)
    values = {}
    for p in cls.parameters:
        if p.default is None:
            if draw(st.booleans()):
                continue                                  # from the parameter set
            ref = {"m": 0.03, "m/N": 2e-6, "N m s/rad": 17.0}.get(p.unit, 1.0)
        else:
            ref = p.default
        if ref == 0.0:
            lo, hi = 0.0, 0.1 * (p.upper if np.isfinite(p.upper) else 1.0)
            hi = min(hi, 1.0)
        else:
            lo, hi = sorted((0.5 * ref, 1.5 * ref))
        lo, hi = max(lo, p.lower), min(hi, p.upper)
        if not p.lower_inclusive and lo <= p.lower:
            lo = p.lower + 1e-9 * max(1.0, abs(hi))
        values[p.name] = draw(st.floats(lo, hi, allow_nan=False, allow_infinity=False))
    return cls(**values)


@st.composite
def effect_sets(draw, min_size=1):
    names = draw(st.lists(st.sampled_from(NAMES), min_size=min_size, max_size=5, unique=True))
    if len(LAGS & set(names)) == 2:                      # the two lag effects exclude each other
        names.remove("tyre_carcass_compliance")
    return [draw(effect(n)) for n in names]


def build(params, effects):
    """build_model, rejecting drawn rider bodies that leave the rear body no realisable inertia
    (with Table 4's Jx read about the ground line the central roll inertia is only 25 kg m^2, so a
    heavy, high upper body cannot be taken out of it; the model says so with a ValueError)."""
    try:
        return build_model("sharp71_equivalent", params, effects=effects)
    except ValueError as exc:
        if "no rigid body has" in str(exc):
            reject()
        raise


def eig(model, v):
    return np.linalg.eigvals(model.state_matrices([v])[0][0])


@SETTINGS
@given(effects=effect_sets(min_size=2), perm=st.randoms(use_true_random=False), v=st.floats(5.0, 40.0))
def test_effect_order_does_not_matter(effects, perm, v):
    shuffled = list(effects)
    perm.shuffle(shuffled)
    a = build(P29, effects)
    b = build(P29, shuffled)
    assume(v > 1.01 * max(a.min_speed_mps(), b.min_speed_mps()))   # the quasi-static lag form's range
    assert a.state_names == b.state_names
    Aa, Ba = a.state_matrices([v])
    Ab, Bb = b.state_matrices([v])
    assert_allclose(Aa, Ab, rtol=1e-12, atol=1e-12 * np.abs(Aa).max())
    assert_allclose(Ba, Bb, rtol=1e-12, atol=1e-15)


@SETTINGS
@given(others=effect_sets(min_size=0), zero=st.sampled_from(NAMES), v=st.floats(5.0, 40.0))
def test_a_zero_strength_effect_changes_nothing(others, zero, v):
    """Adding an effect at zero strength (rigid joint, no friction, no lag) leaves every
    eigenvalue of the model - with whatever other effects - where it was."""
    others = [e for e in others if e.name != zero and not (zero in LAGS and e.name in LAGS)]
    params = P0 if zero in LAGS else P29      # lag effects: zero strength = no relaxation length
    if zero in LAGS:
        others = [e for e in others if e.name not in LAGS]
    base = build(params, others)
    with_zero = build(params, others + [get_effect(zero).zero_strength()])
    # Away from the edge of the quasi-static lag form's range, where its mass matrix turns singular and the roots
    # ill-conditioned: over 80 random sets the largest relative move was 6.4e-6 at 1.011 times the edge speed,
    # 1.9e-6 at 1.02, 3.8e-7 at 1.1 and 1.5e-7 at 1.2 (measured 2026-12-25; a default run failed at the edge).
    assume(v > 1.2 * max(base.min_speed_mps(), with_zero.min_speed_mps()))
    lb, lz = eig(base, v), eig(with_zero, v)
    scale = max(np.abs(lb).max(), 1.0)
    err = max(np.min(np.abs(lz - x)) for x in lb) / scale
    # a rigid joint of 1e12 N m/rad (1e13 N/m) puts the compliance mode near 2e5 rad/s; the other
    # roots move by ~1e-7 of the largest (measured up to 1.3e-7 with a random set of other effects)
    assert err < 5e-7
    if not get_effect(zero).extra_dof_names:
        assert with_zero.state_names == base.state_names


@SETTINGS
@given(effects=effect_sets(min_size=1), v=st.floats(5.0, 40.0))
def test_eigenvalues_come_in_conjugate_pairs(effects, v):
    model = build(P29, effects)
    assume(v > 1.01 * model.min_speed_mps())
    lam = eig(model, v)
    assert np.all(np.isfinite(lam))
    a = np.sort_complex(lam)
    b = np.sort_complex(lam.conj())
    assert_allclose(a, b, rtol=0, atol=1e-9 * max(1.0, np.abs(lam).max()))


@SETTINGS
@given(effects=effect_sets(min_size=1))
def test_json_and_prefixed_name_round_trips(effects):
    assert [effect_from_dict(e.to_dict()) for e in effects] == effects
    fit = fit_parameters(effects, P29)
    values = {f.name: f.value for f in fit}
    assert all(v is not None for v in values.values())        # every fittable value resolves
    rebuilt = with_parameter_values([e.resolved(P29) for e in effects],
                                    {k: v for k, v in values.items() if v is not None})
    assert rebuilt == tuple(e.resolved(P29) for e in effects)
    a = build(P29, effects).state_matrices([18.0])[0]
    b = build_model("sharp71_equivalent", P29, effects=list(rebuilt)).state_matrices([18.0])[0]
    assert_allclose(a, b, rtol=1e-12, atol=1e-9)
