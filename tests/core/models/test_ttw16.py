"""Checks of the 16-DOF TTW multibody model (ttw_core.models.ttw16), each able to fail.

* static equilibrium found by Newton on the nonlinear equations *without* the preloads the
  model computes: the tyre loads must equal Table 1's lever rule (a, wheelbase) to 1 %;
* the analytic linearisation against central finite differences of the nonlinear right-hand side;
* weave and wobble eigenvalues against a small-amplitude free decay of the nonlinear equations
  started on the two mode shapes (scipy Radau, not the eigen solver), poles read off the steer
  samples by an ESPRIT written here;
* the lever states: locked removes the lever, actuated adds its command input;
* the labels of Fig. 13 are found for the three trails and stay on the same branch over 5-120 km/h.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from ttw_core.models.base import SpeedError
from ttw_core.models.ttw16 import TTWMultibody, static_equilibrium
from ttw_core.models.ttw16_labels import track_modes
from ttw_core.params.presets import presets_of
from ttw_core.params.ttw16 import TTW16Parameters

TTW16_PRESETS = presets_of("ttw_multibody")

FIG13 = ("weave", "wobble", "front_lateral", "front_torsion", "rear_wobble", "front_vertical_antiphase",
         "rear_vertical", "front_vertical_inphase", "capsize")


@pytest.fixture(scope="module")
def model():
    return TTWMultibody(TTW16_PRESETS["ttw16_ct29"].params)


def esprit(y: np.ndarray, dt: float, order: int) -> np.ndarray:
    """Continuous-time poles of a sum of ``order`` damped exponentials in the samples y (ESPRIT)."""
    n = y.size
    L = n // 2
    H = np.lib.stride_tricks.sliding_window_view(y, L)[: n - L + 1]
    U, _, _ = np.linalg.svd(H.T, full_matrices=False)
    Us = U[:, :order]
    Phi = np.linalg.lstsq(Us[:-1], Us[1:], rcond=None)[0]
    return np.log(np.linalg.eigvals(Phi).astype(complex)) / dt


def test_static_equilibrium_matches_table1_axle_loads(model):
    # without the preloads the model derives from the lever rule, the equations alone must share the weight
    q, Fz = static_equilibrium(model, with_preloads=False)
    p = model.params
    front, rear = p.static_axle_loads_N()            # m g b / l and m g a / l (Table 1: a = 0.75, l = 1.74)
    assert_allclose(Fz[0] + Fz[1], front, rtol=0.01)
    assert_allclose(Fz[2], rear, rtol=0.01)
    assert_allclose(Fz[0], Fz[1], rtol=1e-9)
    assert_allclose(Fz.sum(), p.total_mass_kg * p.gravity_mps2, rtol=1e-6)
    assert q["z"] < -0.005                            # the bare vehicle did sink onto its springs
    # with the preloads, straight running at q = 0 is the equilibrium
    q0, Fz0 = static_equilibrium(model, with_preloads=True)
    assert max(abs(v) for v in q0.values()) < 1e-9
    assert_allclose(Fz0, [front / 2, front / 2, rear], rtol=1e-9)


@pytest.mark.parametrize("mode", ["free", "locked", "actuated"])
def test_analytic_jacobian_matches_finite_differences(model, mode):
    # locked: the kept equations are solved with the kept block of M (the locked row carries the
    # reaction); rows of the full inverse instead were 0.27 of the largest entry off (fixed)
    model = TTWMultibody(model.params.with_overrides(tilt_lever_mode=mode))
    V = 15.0
    A = model.state_matrices([V])[0][0]
    rhs = model.nonlinear_system(V).rhs
    n = A.shape[0]
    J = np.zeros_like(A)
    u = np.zeros(len(model.input_names))
    for j in range(n):
        h = 1e-6
        e = np.zeros(n); e[j] = h
        J[:, j] = (rhs(0, e, u) - rhs(0, -e, u)) / (2 * h)
    scale = np.maximum(np.abs(A).max(axis=0), 1.0)
    err = np.abs(J - A) / scale
    assert err.max() < 1e-5, (np.unravel_index(err.argmax(), err.shape), err.max())
    # and the finite differences see a wrong entry: the steer damping changes the delta_dot column
    other = TTWMultibody(model.params.with_overrides(steer_damping_Nms_per_rad=18.0)).state_matrices([V])[0][0]
    assert (np.abs(other - A) / scale).max() > 1e-3


@pytest.mark.parametrize("duration_s, rtol, tol", [
    (0.3, 1e-8, 1e-6),                          # measured 5e-9 (weave), 1.2e-9 (wobble)
    pytest.param(0.6, 1e-10, 1e-7, marks=pytest.mark.slow),
])
def test_nonlinear_free_decay_matches_weave_and_wobble(model, duration_s, rtol, tol):
    V = 65 / 3.6
    lam, labels, _ = track_modes(model, np.array([60, 65, 70]) / 3.6)
    weave = lam[labels.index("weave")][1]
    wobble = lam[labels.index("wobble")][1]
    # start the nonlinear equations on the real parts of the two linear mode shapes, 1e-5 rad in size
    A = model.state_matrices([V])[0][0]
    ev, vec = np.linalg.eig(A)
    x0 = np.zeros(A.shape[0])
    for target in (weave, wobble):
        v = vec[:, np.argmin(np.abs(ev - target))]
        v = v / v[np.argmax(np.abs(v))]
        x0 += 1e-5 * v.real
    nl = model.nonlinear_system(V)
    dt = 2e-3
    t = np.arange(0.0, duration_s, dt)
    sol = solve_ivp(lambda tt, x: nl.rhs(tt, x, np.zeros(1)), (0, t[-1]), x0, method="Radau", t_eval=t,
                    rtol=rtol, atol=1e-15, jac=nl.jacobian(0, x0, None))
    assert sol.success
    d = sol.y[model.state_names.index("delta")]
    poles = esprit(d, dt, 4)                  # x0 = Re(v) excites exactly the two pairs
    for want in (weave, wobble):
        got = poles[np.argmin(np.abs(poles - want))]
        assert abs(got - want) < tol * abs(want), (got, want)


def test_lever_states():
    free = TTWMultibody(TTW16Parameters())
    locked = TTWMultibody(TTW16Parameters(tilt_lever_mode="locked"))
    act = TTWMultibody(TTW16Parameters(tilt_lever_mode="actuated"))
    assert "tilt_lever" in free.state_names and "tilt_lever" not in locked.state_names
    assert locked.state_matrices([20.0])[0].shape == (1, 31, 31)
    A, B = act.state_matrices([20.0])
    assert act.input_names == ("steer_torque", "tilt_lever_command") and B.shape == (1, 33, 2)
    # the command drives the lever through the actuator's position gain
    assert B[0, act.state_names.index("tilt_lever_dot"), 1] > 0
    with pytest.raises(SpeedError):
        free.state_matrices([0.0])
    with pytest.raises(ValueError):
        TTW16Parameters(tilt_lever_mode="loose")


@pytest.mark.parametrize("preset", sorted(TTW16_PRESETS))
def test_fig13_labels_found_and_continuous(preset):
    model = TTWMultibody(TTW16_PRESETS[preset].params)
    speeds = np.arange(5, 121, 1) / 3.6
    lam, labels, _ = track_modes(model, speeds)
    for lab in FIG13:
        assert labels.count(lab) == 1, (lab, labels)
    # the same branches get the same labels from the low-speed half and the high-speed half alone
    s = speeds.size
    _, lo, _ = track_modes(model, speeds, reference=np.arange(0, s // 2 + 1))
    _, hi, _ = track_modes(model, speeds, reference=np.arange(s // 2, s))
    for lab in ("weave", "wobble", "front_lateral", "front_torsion", "front_vertical_antiphase"):
        assert lo.index(lab) == labels.index(lab) == hi.index(lab), lab
    # branches are continuous: no jump of the labelled eigenvalues between neighbouring speeds
    # (above 20 km/h: below it the wobble pair turns real and re-forms, at about 13 km/h, a real
    # bifurcation, not a tracking error)
    above = speeds * 3.6 >= 20
    for lab in ("weave", "wobble", "front_lateral", "front_torsion"):
        e = lam[labels.index(lab)][above]
        jumps = np.abs(np.diff(e)) / np.maximum(np.abs(e[1:]), 1.0)
        assert jumps.max() < 0.3, (lab, jumps.max())


@pytest.mark.slow
def test_generated_module_is_reproducible():
    """``python tools/derive_ttw16.py --check`` re-derives (210 s of CPU, 260 s on the loaded machine, 2026-12-15)
    and compares."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[3]
    run = subprocess.run([sys.executable, "tools/derive_ttw16.py", "--check"], cwd=root, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-2000:]


