"""Nonlinear path (solve_ivp on a model's NonlinearSystem) against the linear path.

Small inputs: the nonlinear path must agree with the linear path of the *same*
model, i.e. its exact linearisation (relative difference < 1e-3). For sharp71
that is the lag-state model (``tyre_relaxation_lag`` effect, or the model's own
``lag_state_descriptor``); the quasi-static sigma/V model of Appendix 2 differs
from it at O((|lambda| sigma / V)^2), documented below. Large inputs: the
saturating tyres of Fig. 7 show.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose

from ttw_core.effects import get_effect
from ttw_core.models import MODELS, build_model
from ttw_core.models.base import Model, NonlinearSystem
from ttw_core.params.base import ParameterSet, param
from ttw_core.params.presets import get_preset
from ttw_core.simulation import HalfSinePulse, RectangularPulse, SampledTorque, simulate
from ttw_core.simulation.inputs import time_grid
from ttw_core.simulation.linear import simulate_linear

V65 = 65 / 3.6
PULSE = HalfSinePulse(20.0, 0.05)   # the track test's hit (Sect. 4), 20 N m for 50 ms


def rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| / max |b|."""
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / np.abs(b).max())


# -- test model: two dof with a saturating steer spring -------------------------------------

class SatParams(ParameterSet):
    J_phi_kgm2: float = param(10.0, unit="kg m^2", description="roll inertia", gt=0)
    J_delta_kgm2: float = param(0.5, unit="kg m^2", description="steer inertia", gt=0)
    k_phi_Nm_per_rad: float = param(400.0, unit="N m/rad", description="roll stiffness (negative: capsize)")
    k_delta_Nm_per_rad: float = param(80.0, unit="N m/rad", description="steer stiffness at zero", gt=0)
    k_coupling_Nm_per_rad: float = param(20.0, unit="N m/rad", description="roll-steer stiffness")
    c_phi_Nms_per_rad: float = param(2.0, unit="N m s/rad", description="roll damping")
    c_delta_Nms_per_rad: float = param(1.5, unit="N m s/rad", description="steer damping")
    delta_sat_rad: float = param(0.05, unit="rad", description="steer spring saturation angle", gt=0)


class SaturatingTwoDof(Model):
    """``M q'' + C q' + K(q) q = [0, 1] T``, steer spring ``k dsat tanh(delta / dsat)``.

    Its linearisation at rest is exactly the linear model, so small inputs must agree.
    Provides an analytic Jacobian (exercises that path of the integrator).
    """

    name = "test_saturating_two_dof"
    description = "test model"
    parameter_class = SatParams
    dof_names = ("phi", "delta")
    dof_units = ("rad", "rad")

    def _mck(self):
        p = self.params
        M = np.diag([p.J_phi_kgm2, p.J_delta_kgm2])
        C = np.diag([p.c_phi_Nms_per_rad, p.c_delta_Nms_per_rad])
        K = np.array([[p.k_phi_Nm_per_rad, p.k_coupling_Nm_per_rad], [p.k_coupling_Nm_per_rad, p.k_delta_Nm_per_rad]])
        return M, C, K

    def second_order(self, speeds_mps):
        s = np.asarray(speeds_mps).size
        M, C, K = self._mck()
        tile = lambda a: np.broadcast_to(a, (s, *a.shape)).copy()
        return tile(M), tile(C), tile(K), tile(np.array([[0.0], [1.0]]))

    def nonlinear_system(self, speed_mps):
        M, C, K = self._mck()
        Minv = np.linalg.inv(M)
        kd, ds = self.params.k_delta_Nm_per_rad, self.params.delta_sat_rad
        Klin = K.copy(); Klin[1, 1] = 0.0

        def rhs(t, x, u):
            q, qd = x[:2], x[2:]
            spring = Klin @ q + np.array([0.0, kd * ds * np.tanh(q[1] / ds)])
            return np.concatenate([qd, Minv @ (np.array([0.0, u[0]]) - C @ qd - spring)])

        def jacobian(t, x, u):
            Kx = K.copy(); Kx[1, 1] = kd / np.cosh(x[1] / ds) ** 2
            J = np.zeros((4, 4)); J[:2, 2:] = np.eye(2); J[2:, :2] = -Minv @ Kx; J[2:, 2:] = -Minv @ C
            return J

        def outputs(xs):
            return {"steer_angle": xs[1], "roll_angle": xs[0]}

        return NonlinearSystem(float(speed_mps), self.state_names, self.state_units, self.input_names,
                               rhs, outputs, jacobian=jacobian)


