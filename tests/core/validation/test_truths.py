"""The studies' independent truth mechanisms (ttw_core.validation.truths)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ttw_core.models import build_model
from ttw_core.params.presets import get_preset
from ttw_core.validation import studies as S
from ttw_core.validation.truths import AlgebraicSteerFriction, KarnoppSteerFriction


def test_law_sticks_within_the_static_torque_and_slides_with_the_kinetic_one():
    f = KarnoppSteerFriction(kinetic_torque_Nm=1.5, static_torque_Nm=1.9, stick_window_radps=1e-3)
    assert f.torque(0.2, 0.0) == -1.5 and f.torque(-0.2, 5.0) == 1.5          # sliding: opposes the rate
    assert f.torque(5e-4, 1.2) == pytest.approx(1.2)                           # stuck: holds the steering
    assert f.torque(-5e-4, -3.0) == pytest.approx(-1.9)                        # break-away at T_s
    with pytest.raises(ValueError, match="static_torque_Nm"):
        KarnoppSteerFriction(kinetic_torque_Nm=2.0, static_torque_Nm=1.0)
    with pytest.raises(ValueError, match="stick_window_radps"):
        KarnoppSteerFriction(kinetic_torque_Nm=1.0, static_torque_Nm=1.0, stick_window_radps=0.0)


def test_stuck_steering_has_zero_steer_acceleration():
    """Inside the window, with a hand torque the static friction can hold, the wrapped
    right-hand side gives the holding acceleration -delta_dot/stick_time_s (0 at rest)."""
    p = get_preset("ttw_ct29")
    sysn = build_model(p.model, p.params).nonlinear_system(50 / 3.6)
    f = KarnoppSteerFriction(kinetic_torque_Nm=1.5, static_torque_Nm=1.9)
    x = np.zeros(len(sysn.state_names))
    x[sysn.state_names.index("delta")] = 0.002
    i = sysn.state_names.index("delta_dot")
    free = sysn.rhs(0.0, x, np.array([1.0]))[i]          # 1 N m by hand, no friction
    stuck = f.wrap(sysn, lambda t: 1.0)(0.0, x)[i]      # the same hand torque, static friction holds it
    assert abs(free) > 0.5
    assert abs(stuck) < 1e-9 * abs(free)
    x[i] = 1e-3                                          # creeping inside the window: braked to rest
    assert f.wrap(sysn, lambda t: 1.0)(0.0, x)[i] == pytest.approx(-1e-3 / f.stick_time_s, rel=1e-9)
    # a hand torque beyond what friction holds breaks it free
    big = f.wrap(sysn, lambda t: 50.0)(0.0, x)[i]
    assert abs(big) > 1.0


def test_stick_slip_truth_sticks_off_centre():
    """The truth's signature of dry friction: the steering stops dead, off centre, for tenths of a
    second (then the slowly leaning vehicle breaks it loose again), which no viscous decay does."""
    model = S.vehicle_model(S.STUDIES["control"])
    t = np.arange(0, 20001) / 10000.0
    law = KarnoppSteerFriction(kinetic_torque_Nm=1.5, static_torque_Nm=1.9)
    resp = S._truth_response(model, 60 / 3.6, 20.0, 0.05, 0.05, t, law)
    d = resp["steer_angle"]
    held = np.abs(np.diff(d)) < 1e-12                     # steps in which the steering does not move
    runs, run = [], 0
    for h in held:
        run = run + 1 if h else 0
        runs.append(run)
    longest = max(runs) / 10000.0
    assert longest > 0.2, longest
    k = int(np.argmax(runs))
    assert abs(d[k]) > 1e-4                               # held off centre


@pytest.mark.parametrize("name", ["hidden_frame_torsional_compliance", "hidden_rider_lean"])
def test_structural_truths_use_other_values_than_the_candidate_defaults(name):
    from ttw_core.effects import get_effect

    spec = S.STUDIES[name]
    (eff_name, values), = spec.truth_effects
    default = get_effect(eff_name)().values
    geometry = [k for k in values if k not in ("stiffness_Nm_per_rad", "damping_Nms_per_rad")]
    assert geometry and all(not math.isclose(values[k], default[k]) for k in geometry)


def test_algebraic_law_is_another_regularisation_than_the_candidates_tanh():
    from ttw_core.effects import get_effect

    law = AlgebraicSteerFriction(friction_torque_Nm=1.0, width_radps=0.005)
    assert law.torque(0.005) == pytest.approx(-1.0 / math.sqrt(2.0))
    assert law.torque(-1.0) == pytest.approx(1.0, rel=2e-5)
    cand = get_effect("steering_coulomb_friction")(friction_torque_Nm=1.0, regularisation_rate_radps=0.005)
    rates = np.array([0.005, 0.015, 0.05])
    gap = np.abs(cand.torque(rates) - np.array([law.torque(r) for r in rates]))
    assert gap[1] > 0.04 and gap[2] < 0.01                 # same slope at 0 and limit, other shape between
    with pytest.raises(ValueError, match="width_radps"):
        AlgebraicSteerFriction(friction_torque_Nm=1.0, width_radps=0.0)
    spec = S.STUDIES["hidden_steering_coulomb_friction"]
    assert isinstance(spec.truth_mechanism, AlgebraicSteerFriction) and not spec.truth_effects
    assert spec.truth_mechanism.width_radps != cand.parameter("regularisation_rate_radps").default
