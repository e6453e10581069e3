"""The Whipple bicycle benchmark against Meijaard et al. (2007).

Reference numbers and their sources: ``meijaard2007_reference.py`` next to this
file. Meijaard's signs throughout (lean right, steer right positive).
"""

from __future__ import annotations

import doctest
import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, linear_sum_assignment

import ttw_core.models.whipple as whipple_module
from ttw_core.models import MODELS, SpeedError, build_model, get_model_class
from ttw_core.models.whipple import WhippleBenchmark, canonical_matrices
from ttw_core.params.whipple import Meijaard2007Parameters


def _load_reference():
    """The reference module by path (works in every pytest import mode)."""
    path = Path(__file__).with_name("meijaard2007_reference.py")
    spec = importlib.util.spec_from_file_location("meijaard2007_reference", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


ref = _load_reference()
MODEL = WhippleBenchmark()
G = ref.TABLE1["g"]


def eigenvalues(model: WhippleBenchmark, speeds) -> np.ndarray:
    """(s, 4) eigenvalues of the explicit state matrix at each speed [1/s]."""
    A, _ = model.state_matrices(speeds)
    return np.linalg.eigvals(A)


def match(computed, expected) -> tuple[np.ndarray, np.ndarray]:
    """Pair two sets of eigenvalues by a minimum-total-distance assignment."""
    computed, expected = np.asarray(computed, complex), np.asarray(expected, complex)
    cost = np.abs(computed[:, None] - expected[None, :])
    rows, cols = linear_sum_assignment(cost)
    return computed[rows], expected[cols]


def max_real(v: float) -> float:
    return float(eigenvalues(MODEL, [v])[0].real.max())


# -- parameters and canonical matrices ---------------------------------------------

def test_default_parameters_are_table1():
    # Table 1 (see meijaard2007_reference.py for the sources).
    assert Meijaard2007Parameters().to_meijaard() == ref.TABLE1


@pytest.mark.parametrize("name", ["M", "C1", "K0", "K2"])
def test_canonical_matrices_match_published(name):
    # Appendix A, (A21) M, (A27) C1, (A23) K0, (A25) K2, printed to ~15 significant digits.
    computed = dict(zip(["M", "C1", "K0", "K2"], canonical_matrices(Meijaard2007Parameters())))[name]
    expected = np.array(getattr(ref, name))
    assert computed.shape == (2, 2)
    # Measured: max relative difference 1.5e-14 (M[1,1]: the paper rounds to 14 decimals);
    # the published zeros are exact zeros here.
    assert_allclose(computed, expected, rtol=1e-12, atol=0.0)


def test_canonical_matrices_from_parameters_built_by_symbol():
    p = Meijaard2007Parameters.from_meijaard(ref.TABLE1)
    for a, b in zip(canonical_matrices(p), MODEL.canonical):
        assert_allclose(a, b, rtol=0, atol=0)


def test_second_order_is_the_canonical_form():
    v = np.array([0.0, 2.5, 7.0])
    M, C, K, F = MODEL.second_order(v)
    M0, C1, K0, K2 = MODEL.canonical
    assert M.shape == C.shape == K.shape == (3, 2, 2) and F.shape == (3, 2, 1)
    for i, vi in enumerate(v):
        assert_allclose(M[i], M0, rtol=0, atol=0)
        assert_allclose(C[i], vi * C1, rtol=1e-15, atol=0)
        assert_allclose(K[i], G * K0 + vi**2 * K2, rtol=1e-15, atol=0)
        assert_allclose(F[i], [[0.0], [1.0]], rtol=0, atol=0)
    M[0, 0, 0] = -1.0  # returned arrays are copies: the model stays intact
    assert MODEL.second_order([1.0])[0][0, 0, 0] == pytest.approx(ref.M[0][0], rel=1e-14)


def test_state_matrices_match_dtk_printout():
    # DynamicistToolKit doctests (A, B printed to 8 decimals at v = 0, 5, 5.2, 10 m/s).
    speeds = sorted(ref.DTK_A_LOWER)
    A, B = MODEL.state_matrices(speeds)
    for i, v in enumerate(speeds):
        assert_allclose(A[i, :2], [[0, 0, 1, 0], [0, 0, 0, 1]], rtol=0, atol=0)
        assert_allclose(A[i, 2:], ref.DTK_A_LOWER[v], rtol=0, atol=ref.DTK_PRINT_ATOL, err_msg=f"v = {v}")
        assert_allclose(B[i, 2:, 0], ref.DTK_B_STEER_LOWER, rtol=0, atol=ref.DTK_PRINT_ATOL)


# -- Table 2 eigenvalues --------------------------------------------------------------

def test_table2_eigenvalues_all_speeds():
    # Table 2, v = 0, 1, ..., 10 m/s, 14 decimals printed. Measured: max |difference| 6.1e-13
    # (castoring root at 7 m/s, relative 3.3e-14); the tolerance leaves room for LAPACK builds.
    speeds = np.array(ref.TABLE2_SPEEDS)
    ev = eigenvalues(MODEL, speeds)
    worst = 0.0
    for i, v in enumerate(speeds):
        got, want = match(ev[i], ref.TABLE2_EIGENVALUES[float(v)])
        assert_allclose(got, want, rtol=1e-12, atol=1e-11, err_msg=f"v = {v} m/s")
        worst = max(worst, float(np.abs(got - want).max()))
    assert worst < 1e-11


@pytest.mark.parametrize("v", [1.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0])
def test_table2_modes_by_name(v):
    # Mode structure for v >= 1: one real capsize root, a weave pair, one castoring root.
    ev = eigenvalues(MODEL, [v])[0]
    complex_ = ev[np.abs(ev.imag) > 1e-9]
    real = np.sort(ev[np.abs(ev.imag) <= 1e-9].real)
    assert complex_.size == 2 and real.size == 2
    weave = complex_[np.argmax(complex_.imag)]
    assert_allclose(weave, ref.TABLE2_WEAVE[v], rtol=1e-12, atol=1e-11)
    assert_allclose(real[0], ref.TABLE2_CASTOR[v], rtol=1e-12, atol=1e-11)
    assert_allclose(real[1], ref.TABLE2_CAPSIZE[v], rtol=1e-12, atol=1e-11)


def test_zero_speed_is_valid_and_matches_table2():
    lin = MODEL.linearize(0.0)
    ev = np.linalg.eigvals(lin.A)
    assert np.all(np.abs(ev.imag) < 1e-12)
    got, want = match(ev, ref.TABLE2_EIGENVALUES[0.0])
    assert_allclose(got, want, rtol=0, atol=1e-12)


# -- characteristic speeds (Table 2 part a) ----------------------------------------------

def test_weave_speed_by_root_finding():
    # Weave pair crosses the imaginary axis: the largest real part changes sign in [4, 5] m/s.
    vw = brentq(max_real, 4.0, 5.0, xtol=1e-14, rtol=1e-15)
    assert abs(vw - ref.V_WEAVE) < 1e-8  # measured 5e-15
    ev = eigenvalues(MODEL, [ref.V_WEAVE])[0]
    pair = ev[np.abs(ev.imag) > 1e-9]
    assert_allclose(np.abs(pair.imag), ref.WEAVE_IMAG_AT_VW, rtol=0, atol=1e-10)
    assert_allclose(pair.real, 0.0, rtol=0, atol=1e-10)


def test_weave_speed_by_hurwitz_determinant():
    # Independent of the eigen solver: for det(M s^2 + C s + K) = a4 s^4 + ... + a0 the
    # Hopf boundary is a1 a2 a3 - a0 a3^2 - a1^2 a4 = 0 (Routh-Hurwitz).
    M, C1, K0, K2 = MODEL.canonical

    def coefficients(v):
        C, K = v * C1, G * K0 + v * v * K2

        def mixed(X, Y):  # coefficient of the cross term of det(X + Y)
            return X[0, 0] * Y[1, 1] + X[1, 1] * Y[0, 0] - X[0, 1] * Y[1, 0] - X[1, 0] * Y[0, 1]

        return (np.linalg.det(M), mixed(M, C), mixed(M, K) + np.linalg.det(C), mixed(C, K), np.linalg.det(K))

    def hurwitz(v):
        a4, a3, a2, a1, a0 = coefficients(v)
        return a1 * a2 * a3 - a0 * a3**2 - a1**2 * a4

    vw = brentq(hurwitz, 4.0, 5.0, xtol=1e-14, rtol=1e-15)
    assert abs(vw - ref.V_WEAVE) < 1e-8  # measured 6e-15


def test_capsize_speed_by_root_finding():
    # The capsize root crosses zero between 6 and 7 m/s (Table 2: -0.004 at 6, +0.103 at 7).
    vc = brentq(max_real, 6.0, 7.0, xtol=1e-14, rtol=1e-15)
    assert abs(vc - ref.V_CAPSIZE) < 1e-8  # measured 4e-15
    # Same speed from det K(v) = det(g K0 + v^2 K2) = 0 (a zero eigenvalue).
    M, C1, K0, K2 = MODEL.canonical
    vc2 = brentq(lambda v: np.linalg.det(G * K0 + v * v * K2), 5.5, 7.0, xtol=1e-14, rtol=1e-15)
    assert abs(vc2 - ref.V_CAPSIZE) < 1e-8


def test_bifurcation_speed_by_root_finding():
    # Below v_d all four roots are real; above it two of them form the weave pair. The
    # discriminant prod_{i<j} (l_i - l_j)^2 changes sign exactly there.
    def discriminant(v):
        ev = eigenvalues(MODEL, [v])[0]
        d = 1.0 + 0j
        for i in range(4):
            for j in range(i + 1, 4):
                d *= (ev[i] - ev[j]) ** 2
        return d.real

    vd = brentq(discriminant, 0.5, 1.0, xtol=1e-14, rtol=1e-15)
    assert abs(vd - ref.V_BIFURCATION) < 1e-8  # measured 2e-15
    # The double root itself is ill-conditioned (errors ~ sqrt(eps)); the mean of the pair is not.
    ev = eigenvalues(MODEL, [ref.V_BIFURCATION])[0]
    pair = ev[np.argsort(-ev.real)[:2]]
    assert_allclose(pair.real.mean(), ref.DOUBLE_ROOT_AT_VD, rtol=0, atol=1e-10)
    assert np.abs(pair - ref.DOUBLE_ROOT_AT_VD).max() < 1e-6


def test_self_stable_exactly_between_weave_and_capsize():
    v = np.linspace(0.0, 10.0, 201)
    stable = eigenvalues(MODEL, v).real.max(axis=1) < 0
    assert_allclose(stable, (v > ref.V_WEAVE) & (v < ref.V_CAPSIZE), rtol=0, atol=0)


# -- time domain -------------------------------------------------------------------------------

def _integrate(v, x0, t_end):
    M, C, K, _ = MODEL.second_order([v])
    M, C, K = M[0], C[0], K[0]

    def rhs(t, x):
        q, qd = x[:2], x[2:]
        return np.concatenate([qd, np.linalg.solve(M, -C @ qd - K @ q)])

    return solve_ivp(rhs, (0.0, t_end), x0, method="DOP853", rtol=1e-11, atol=1e-13, dense_output=True)


def test_weave_decay_and_frequency_from_trajectory():
    # M q'' + C q' + K q = 0 at 5 m/s from the real part of the weave eigenvector; the decay
    # rate and frequency are read off the trajectory and compared with Table 2
    # (-0.77534188219585 +- 4.46486771378823 i). Required 0.5 %; measured 2e-13 (frequency), 3e-12 (decay).
    v = 5.0
    A, _ = MODEL.state_matrices([v])
    lam, vec = np.linalg.eig(A[0])
    k = int(np.argmax(lam.imag))
    x0 = (vec[:, k] / vec[0, k]).real  # phi(0) = 1
    sol = _integrate(v, x0, 6.0)
    phi = lambda t: sol.sol(t)[0]
    grid = np.linspace(0.0, 6.0, 6001)
    vals = phi(grid)
    idx = np.flatnonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))
    crossings = np.array([brentq(phi, grid[i], grid[i + 1], xtol=1e-14) for i in idx])
    assert crossings.size >= 6
    half_period = np.polyfit(np.arange(crossings.size), crossings, 1)[0]
    omega = math.pi / half_period
    period = 2.0 * math.pi / omega
    n = int(5.5 // period)
    sigma = math.log(phi(n * period) / phi(0.0)) / (n * period)
    want = ref.TABLE2_WEAVE[5.0]
    assert omega == pytest.approx(want.imag, rel=5e-3)
    assert sigma == pytest.approx(want.real, rel=5e-3)
    assert omega == pytest.approx(want.imag, rel=1e-6)  # what the tight integration actually gives
    assert sigma == pytest.approx(want.real, rel=1e-6)


def test_capsize_decay_from_trajectory():
    # The real capsize mode at 5 m/s decays as exp(-0.32286642900409 t) (Table 2).
    v = 5.0
    A, _ = MODEL.state_matrices([v])
    lam, vec = np.linalg.eig(A[0])
    k = int(np.argmin(np.abs(lam - ref.TABLE2_CAPSIZE[5.0])))
    x0 = (vec[:, k] / vec[0, k]).real
    sol = _integrate(v, x0, 4.0)
    ratios = sol.sol(np.array([1.0, 2.0, 4.0]))[0] / x0[0]
    sigma = np.log(ratios) / np.array([1.0, 2.0, 4.0])
    assert_allclose(sigma, ref.TABLE2_CAPSIZE[5.0], rtol=5e-3)
    assert_allclose(sigma, ref.TABLE2_CAPSIZE[5.0], rtol=1e-6)


# -- model interface -------------------------------------------------------------------------------

def test_registry_builds_it():
    assert MODELS["whipple_benchmark"] is WhippleBenchmark
    assert get_model_class("whipple_benchmark") is WhippleBenchmark
    model = build_model("whipple_benchmark")
    assert isinstance(model, WhippleBenchmark) and model.params == Meijaard2007Parameters()
    model2 = build_model("whipple_benchmark", {"trail_m": 0.1})
    assert model2.params.trail_m == 0.1
    assert model.dof_names == ("phi", "delta") and model.min_speed_mps() == 0.0


def test_parameter_override_gives_a_new_model():
    p2 = MODEL.params.with_overrides(trail_m=0.1)
    m2 = MODEL.with_params(p2)
    assert m2 is not MODEL and isinstance(m2, WhippleBenchmark)
    assert MODEL.params.trail_m == 0.08 and m2.params.trail_m == 0.1
    assert_allclose(MODEL.canonical[0], ref.M, rtol=1e-12)  # the original is untouched
    assert not np.allclose(m2.canonical[0], MODEL.canonical[0])
    assert not np.allclose(eigenvalues(m2, [5.0]), eigenvalues(MODEL, [5.0]))
    with pytest.raises(ValueError, match="trail_m"):
        MODEL.params.with_overrides(trail_m=float("nan"))


def test_canonical_arrays_are_read_only():
    with pytest.raises(ValueError):
        MODEL.canonical[0][0, 0] = 1.0


@pytest.mark.parametrize("call, arg", [
    (lambda m: m.second_order([1.0, -1.0]), r"speeds_mps\[1\]"),
    (lambda m: m.state_matrices([-0.1]), r"speeds_mps\[0\]"),
    (lambda m: m.linearize(-2.0), "speed_mps"),
    (lambda m: m.second_order([float("nan")]), r"speeds_mps\[0\]"),
])
def test_bad_speed_raises_naming_the_argument(call, arg):
    with pytest.raises(SpeedError, match=arg):
        call(MODEL)
    assert issubclass(SpeedError, ValueError)


def test_linearize_exposes_the_second_order_form():
    lin = MODEL.linearize(4.0)
    assert lin.state_names == ("phi", "delta", "phi_dot", "delta_dot")
    assert lin.input_names == ("steer_torque",) and lin.dof_names == ("phi", "delta")
    assert_allclose(lin.C, 4.0 * np.array(ref.C1), rtol=1e-12, atol=0)
    assert_allclose(lin.K, G * np.array(ref.K0) + 16.0 * np.array(ref.K2), rtol=1e-12, atol=0)
    assert_allclose(lin.B[:, 0], np.linalg.solve(np.array(ref.M), [0.0, 1.0]) @ np.eye(2, 4, 2), rtol=1e-12)


def test_yaw_rate_and_lateral_velocity_outputs():
    # psi_dot = (v delta + c delta_dot) cos(lambda) / w (linearised rear-frame kinematics,
    # Meijaard's signs); lateral velocity of the ground point below the mass centre = xT psi_dot.
    t1 = ref.TABLE1
    v = 5.0
    names, units, Cy = MODEL.output_matrix(v)
    assert names == ("steer_angle", "roll_angle", "yaw_rate", "lateral_velocity")
    assert units == ("rad", "rad", "rad/s", "m/s")
    k = math.cos(t1["lambda"]) / t1["w"]
    assert_allclose(Cy[0], [0, 1, 0, 0], rtol=0, atol=0)
    assert_allclose(Cy[1], [1, 0, 0, 0], rtol=0, atol=0)
    assert_allclose(Cy[2], [0, v * k, 0, t1["c"] * k], rtol=1e-15, atol=0)
    mT = t1["mR"] + t1["mB"] + t1["mH"] + t1["mF"]
    xT = (t1["xB"] * t1["mB"] + t1["xH"] * t1["mH"] + t1["w"] * t1["mF"]) / mT  # (A2)
    assert_allclose(Cy[3], xT * Cy[2], rtol=1e-15, atol=0)
    # Steady turn with steer delta: radius w / (delta cos lambda) (Ackermann with the effective steer angle).
    delta = 0.01
    assert v / (Cy[2] @ [0.0, delta, 0.0, 0.0]) == pytest.approx(t1["w"] / (delta * math.cos(t1["lambda"])), rel=1e-14)


def test_docstring_examples():
    result = doctest.testmod(whipple_module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 4 and result.failed == 0


# -- properties ------------------------------------------------------------------------------------------

_LENGTH_FIELDS = ("wheelbase_m", "trail_m", "rear_wheel_radius_m", "front_wheel_radius_m", "rear_body_cm_x_m",
                  "rear_body_cm_z_m", "front_frame_cm_x_m", "front_frame_cm_z_m")
_INERTIA_FIELDS = tuple(n for n in Meijaard2007Parameters.model_fields if n.endswith("_kgm2"))
_MASS_FIELDS = tuple(n for n in Meijaard2007Parameters.model_fields if n.endswith("_kg"))


@settings(max_examples=25, deadline=None)
@given(k=st.floats(0.05, 20.0), v=st.floats(0.0, 10.0))
def test_mass_scaling_leaves_the_eigenvalues_unchanged(k, v):
    p = MODEL.params
    scaled = p.with_overrides({n: getattr(p, n) * k for n in _MASS_FIELDS + _INERTIA_FIELDS})
    for a, b in zip(canonical_matrices(scaled), MODEL.canonical):
        assert_allclose(a, k * b, rtol=1e-12, atol=1e-12 * k)
    got, want = match(eigenvalues(WhippleBenchmark(scaled), [v])[0], eigenvalues(MODEL, [v])[0])
    assert_allclose(got, want, rtol=1e-9, atol=1e-9)


@settings(max_examples=25, deadline=None)
@given(L=st.floats(0.2, 5.0), v=st.floats(0.0, 10.0))
def test_froude_scaling(L, v):
    # Lengths x L, inertias x L^2: eigenvalues at speed v sqrt(L) are those at v divided by sqrt(L).
    p = MODEL.params
    changes = {n: getattr(p, n) * L for n in _LENGTH_FIELDS}
    changes.update({n: getattr(p, n) * L * L for n in _INERTIA_FIELDS})
    big = WhippleBenchmark(p.with_overrides(changes))
    got, want = match(eigenvalues(big, [v * math.sqrt(L)])[0], eigenvalues(MODEL, [v])[0] / math.sqrt(L))
    assert_allclose(got, want, rtol=1e-8, atol=1e-8)


@settings(max_examples=25, deadline=None)
@given(trail=st.floats(-0.1, 0.3), tilt=st.floats(0.0, 1.2), xB=st.floats(0.0, 1.0), zH=st.floats(-1.2, -0.2))
def test_symmetry_of_mass_and_gravity_stiffness(trail, tilt, xB, zH):
    p = MODEL.params.with_overrides(trail_m=trail, steer_axis_tilt_rad=tilt, rear_body_cm_x_m=xB,
                                    front_frame_cm_z_m=zH)
    M, C1, K0, K2 = canonical_matrices(p)
    assert_allclose(M, M.T, rtol=0, atol=0)
    assert_allclose(K0, K0.T, rtol=0, atol=0)
    assert K2[0, 0] == 0.0 and K2[1, 0] == 0.0 and C1[0, 0] == 0.0
    assert np.all(np.linalg.eigvalsh(M) > 0)  # kinetic energy is positive definite