def test_two_dof_small_input_agrees_with_linear():
    model = SaturatingTwoDof()
    for hold in ("foh", "zoh"):
        kw = dict(duration_s=3.0, pre_trigger_s=0.05, hold=hold)
        lin = simulate(model, 5.0, HalfSinePulse(0.01, 0.05), **kw)
        nl = simulate(model, 5.0, HalfSinePulse(0.01, 0.05), method="nonlinear", rtol=1e-9, atol=1e-13, **kw)
        assert not nl.terminated and nl.method == "nonlinear" and lin.method == "linear"
        assert_allclose(nl.time_s, lin.time_s)
        for name in ("steer_angle", "roll_angle"):
            assert rel_diff(nl.outputs[name], lin.outputs[name]) < 1e-3
        for name in model.state_names:
            assert rel_diff(nl.states[name], lin.states[name]) < 1e-3


def test_two_dof_large_input_saturates():
    """Softening steer spring: a 20 N m hit steers 0.2 rad linearly (4x the saturation angle);
    the nonlinear peak is > 20 % larger."""
    model = SaturatingTwoDof()
    lin = simulate(model, 5.0, RectangularPulse(20.0, 0.05), duration_s=2.0, hold="zoh")
    nl = simulate(model, 5.0, RectangularPulse(20.0, 0.05), duration_s=2.0, hold="zoh", method="nonlinear")
    ratio = np.abs(nl.outputs["steer_angle"]).max() / np.abs(lin.outputs["steer_angle"]).max()
    assert ratio > 1.2


def test_nonlinear_sampled_series_and_initial_state():
    model = SaturatingTwoDof()
    t = time_grid(1.0, 500.0)
    series = 0.01 * np.sin(2 * np.pi * 3.0 * t)
    x0 = {"phi": 1e-3, "delta_dot": -2e-3}
    lin = simulate(model, 5.0, series, duration_s=1.0, sample_rate_hz=500.0, initial_state=x0)
    nl = simulate(model, 5.0, SampledTorque(t, series), duration_s=1.0, sample_rate_hz=500.0, initial_state=x0,
                  method="nonlinear", rtol=1e-9, atol=1e-13)
    assert nl.states["phi"][0] == 1e-3 and nl.states["delta_dot"][0] == -2e-3
    assert rel_diff(nl.outputs["steer_angle"], lin.outputs["steer_angle"]) < 1e-3


def test_nonlinear_capsize_stops_and_reports():
    model = SaturatingTwoDof(SatParams(k_phi_Nm_per_rad=-30.0))
    res = simulate(model, 5.0, HalfSinePulse(1.0, 0.05), duration_s=30.0, method="nonlinear", roll_limit_rad=0.8)
    assert res.terminated
    t = res.termination_time_s
    assert res.termination_reason == f"capsized at t = {t:.2f} s (|roll| > 0.8 rad)"
    assert res.time_s[-1] <= t < res.time_s[-1] + 1e-3
    assert np.abs(res.outputs["roll_angle"]).max() <= 0.8
    # the same run on the linear path stops at nearly the same time (roll dynamics nearly linear)
    lin = simulate(model, 5.0, HalfSinePulse(1.0, 0.05), duration_s=30.0, roll_limit_rad=0.8)
    assert lin.terminated and lin.termination_time_s == pytest.approx(t, abs=0.2)


def test_integration_failure_is_reported_not_returned_as_garbage():
    model = SaturatingTwoDof()
    good = model.nonlinear_system(5.0)

    def rhs(t, x, u):
        return good.rhs(t, x, u) * (np.nan if t > 0.2 else 1.0)

    class Broken(SaturatingTwoDof):
        def nonlinear_system(self, speed_mps):
            return dataclasses.replace(good, rhs=rhs, jacobian=None)

    res = simulate(Broken(), 5.0, HalfSinePulse(1.0, 0.05), duration_s=2.0, method="nonlinear")
    # the integrator's last step reaches past 0.2 s, its interpolant is NaN over the whole step
    assert res.terminated and res.termination_reason.startswith("integration failed at t = ")
    assert res.termination_reason.endswith("the state is no longer finite")
    assert 0.1 < res.termination_time_s <= 0.2 + 1e-3 and res.time_s[-1] < res.termination_time_s
    for name, a in res.states.items():
        assert np.all(np.isfinite(a)), name


def test_model_without_nonlinear_formulation():
    class LinearOnly(Model):
        name = "test_linear_only"
        description = "test model"
        parameter_class = SatParams
        dof_names = ("phi", "delta")
        dof_units = ("rad", "rad")
        second_order = SaturatingTwoDof.second_order
        _mck = SaturatingTwoDof._mck

    with pytest.raises(ValueError, match="method='nonlinear'.*no nonlinear formulation"):
        simulate(LinearOnly(), 5.0, PULSE, duration_s=1.0, method="nonlinear")
    assert simulate(LinearOnly(), 5.0, PULSE, duration_s=1.0).n_samples == 1001