def test_generator_reproduces_the_bicycle_part_of_the_committed_module():
    """The smaller version of the regeneration check above (about 8 s instead of about 4 minutes): the Meijaard
    bicycle, assembled by tools/derive_ttw16.py from the same building blocks as the TTW (rigid bodies, the
    rolling wheel with its round tyre and tyre axes, the rear-body frames), derived by the same Kane pass and
    linearisation and emitted by the same code, equals the committed module's header and bicycle part."""
    import importlib.util
    from pathlib import Path

    pytest.importorskip("sympy")
    root = Path(__file__).resolve().parents[3]
    spec = importlib.util.spec_from_file_location("derive_ttw16", root / "tools" / "derive_ttw16.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    head, bicycle = tool.emit({"bicycle": tool.derive(tool.build_bicycle())}).split("BICYCLE_INFO", 1)
    committed = tool.TARGET.read_text()
    assert committed.startswith(head) and "TTW_INFO" in committed
    assert committed.endswith("BICYCLE_INFO" + bicycle)


#: Grids of the speed sweep (km/h): the labels must not depend on them (issue 15)
GRIDS_KMH = {"0.5": np.arange(5.0, 120.01, 0.5), "1": np.arange(5.0, 120.01, 1.0),
             "2.5": np.arange(5.0, 120.01, 2.5), "5": np.arange(5.0, 120.01, 5.0),
             "irregular": np.unique(np.concatenate([np.arange(5.0, 120.01, 5.0),
                                                    np.random.default_rng(1).uniform(5.0, 120.0, 60)]))}
COMMON_KMH = np.arange(5.0, 120.01, 5.0)


def _labelled(preset, grid):
    from ttw_core.stability import eigen_sweep

    sp = GRIDS_KMH[grid]
    sweep = eigen_sweep(TTWMultibody(TTW16_PRESETS[preset].params), sp / 3.6)
    at = [int(np.argmin(np.abs(sp - c))) for c in COMMON_KMH]
    out = {}
    for lab in FIG13:
        e = np.asarray(sweep.mode(lab).eigenvalues)[at]
        out[lab] = e.real + 1j * np.abs(e.imag)
    return out


@pytest.mark.parametrize("preset", sorted(TTW16_PRESETS))
def test_fig13_labels_do_not_depend_on_the_speed_grid(preset):
    """eigen_sweep (the service's path) on five grids over 5-120 km/h: every Fig. 13 label sits on
    the same eigenvalue at the common speeds 5, 10, ..., 120 km/h on every grid, the 15 mm set's
    low-speed wobble (two real roots below about 14 km/h) included."""
    ref = _labelled(preset, "1")
    for grid in GRIDS_KMH:
        got = _labelled(preset, grid)
        for lab in FIG13:
            assert_allclose(got[lab], ref[lab], rtol=1e-8, atol=1e-8, err_msg=f"{preset} {grid} {lab}")


def test_low_speed_wobble_of_the_15mm_set_on_coarse_grids():
    ref, got = _labelled("ttw16_ct15", "1"), _labelled("ttw16_ct15", "5")
    assert_allclose(got["wobble"][:2], ref["wobble"][:2], rtol=1e-8)
