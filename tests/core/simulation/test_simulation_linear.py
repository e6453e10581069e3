"""Linear path: exact ZOH/FOH discretisation (ttw_core.simulation.linear).

References used here are independent of the code under test: ``scipy.linalg.expm``
at each sample time, closed-form step responses, ``scipy.signal.lsim``,
``solve_ivp`` at tight tolerance, and a matrix-pencil estimate of the poles of
the simulated free decay compared with ``numpy.linalg.eigvals(A)``.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.signal
from hypothesis import given, settings, strategies as st
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from ttw_core.models import build_model
from ttw_core.models.base import Model
from ttw_core.params.base import ParameterSet, param
from ttw_core.params.presets import get_preset
from ttw_core.simulation import HalfSinePulse, RectangularPulse, SampledTorque, simulate
from ttw_core.simulation.linear import discretise, expm, matrix_powers, propagate

V65 = 65 / 3.6


# -- a small test model: roll and steer, speed-dependent gyroscopic coupling ---------------

class TwoDofParams(ParameterSet):
    J_phi_kgm2: float = param(10.0, unit="kg m^2", description="roll inertia", gt=0)
    J_delta_kgm2: float = param(0.5, unit="kg m^2", description="steer inertia", gt=0)
    J_coupling_kgm2: float = param(0.3, unit="kg m^2", description="roll-steer product of inertia")
    k_phi_Nm_per_rad: float = param(400.0, unit="N m/rad", description="roll stiffness (negative: capsize)")
    k_delta_Nm_per_rad: float = param(80.0, unit="N m/rad", description="steer stiffness")
    k_coupling_Nm_per_rad: float = param(20.0, unit="N m/rad", description="roll-steer stiffness")
    c_phi_Nms_per_rad: float = param(2.0, unit="N m s/rad", description="roll damping")
    c_delta_Nms_per_rad: float = param(1.5, unit="N m s/rad", description="steer damping")
    gyro_Ns_per_rad: float = param(0.2, unit="N s/rad", description="gyroscopic coupling per unit speed")


class TwoDof(Model):
    """``M q'' + (C0 + V G) q' + K q = [0, 1] T`` with q = (phi, delta)."""

    name = "test_two_dof"
    description = "test model"
    parameter_class = TwoDofParams
    dof_names = ("phi", "delta")
    dof_units = ("rad", "rad")

    def second_order(self, speeds_mps):
        p = self.params
        v = np.asarray(speeds_mps, dtype=float)[:, None, None]
        M = np.array([[p.J_phi_kgm2, p.J_coupling_kgm2], [p.J_coupling_kgm2, p.J_delta_kgm2]])
        C0 = np.diag([p.c_phi_Nms_per_rad, p.c_delta_Nms_per_rad])
        G = np.array([[0.0, p.gyro_Ns_per_rad], [-p.gyro_Ns_per_rad, 0.0]])
        K = np.array([[p.k_phi_Nm_per_rad, p.k_coupling_Nm_per_rad], [p.k_coupling_Nm_per_rad, p.k_delta_Nm_per_rad]])
        s = v.shape[0]
        return (np.broadcast_to(M, (s, 2, 2)).copy(), C0 + v * G, np.broadcast_to(K, (s, 2, 2)).copy(),
                np.broadcast_to(np.array([[0.0], [1.0]]), (s, 2, 1)).copy())


def sharp71(preset: str = "ttw_ct29") -> Model:
    p = get_preset(preset)
    return build_model(p.model, p.params)


def matrix_pencil(y: np.ndarray, dt: float, order: int) -> np.ndarray:
    """Continuous-time poles of a sum of ``order`` damped exponentials sampled every ``dt``.

    Hua & Sarkar (1990) matrix-pencil method on the stacked Hankel matrices of all
    channels (rows of ``y``); uses only the samples, not the model.
    """
    y = np.atleast_2d(y)
    L = min(y.shape[1] // 2, 8 * order)   # pencil parameter: noise-free data needs little more than order
    H = np.vstack([np.lib.stride_tricks.sliding_window_view(ch, L + 1) for ch in y])
    Vh = np.linalg.svd(H, full_matrices=False)[2]
    V = Vh[:order].conj().T
    z = np.linalg.eigvals(np.linalg.pinv(V[:-1]) @ V[1:])
    return np.log(z.astype(complex)) / dt


def assert_poles_match(estimated: np.ndarray, expected: np.ndarray, rtol: float = 0.005) -> None:
    """Each expected pole has an estimate with frequency and decay rate within ``rtol``."""
    for lam in expected:
        est = estimated[np.argmin(np.abs(estimated - lam))]
        assert abs(est.imag - lam.imag) <= rtol * abs(lam.imag) + 1e-12, (lam, est)
        assert abs(est.real - lam.real) <= rtol * abs(lam.real) + 1e-12, (lam, est)


# -- the discretisation itself -----------------------------------------------------------

@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 12), log_norm=st.floats(-6.0, 2.5))
def test_expm_matches_scipy(seed, n, log_norm):
    rng = np.random.default_rng(seed)
    M = rng.normal(size=(n, n))
    M *= 10.0 ** log_norm / np.abs(M).sum(axis=0).max()
    ref = scipy.linalg.expm(M)
    assert_allclose(expm(M), ref, rtol=1e-11, atol=1e-13 * np.abs(ref).max())


