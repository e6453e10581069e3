"""Effects on the steering axis: speed_dependent_steering_damping, rider_arms,
steering_coulomb_friction (nonlinear)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate
from numpy.testing import assert_allclose

from ttw_core.effects import get_effect
from ttw_core.models import build_model
from ttw_core.models.sharp71 import build_parts
from ttw_core.params.presets import get_preset

P29 = get_preset("ttw_ct29").params
V65 = 65 / 3.6


def model(*effects, params=P29):
    return build_model("sharp71_equivalent", params, effects=list(effects))


def test_speed_dependent_damping_is_c0_plus_c1_v_on_the_steer_coordinate():
    eff = get_effect("speed_dependent_steering_damping")(slope_Nms_per_rad_per_mps=0.5)
    base, m = model(), model(eff)
    for v in (5.0, 20.0, 35.0):
        Cb, C = base.linearize(v).C, m.linearize(v).C
        expect = Cb.copy(); expect[3, 3] += 0.5 * v
        assert_allclose(C, expect, rtol=1e-14, atol=1e-12)
    m2 = model(eff.with_values(constant_Nms_per_rad=5.0))
    assert m2.linearize(10.0).C[3, 3] - base.linearize(10.0).C[3, 3] == pytest.approx(5.0 - 17.0 + 5.0)
    # the Whipple benchmark has a steer coordinate too
    w = get_preset("meijaard2007_benchmark")
    wm = build_model(w.model, w.params, effects=[eff])
    assert wm.linearize(4.0).C[1, 1] - build_model(w.model, w.params).linearize(4.0).C[1, 1] == pytest.approx(2.0)


def test_rider_arms_inertia_is_moved_from_the_rear_body_to_the_steered_body():
    eff = get_effect("rider_arms")()
    sys = model(eff).linearize(V65)
    ref = build_parts(P29.model_copy(update={"front_Jz_kgm2": P29.front_Jz_kgm2 + eff.inertia_kgm2}))
    base = model().linearize(V65)
    eta = P29.castor_angle_rad
    dM = sys.M - base.M
    expect = np.zeros((4, 4))
    expect[3, 3] = eff.inertia_kgm2
    expect[1, 3] = expect[3, 1] = eff.inertia_kgm2 * math.cos(eta)
    expect[2, 3] = expect[3, 2] = -eff.inertia_kgm2 * math.sin(eta)
    assert_allclose(dM, expect, atol=1e-12)                       # coupled form, totals unchanged
    assert_allclose(sys.M - base.M, ref.M_mech - build_parts(P29).M_mech, atol=1e-12)
    assert sys.K[3, 3] - base.K[3, 3] == pytest.approx(eff.stiffness_Nm_per_rad)
    assert sys.C[3, 3] - base.C[3, 3] == pytest.approx(eff.damping_Nms_per_rad)
    # with a structural dof the same inertia goes through the generated model
    tw = get_effect("frame_torsional_compliance")()
    Mt = model(eff, tw).linearize(V65).M
    assert_allclose(Mt[:4, :4], sys.M, atol=1e-12)
    assert_allclose(Mt[4, 3], model(tw).linearize(V65).M[4, 3], atol=1e-12)   # s . x1 = 0: no twist coupling


def test_coulomb_friction_has_no_linear_contribution_unless_asked():
    eff = get_effect("steering_coulomb_friction")()
    assert get_effect("steering_coulomb_friction").linear is False and not eff.has_linear_contribution
    assert_allclose(model(eff).state_matrices([V65])[0], model().state_matrices([V65])[0], rtol=0, atol=0)
    df = eff.with_values(equivalent_rate_amplitude_radps=2.0)
    c_eq = 4 * eff.friction_torque_Nm / (math.pi * 2.0)            # describing function of sign()
    assert df.equivalent_damping_Nms_per_rad == pytest.approx(c_eq)
    assert model(df).linearize(V65).C[3, 3] - model().linearize(V65).C[3, 3] == pytest.approx(c_eq)


def test_coulomb_friction_enters_the_nonlinear_rhs_as_a_tanh_torque():
    lag = get_effect("tyre_relaxation_lag")()
    eff = get_effect("steering_coulomb_friction")(friction_torque_Nm=2.0, regularisation_rate_radps=0.05,
                                                  equivalent_rate_amplitude_radps=1.0)
    with_f, without = model(lag, eff).nonlinear_system(V65), model(lag).nonlinear_system(V65)
    x = np.zeros(len(with_f.state_names)); x[7] = 0.03                  # delta_dot
    d = with_f.rhs(0, x, np.zeros(1)) - without.rhs(0, x, np.zeros(1))
    torque = -2.0 * math.tanh(0.03 / 0.05)
    qdd = np.linalg.solve(model().parts.M_mech, np.array([0, 0, 0, torque]))
    assert_allclose(d[4:8], qdd, rtol=1e-10)
    assert eff.torque(0.03) == pytest.approx(torque)
    zero = get_effect("steering_coulomb_friction").zero_strength()
    assert_allclose(model(lag, zero).nonlinear_system(V65).rhs(0, x, np.zeros(1)), without.rhs(0, x, np.zeros(1)))


def test_coulomb_friction_decay_depends_on_amplitude():
    """Viscous damping decays every amplitude by the same ratio; dry friction removes a
    fixed amount per cycle, so small oscillations die relatively faster (the paper's
    remark on Fig. 15 about viscous damping)."""
    lag = get_effect("tyre_relaxation_lag")()
    fric = get_effect("steering_coulomb_friction")(friction_torque_Nm=1.0, regularisation_rate_radps=0.02)

    def ratio(m, amp):
        sys = m.nonlinear_system(V65)
        x0 = np.zeros(len(sys.state_names)); x0[sys.state_names.index("delta_dot")] = amp
        sol = scipy.integrate.solve_ivp(lambda t, x: sys.rhs(t, x, np.zeros(1)), (0, 0.12), x0, method="LSODA",
                                        rtol=1e-8, atol=1e-12, max_step=1e-3, dense_output=True)
        t = np.linspace(0.06, 0.12, 300)
        return np.abs(sol.sol(t)[sys.state_names.index("delta")]).max() / amp

    small, large = 0.05, 0.5
    viscous = model(lag)
    assert ratio(viscous, small) == pytest.approx(ratio(viscous, large), rel=2e-3)   # nearly linear tyres
    dry = model(lag, fric)
    # measured 0.74 with Table 4's Jx about the ground line (0.6 with the old central reading);
    # viscous damping gives 1.000 +- 0.002
    assert ratio(dry, small) < 0.8 * ratio(dry, large)