@pytest.mark.skipif("whipple_benchmark" not in MODELS, reason="whipple_benchmark not registered")
def test_whipple_has_no_nonlinear_path_but_capsizes_linearly():
    preset = get_preset("meijaard2007_benchmark")
    model = build_model(preset.model, preset.params)
    with pytest.raises(ValueError, match="whipple_benchmark.*no nonlinear formulation"):
        simulate(model, 5.0, HalfSinePulse(1.0, 0.05), duration_s=1.0, method="nonlinear")
    # below the weave speed (4.29 m/s, Meijaard 2007) the benchmark bicycle falls over
    res = simulate(model, 3.0, HalfSinePulse(1.0, 0.05), duration_s=30.0)
    assert res.terminated and res.termination_reason.startswith("capsized at t = ")
    assert res.time_s[-1] < 10.0


# -- sharp71 (TTW equivalent motorcycle, Table 4) ----------------------------------------------

def sharp71(preset: str = "ttw_ct29", effects=()) -> Model:
    p = get_preset(preset)
    return build_model(p.model, p.params, effects=effects)


def lag_state_response(model, speed, torque, duration_s):
    """Exact FOH response of the lag-state linear model (``lag_state_descriptor``, Eq. A10 exact)."""
    E, A, B = model.lag_state_descriptor(np.array([speed]))
    A, b = np.linalg.solve(E[0], A[0]), np.linalg.solve(E[0], B[0])[:, 0]
    t = time_grid(duration_s, 1000.0)
    return simulate_linear(A, b, np.zeros(A.shape[0]), torque.torque(t), 1e-3, "foh")


OUTPUT_STATE = {"steer_angle": "delta", "roll_angle": "phi", "yaw_rate": "psi_dot", "lateral_velocity": "y_dot"}


def test_sharp71_small_input_agrees_with_its_linearisation():
    """A 0.02 N m hit (1/1000 of the track test's) at 65 km/h: nonlinear path vs the exact
    linearisation (lag states) - relative difference < 1e-3 on every output (measured ~2e-7
    at rtol 1e-8; ~1e-5 at the default tolerances)."""
    model = sharp71()
    small = HalfSinePulse(0.02, 0.05)
    nl = simulate(model, V65, small, duration_s=3.0, method="nonlinear")
    X = lag_state_response(model, V65, small, 3.0)
    names = model.nonlinear_system(V65).state_names
    for out, state in OUTPUT_STATE.items():
        assert rel_diff(nl.outputs[out], X[names.index(state)]) < 1e-3, out
    assert rel_diff(nl.outputs["tilt_lever_angle"], model.params.tilt_lever_ratio * X[names.index("phi")]) < 1e-3


def test_sharp71_quasi_static_lag_differs_at_second_order():
    """Documented: Appendix 2's quasi-static tyre lag (alphabar ~ alpha - sigma/V alpha') versus exact
    lag states, 20 N m pulse at 65 km/h. The expansion's error is of order (|lambda| sigma/V)^2 of the
    wobble (3.5e-3 here: |lambda| = 41.1 1/s). Measured relative differences: steer 1.9e-3, yaw rate
    2.3e-3, lateral velocity 2.3e-3, roll 2.8e-4 (roll carries little wobble)."""
    model = sharp71()
    qs = simulate(model, V65, PULSE, duration_s=3.0)
    X = lag_state_response(model, V65, PULSE, 3.0)
    names = model.nonlinear_system(V65).state_names
    diffs = {out: rel_diff(qs.outputs[out], X[names.index(s)]) for out, s in OUTPUT_STATE.items()}
    lam = np.linalg.eigvals(model.state_matrices([V65])[0][0])
    second_order = (np.abs(lam[lam.imag > 0.5]).max() * model.params.front_relaxation_length_m / V65) ** 2
    for out in ("steer_angle", "yaw_rate", "lateral_velocity"):
        assert 0.3 * second_order < diffs[out] < second_order, out
    assert diffs["roll_angle"] < 0.2 * second_order
    assert 3e-5 < diffs["roll_angle"] < 3e-4
    lam = np.linalg.eigvals(model.state_matrices([V65])[0][0])
    wobble = lam[np.argmax(lam.imag)]
    assert model.lag_parameter(V65, wobble) ** 2 == pytest.approx(second_order, rel=1e-9)   # 3.5e-3
    # hence the quasi-static model is NOT the reference for the < 1e-3 agreement test
    nl = simulate(model, V65, HalfSinePulse(0.02, 0.05), duration_s=3.0, method="nonlinear")
    qs_small = simulate(model, V65, HalfSinePulse(0.02, 0.05), duration_s=3.0)
    assert rel_diff(nl.outputs["steer_angle"], qs_small.outputs["steer_angle"]) > 1e-3