def test_zoh_foh_match_cont2discrete():
    A, B = TwoDof().state_matrices([3.0])
    A, b = A[0], B[0][:, 0]
    h = 1e-3
    for hold, c2d in (("zoh", "zoh"), ("foh", "foh")):
        Phi, b_xi, d = discretise(A, b, h, hold)
        Ad, Bd, Cd, Dd, _ = scipy.signal.cont2discrete((A, b[:, None], np.eye(4), np.zeros((4, 1))), h, method=c2d)
        assert_allclose(Phi, Ad, rtol=1e-12, atol=1e-15)
        # scipy's FOH realisation: x = xi + D u with Cd = I, so Dd is our feed-through d and Bd our b_xi
        assert_allclose(b_xi, Bd[:, 0], rtol=1e-10, atol=1e-15)
        assert_allclose(d, Dd[:, 0], rtol=1e-10, atol=1e-15)


def test_matrix_powers_by_doubling():
    Phi = scipy.linalg.expm(TwoDof().state_matrices([2.0])[0][0] * 0.01)
    P = matrix_powers(Phi, 37)
    for i in (0, 1, 2, 5, 16, 17, 36, 37):
        assert_allclose(P[i], np.linalg.matrix_power(Phi, i), rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("N", [1, 2, 7, 100, 1001])
@pytest.mark.parametrize("block", [None, 1, 3, 64, 5000])
def test_blocked_recursion_equals_plain_recursion(N, block):
    rng = np.random.default_rng(N)
    Phi = scipy.linalg.expm(sharp71().state_matrices([V65])[0][0] * 1e-3)
    b = rng.normal(size=8)
    x0 = rng.normal(size=8)
    u = rng.normal(size=N) * (rng.random(N) < 0.3)   # sparse input: active and inactive blocks
    ref = np.empty((8, N))
    x = x0.copy()
    for k in range(N):
        ref[:, k] = x
        x = Phi @ x + b * u[k]
    assert_allclose(propagate(Phi, b, x0, u, block=block), ref, rtol=1e-11, atol=1e-12 * np.abs(ref).max())


# -- exactness: free response is expm(A t) x0 --------------------------------------------------

two_dof_params = st.builds(
    TwoDofParams,
    J_phi_kgm2=st.floats(1.0, 20.0), J_delta_kgm2=st.floats(0.2, 2.0), J_coupling_kgm2=st.floats(-0.1, 0.1),
    k_phi_Nm_per_rad=st.floats(-50.0, 800.0), k_delta_Nm_per_rad=st.floats(10.0, 200.0),
    k_coupling_Nm_per_rad=st.floats(-30.0, 30.0), c_phi_Nms_per_rad=st.floats(-1.0, 5.0),
    c_delta_Nms_per_rad=st.floats(0.0, 5.0), gyro_Ns_per_rad=st.floats(-1.0, 1.0))


@settings(max_examples=25, deadline=None)
@given(params=two_dof_params, speed=st.floats(0.5, 40.0), rate=st.sampled_from([100.0, 250.0, 1000.0]),
       x0=st.lists(st.floats(-0.1, 0.1), min_size=4, max_size=4), hold=st.sampled_from(["zoh", "foh"]))
def test_free_response_is_expm(params, speed, rate, x0, hold):
    """Linear simulation equals ``expm(A t) x0`` at every sample (STYLE.md property)."""
    model = TwoDof(params)
    A = model.state_matrices([speed])[0][0]
    res = simulate(model, speed, None, duration_s=0.5, sample_rate_hz=rate, initial_state=np.array(x0),
                   hold=hold, roll_limit_rad=None)
    X = np.vstack([res.states[n] for n in model.state_names])
    idx = np.unique(np.r_[0, 1, 2, np.linspace(3, res.n_samples - 1, 12).astype(int)])
    ref = np.column_stack([scipy.linalg.expm(A * res.time_s[k]) @ np.array(x0) for k in idx])
    assert_allclose(X[:, idx], ref, rtol=1e-9, atol=1e-10 * max(np.abs(ref).max(), 1e-12))


def test_zoh_rectangular_pulse_is_exact():
    """A pulse with edges on sample instants is reproduced exactly by the ZOH: compare with the
    closed-form step response ``x(t) = A^-1 (e^{A t} - I) b T`` and the free decay after it."""
    model = sharp71()
    A, B = model.state_matrices([V65])
    A, b = A[0], B[0][:, 0]
    T, t0, t1 = 10.0, 0.02, 0.07
    res = simulate(model, V65, RectangularPulse(T, t1 - t0, start_s=t0), duration_s=1.0, pre_trigger_s=0.01,
                   hold="zoh")
    X = np.vstack([res.states[n] for n in model.state_names])

    def exact(t):
        if t <= t0:
            return np.zeros(8)
        tau = min(t, t1) - t0
        # integral_0^tau e^{A s} ds b T, from the augmented exponential (A is singular: two zero poles)
        aug = np.zeros((9, 9)); aug[:8, :8] = A; aug[:8, 8] = b
        x_end = scipy.linalg.expm(aug * tau)[:8, 8] * T
        return x_end if t <= t1 else scipy.linalg.expm(A * (t - t1)) @ x_end

    idx = np.r_[0:20, 25, 40, 69, 70, 71, 80, 90, 300, 1000, res.n_samples - 1]
    ref = np.column_stack([exact(res.time_s[i]) for i in idx])
    assert_allclose(X[:, idx], ref, rtol=1e-9, atol=1e-12 * np.abs(ref).max())


def test_foh_piecewise_linear_input_is_exact():
    """FOH is exact for a torque that is linear between samples (a triangle on the grid):
    reference from solve_ivp (DOP853, rtol 1e-12) integrated piece by piece."""
    model = TwoDof()
    A, B = model.state_matrices([5.0])
    A, b = A[0], B[0][:, 0]
    knots_t, knots_u = [0.0, 0.03, 0.05, 0.06], [0.0, 3.0, -1.0, 0.0]
    torque = SampledTorque(knots_t, knots_u)
    res = simulate(model, 5.0, torque, duration_s=0.3, hold="foh")
    X = np.vstack([res.states[n] for n in model.state_names])
    x = np.zeros(4)
    pieces = list(zip(knots_t[:-1], knots_t[1:])) + [(knots_t[-1], 0.3)]
    ref_t, ref_x = [], []
    for ta, tb in pieces:
        mask = (res.time_s >= ta - 1e-12) & (res.time_s <= tb + 1e-12)
        sol = solve_ivp(lambda t, y: A @ y + b * torque.torque(t), (ta, tb), x, method="DOP853",
                        t_eval=res.time_s[mask], rtol=1e-12, atol=1e-15)
        ref_t.append(sol.t); ref_x.append(sol.y); x = sol.y[:, -1]
    t_ref, X_ref = np.concatenate(ref_t), np.concatenate(ref_x, axis=1)
    k = np.searchsorted(res.time_s, t_ref - 1e-12)
    assert_allclose(X[:, k], X_ref, rtol=1e-8, atol=1e-10 * np.abs(X_ref).max())


@pytest.mark.parametrize("hold, interp", [("foh", True), ("zoh", False)])
def test_agrees_with_lsim(hold, interp):
    model = sharp71()
    A, B = model.state_matrices([V65])
    names, _, Cy = model.output_matrix(V65)
    res = simulate(model, V65, HalfSinePulse(20.0, 0.05, start_s=0.1), duration_s=2.0, pre_trigger_s=0.1, hold=hold)
    u = res.steer_torque_Nm
    _, y, _ = scipy.signal.lsim((A[0], B[0], Cy, np.zeros((len(names), 1))), u, res.time_s - res.time_s[0],
                                interp=interp)
    for i, name in enumerate(names):
        assert_allclose(res.outputs[name], y[:, i], rtol=0, atol=1e-10 * np.abs(y[:, i]).max())


def test_foh_half_sine_close_to_continuous_pulse():
    """Sampling the 50 ms half-sine at 1 kHz and holding it linearly changes the response by
    less than 1e-3 of its peak (continuous reference: solve_ivp, DOP853, rtol 1e-11)."""
    model = sharp71()
    A, B = model.state_matrices([V65])
    A, b = A[0], B[0][:, 0]
    pulse = HalfSinePulse(20.0, 0.05)
    res = simulate(model, V65, pulse, duration_s=1.5)
    s1 = solve_ivp(lambda t, y: A @ y + b * pulse.torque(t), (0.0, 0.05), np.zeros(8), method="DOP853",
                   rtol=1e-11, atol=1e-14, t_eval=res.time_s[:51])
    s2 = solve_ivp(lambda t, y: A @ y, (0.05, 1.5), s1.y[:, -1], method="DOP853", rtol=1e-11, atol=1e-14,
                   t_eval=res.time_s[50:])
    ref = np.concatenate([s1.y, s2.y[:, 1:]], axis=1)
    for name in ("delta", "phi"):
        i = model.state_names.index(name)
        err = np.abs(res.states[name] - ref[i]).max() / np.abs(ref[i]).max()
        assert err < 1e-3, (name, err)
        # ZOH delays the input by half a sample: visibly worse, still small
        res_z = simulate(model, V65, pulse, duration_s=1.5, hold="zoh")
        assert np.abs(res_z.states[name] - ref[i]).max() / np.abs(ref[i]).max() > err


# -- modes of the free decay ----------------------------------------------------------------

def test_free_decay_has_eigen_solver_modes_two_dof():
    model = TwoDof()
    A = model.state_matrices([5.0])[0][0]
    res = simulate(model, 5.0, HalfSinePulse(1.0, 0.02), duration_s=4.0)
    k0 = np.searchsorted(res.time_s, 0.021)
    Y = np.vstack([res.outputs["steer_angle"][k0::4], res.outputs["roll_angle"][k0::4]])
    est = matrix_pencil(Y / np.abs(Y).max(axis=1, keepdims=True), 4e-3, 4)
    assert_poles_match(est, np.linalg.eigvals(A))


@pytest.mark.parametrize("preset, speed_kmh", [("ttw_ct29", 65.0), ("ttw_ct15", 56.0), ("ttw_ct46", 78.0)])
def test_free_decay_has_eigen_solver_modes_sharp71(preset, speed_kmh):
    """After the 20 N m, 50 ms pulse (Sect. 4) the measured outputs delta and phi_l contain weave,
    wobble, capsize and the real steer/roll mode with the eigenvalues of A (within 0.5 %).
    The two zero poles (y, psi) are unobservable in delta and phi."""
    model = sharp71(preset)
    V = speed_kmh / 3.6
    lam = np.linalg.eigvals(model.state_matrices([V])[0][0])
    lam = lam[np.abs(lam) > 1e-9]
    res = simulate(model, V, HalfSinePulse(20.0, 0.05), duration_s=3.0)
    k0 = np.searchsorted(res.time_s, 0.06)
    Y = np.vstack([res.outputs["steer_angle"][k0::5], res.outputs["tilt_lever_angle"][k0::5]])
    est = matrix_pencil(Y / np.abs(Y).max(axis=1, keepdims=True), 5e-3, lam.size)
    assert_poles_match(est, lam)


# -- capsize on the linear path ---------------------------------------------------------------

def test_linear_capsize_is_reported_where_it_happens():
    """sharp71 at 5 m/s has an unstable capsize pole (+0.24 1/s): from a 0.05 rad lean the roll
    passes 0.5 rad after ~10 s; the run stops there and says when (checked against expm)."""
    model = sharp71()
    V = 5.0
    A = model.state_matrices([V])[0][0]
    lam = np.linalg.eigvals(A)
    assert lam.real.max() > 0.2
    res = simulate(model, V, None, duration_s=60.0, initial_state={"phi": 0.05}, roll_limit_rad=0.5)
    assert res.terminated
    t_stop = res.termination_time_s
    assert res.termination_reason == f"capsized at t = {t_stop:.2f} s (|roll| > 0.5 rad)"
    assert res.time_s[-1] <= t_stop < res.time_s[-1] + 1e-3
    assert np.abs(res.outputs["roll_angle"]).max() <= 0.5
    x0 = np.zeros(8); x0[model.state_names.index("phi")] = 0.05
    phi = lambda t: (scipy.linalg.expm(A * t) @ x0)[model.state_names.index("phi")]
    assert abs(phi(t_stop)) == pytest.approx(0.5, rel=1e-5)
    assert abs(phi(t_stop - 2e-3)) < 0.5
    assert len(res.to_dict()["time_s"]) == res.n_samples


def test_linear_without_roll_limit_runs_to_the_end():
    model = sharp71()
    res = simulate(model, 5.0, None, duration_s=60.0, initial_state={"phi": 0.05}, roll_limit_rad=None)
    assert not res.terminated and res.termination_reason is None and res.n_samples == 60_001
    assert np.abs(res.outputs["roll_angle"]).max() > 1.0