def test_sharp71_small_input_through_the_lag_effect():
    """The same agreement through the one interface: simulate(method='linear') of the model with the
    tyre_relaxation_lag effect (exact lag states) against simulate(method='nonlinear')."""
    model = sharp71(effects=[get_effect("tyre_relaxation_lag")()])
    small = HalfSinePulse(0.02, 0.05)
    lin = simulate(model, V65, small, duration_s=3.0, pre_trigger_s=0.1)
    nl = simulate(model, V65, small, duration_s=3.0, pre_trigger_s=0.1, method="nonlinear")
    for out in ("steer_angle", "roll_angle", "tilt_lever_angle", "yaw_rate", "lateral_velocity"):
        assert rel_diff(nl.outputs[out], lin.outputs[out]) < 1e-3, out
    for name in set(lin.states) & set(nl.states):
        assert rel_diff(nl.states[name], lin.states[name]) < 1e-3, name
    X = lag_state_response(sharp71(), V65, small, 3.0)
    assert rel_diff(lin.outputs["steer_angle"][100:], X[3]) < 1e-9


def test_sharp71_large_input_saturates():
    """Documented case, 65 km/h, 50 ms half-sine: at the track test's 20 N m the nonlinear peaks stay
    within 0.5 % of linear; at 200 N m the front slip nears the side-force peak of Fig. 7a and the
    peak roll is 13 % and the peak steer 7 % above linear (measured)."""
    model = sharp71()
    for peak, lo_roll, lo_steer in ((20.0, None, None), (200.0, 1.08, 1.04)):
        pulse = HalfSinePulse(peak, 0.05)
        nl = simulate(model, V65, pulse, duration_s=3.0, method="nonlinear")
        X = lag_state_response(model, V65, pulse, 3.0)
        names = nl.states.keys()
        r_roll = np.abs(nl.outputs["roll_angle"]).max() / np.abs(X[list(names).index("phi")]).max()
        r_steer = np.abs(nl.outputs["steer_angle"]).max() / np.abs(X[list(names).index("delta")]).max()
        if lo_roll is None:
            assert abs(r_roll - 1) < 5e-3 and abs(r_steer - 1) < 5e-3
        else:
            assert r_roll > lo_roll and r_steer > lo_steer
            assert np.abs(nl.states["front_slip_lagged"]).max() > 0.1


def test_sharp71_capsize_low_speed():
    """5 m/s: capsize pole +0.70 1/s. From a 0.05 rad lean both paths fall past 0.5 rad and stop:
    linear at 1.90 s, nonlinear earlier, at 1.71 s (the camber thrust saturates as the lean grows:
    Fig. 7c shape, peak 0.75 Fz)."""
    model = sharp71()
    kw = dict(duration_s=40.0, initial_state={"phi": 0.05}, roll_limit_rad=0.5)
    nl = simulate(model, 5.0, None, method="nonlinear", **kw)
    lin = simulate(model, 5.0, None, **kw)
    for res in (nl, lin):
        assert res.terminated and res.termination_reason.startswith("capsized at t = ")
        assert 1.0 < res.termination_time_s < 10.0
        assert res.n_samples < 10_001 and np.abs(res.outputs["roll_angle"]).max() <= 0.5
    assert nl.termination_time_s < lin.termination_time_s


def test_analytic_jacobian_of_the_nonlinear_system_matches_finite_differences():
    """The nonlinear right-hand side ships an analytic Jacobian (saturating tyres, lag
    states, effect forces); check it away from x = 0, where the tyres are nonlinear."""
    model = sharp71(effects=[get_effect("steering_coulomb_friction")(friction_torque_Nm=1.0,
                                                                      regularisation_rate_radps=0.05)])
    system = model.nonlinear_system(65 / 3.6)
    rng = np.random.default_rng(4)
    x = 0.05 * rng.standard_normal(len(system.state_names))
    u = np.array([3.0])
    J = system.jacobian(0.0, x, u)
    f0 = system.rhs(0.0, x, u)
    num = np.empty_like(J)
    for j in range(x.size):
        h = 1e-7 * max(1.0, abs(x[j]))
        e = np.zeros_like(x); e[j] = h
        num[:, j] = (system.rhs(0.0, x + e, u) - system.rhs(0.0, x - e, u)) / (2 * h)
    scale = np.abs(num).max(axis=1, keepdims=True) + 1e-12
    assert np.max(np.abs(J - num) / scale) < 1e-5
    assert f0.shape == (x.size,)
