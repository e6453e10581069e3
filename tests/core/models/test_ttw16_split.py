"""The linear-split integrator of the nonlinear path (``ttw_core.simulation.nonlinear.simulate_split``)
on the 16-DOF multibody model: the stiff linear part exactly, the nonlinear remainder on an adaptive
coarse step. Reference: the same equations by LSODA at rtol 1e-9 (a different integrator;
DOP853 cannot run them: the lever root near -9e5 1/s limits an explicit step to ~4 us)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ttw_core.models import build_model
from ttw_core.params.presets import get_preset
from ttw_core.simulation import HalfSinePulse, simulate
from ttw_core.simulation.nonlinear import simulate_nonlinear, simulate_split


def _model(preset="ttw16_ct29", **overrides):
    p = get_preset(preset)
    return build_model(p.model, p.params.with_overrides(overrides) if overrides else p.params)


def _pulse_samples(t, peak, dur=0.05):
    return np.where(t <= dur, peak * np.sin(np.pi * t / dur), 0.0)


def _runs(model, speed_kmh, peak, duration_s, rtol_ref=1e-9):
    sysn = model.nonlinear_system(speed_kmh / 3.6)
    n = len(sysn.state_names)
    t = np.arange(int(round(duration_s * 1000)) + 1) / 1000.0
    u = _pulse_samples(t, peak)
    kw = dict(hold="foh", input_index=0, roll_index=sysn.state_names.index("phi"), roll_limit_rad=1.0)
    plain = dataclasses.replace(sysn, linear_split=None)
    ref = simulate_nonlinear(plain, t, u, np.zeros(n), rtol=rtol_ref, atol=1e-12, roll_fn=None, **kw)
    A, B = sysn.linear_split
    split = simulate_split(sysn, A, B, t, u, np.zeros(n), rtol=1e-6, atol=1e-9, **kw)
    return sysn, t, ref, split


@pytest.mark.parametrize("mode", ["free", "locked"])
def test_split_integrator_agrees_with_lsoda_where_the_tyres_saturate(mode):
    """150 N m: the outputs (delta, phi, lever) leave the linear model by about 1 % of their peaks,
    and the split run agrees with the tight LSODA run to 1e-5 of the peaks, every state to 1e-3."""
    model = _model(tilt_lever_mode=mode)
    sysn, t, ref, split = _runs(model, 65, 150.0, 0.4)
    assert split is not None and split.kind is None and split.n_samples == ref.n_samples == t.size
    names = sysn.state_names
    outs = [names.index(o) for o in ("delta", "phi", "tilt_lever") if o in names]
    peak = np.abs(ref.x).max(axis=1)
    err = np.abs(split.x - ref.x).max(axis=1) / np.maximum(peak, 1e-300)
    lin = simulate(model, 65 / 3.6, HalfSinePulse(150.0, 0.05), duration_s=0.4, method="linear")
    nonlinear_effect = np.array([np.abs(ref.x[i] - lin.states[names[i]]).max() / peak[i] for i in outs])
    assert np.all(nonlinear_effect > 2e-3), nonlinear_effect
    assert np.all(err[outs] < 1e-5), err[outs]
    assert np.all(err[outs] < 0.01 * nonlinear_effect)
    assert err.max() < 1e-3, (err.max(), names[int(np.argmax(err))])


def test_split_integrator_stops_at_capsize_where_lsoda_does():
    """10 km/h, where the capsize root is fast: a 60 N m hit tips the vehicle over within 2 s;
    both integrators stop at |roll| = 1 rad within 2 ms of each other."""
    sysn, t, ref, split = _runs(_model(), 10, 60.0, 2.0, rtol_ref=1e-8)
    assert ref.kind == "capsize" and split.kind == "capsize", (ref.kind, split.kind)
    assert split.stop_time_s == pytest.approx(ref.stop_time_s, abs=2e-3)
    i = sysn.state_names.index("phi")
    assert abs(split.x[i, split.n_samples - 1]) <= 1.0 < abs(split.x[i, split.n_samples - 1]) + 0.05


def test_simulate_uses_the_split_integrator_for_the_multibody_model():
    """Through ``simulate``: the default nonlinear path of ttw_multibody equals the split run at
    ``simulate``'s default rtol (None: :data:`SPLIT_RTOL`; a number: that rtol)."""
    import inspect

    model = _model()
    res = simulate(model, 65 / 3.6, HalfSinePulse(20.0, 0.05), duration_s=0.3, method="nonlinear")
    sysn = model.nonlinear_system(65 / 3.6)
    rtol = inspect.signature(simulate).parameters["rtol"].default
    run = simulate_nonlinear(sysn, res.time_s, res.steer_torque_Nm, np.zeros(len(sysn.state_names)), hold="foh",
                             input_index=0, roll_index=sysn.state_names.index("phi"), roll_fn=None,
                             roll_limit_rad=1.0, rtol=rtol, atol=1e-9)
    A, B = sysn.linear_split
    split = simulate_split(sysn, A, B, res.time_s, res.steer_torque_Nm, np.zeros(len(sysn.state_names)),
                           hold="foh", input_index=0, roll_index=sysn.state_names.index("phi"), roll_limit_rad=1.0,
                           rtol=1e-4 if rtol is None else rtol, atol=1e-9)
    i = sysn.state_names.index("delta")
    np.testing.assert_allclose(res.states["delta"], run.x[i], rtol=0, atol=1e-14)
    np.testing.assert_allclose(res.states["delta"], split.x[i], rtol=0, atol=1e-14)


def test_split_integrator_is_third_order():
    """Fixed coarse steps (tolerances that never reject) of 16, 8 and 4 samples, 150 N m at 65 km/h
    over 0.6 s: each halving divides the steering and roll errors against LSODA at rtol 1e-11 by about
    2^3 (quadratic remainder; a linear one, the integrator before, gives 2^2)."""
    model = _model()
    sysn = model.nonlinear_system(65 / 3.6)
    n = len(sysn.state_names)
    t = np.arange(601) / 1000.0
    u = _pulse_samples(t, 150.0)
    kw = dict(hold="foh", input_index=0, roll_index=sysn.state_names.index("phi"), roll_limit_rad=1.0)
    ref = simulate_nonlinear(dataclasses.replace(sysn, linear_split=None), t, u, np.zeros(n), rtol=1e-11,
                             atol=1e-13, roll_fn=None, **kw)
    idx = [sysn.state_names.index(o) for o in ("delta", "phi")]
    peak = np.abs(ref.x[idx]).max(axis=1)
    A, B = sysn.linear_split
    errs = []
    for K in (16, 8, 4):
        run = simulate_split(sysn, A, B, t, u, np.zeros(n), rtol=1e3, atol=1e3, max_coarse_samples=K,
                             first_coarse_samples=K, **kw)
        assert run.n_samples == t.size
        errs.append(np.abs(run.x[idx] - ref.x[idx]).max(axis=1) / peak)
    ratios = np.array([errs[0] / errs[1], errs[1] / errs[2]])
    assert np.all(errs[-1] > 1e-7), errs                 # well above the reference's own error
    assert np.all((ratios > 5.5) & (ratios < 16)), ratios


def test_default_tolerance_meets_its_accuracy_with_few_right_hand_sides():
    """rtol None (``simulate``'s default path for ttw_multibody): :data:`SPLIT_RTOL`. 20 N m pulse at
    65 km/h over 2 s against LSODA at rtol 1e-10: the outputs within 1e-5 of their peaks (over 10 s
    against Radau at rtol 1e-10 the split run is within 5e-7, LSODA at its default rtol 1e-6 within
    2e-6), and at most 450 right-hand sides (measured: 401 in these 2 s, 599 in the 10 s of
    bench/bench_simulation.py; the second-order integrator before it needed 769 there at rtol 1e-4
    and 2130 at 1e-6)."""
    from ttw_core.simulation.nonlinear import SPLIT_RTOL

    model = _model()
    sysn = model.nonlinear_system(65 / 3.6)
    n = len(sysn.state_names)
    t = np.arange(2001) / 1000.0
    u = _pulse_samples(t, 20.0)
    kw = dict(hold="foh", input_index=0, roll_index=sysn.state_names.index("phi"), roll_limit_rad=1.0,
              roll_fn=None)
    calls = [0]

    def counted(tt, x, w):
        calls[0] += 1
        return sysn.rhs(tt, x, w)

    run = simulate_nonlinear(dataclasses.replace(sysn, rhs=counted), t, u, np.zeros(n), rtol=None, atol=1e-9, **kw)
    explicit = simulate_nonlinear(sysn, t, u, np.zeros(n), rtol=SPLIT_RTOL, atol=1e-9, **kw)
    np.testing.assert_array_equal(run.x, explicit.x)
    ref = simulate_nonlinear(dataclasses.replace(sysn, linear_split=None), t, u, np.zeros(n), rtol=1e-10,
                             atol=1e-13, **kw)
    idx = [sysn.state_names.index(o) for o in ("delta", "phi", "tilt_lever", "psi_dot", "y_dot")]
    err = np.abs(run.x[idx] - ref.x[idx]).max(axis=1) / np.abs(ref.x[idx]).max(axis=1)
    assert np.all(err < 1e-5), err
    assert calls[0] <= 450, calls[0]


@pytest.mark.parametrize("variant", ["ttw", "bicycle"])
def test_joint_generated_terms_equal_the_separate_functions(variant):
    """``<variant>_rhs_terms`` (one CSE pass, constants hoisted) against the four separate generated
    functions, at random states far from straight running: equal to 1e-12 of each term's size."""
    from ttw_core.models import _ttw16_generated as gen

    info = getattr(gen, f"{variant.upper()}_INFO")
    rng = np.random.default_rng(7)
    p = (0.5 + rng.random(len(info["params"]))).tolist()
    c = getattr(gen, f"{variant}_constants")(p)
    for _ in range(5):
        q = rng.uniform(-0.3, 0.3, len(info["q_names"])).tolist()
        u = rng.uniform(-2.0, 2.0, len(info["u_names"])).tolist()
        joint = getattr(gen, f"{variant}_rhs_terms")(q, u, p, c)
        sep = (getattr(gen, f"{variant}_mass_matrix")(q, p), getattr(gen, f"{variant}_forcing")(q, u, p)[:, 0],
               getattr(gen, f"{variant}_load_map")(q, p), getattr(gen, f"{variant}_tyre_kinematics")(q, u, p)[:, 0])
        for a, b in zip(joint, sep):
            a, b = np.asarray(a, float), np.asarray(b, float)
            assert a.shape == b.shape
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * np.abs(b).max())


@pytest.mark.parametrize("saturating", [True, False])
@pytest.mark.parametrize("mode", ["free", "locked"])
def test_scalar_tyres_equal_the_array_tyre_model(saturating, mode):
    """The right-hand side's tyres in Python floats against :meth:`MultibodySystem.tyre_loads` (numpy),
    for slips and cambers up to the saturated range, lifted wheels (Fz clipped at 0) included."""
    S = _model(tilt_lever_mode=mode).system
    V = 65 / 3.6
    loads = S._scalar_tyres(V, saturating)
    rng = np.random.default_rng(3)
    for _ in range(20):
        kin = rng.normal(size=6 * S.nw) * np.tile([0.3, 0.01, 0.2, 3.0, 0.5, 1.0], S.nw)
        kin[5::6] += V
        kin[1::6] += S.tyres.crown_radius_m + rng.uniform(-1.5, 0.5, S.nw) * S.tyres.pen0_m
        abar = rng.uniform(-0.3, 0.3, S.lagged.size)
        L, alpha = loads(kin.tolist(), abar.tolist())
        L_ref, alpha_ref = S.tyre_loads(kin, abar, V, saturating)
        np.testing.assert_allclose(L, L_ref, rtol=1e-13, atol=1e-9)
        np.testing.assert_allclose(alpha, alpha_ref, rtol=1e-13, atol=1e-15)


def _compiled_against_interpreted(variant):
    from ttw_core.models import _ttw16_generated as gen
    from ttw_core.models.ttw16_assembly import compiled_rhs_terms

    info = getattr(gen, f"{variant.upper()}_INFO")
    fast = compiled_rhs_terms(variant, force=True)
    assert fast is not None
    rng = np.random.default_rng(11)
    p = (0.5 + rng.random(len(info["params"]))).tolist()
    c = getattr(gen, f"{variant}_constants")(p)
    for _ in range(5):
        q = rng.uniform(-0.3, 0.3, len(info["q_names"])).tolist()
        u = rng.uniform(-2.0, 2.0, len(info["u_names"])).tolist()
        for a, b in zip(fast(q, u, p, c), getattr(gen, f"{variant}_rhs_terms")(q, u, p, c)):
            a, b = np.asarray(a, float), np.asarray(b, float)
            assert a.shape == b.shape
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * np.abs(b).max())


def test_numba_compiled_terms_equal_the_interpreted_ones_bicycle():
    """The optional numba path (``TTW_NUMBA=1``) on the bicycle's terms (compiles in seconds)."""
    pytest.importorskip("numba")
    _compiled_against_interpreted("bicycle")


@pytest.mark.slow
def test_numba_compiled_multibody_run_equals_the_interpreted_one(monkeypatch):
    """``TTW_NUMBA=1``: the TTW terms (compiling them costs ~13 s of CPU once per numba cache) equal to
    1e-12, and a 0.5 s split run at 150 N m on fixed coarse steps of 4 samples (no step decisions that
    a rounding difference could flip) to 1e-10 of each state's peak. (With the adaptive step the two
    paths may choose different steps and then differ by the integrator's error, ~5e-8 here.)"""
    pytest.importorskip("numba")
    _compiled_against_interpreted("ttw")
    t = np.arange(501) / 1000.0
    u = _pulse_samples(t, 150.0)
    runs = {}
    for flag in ("0", "1"):
        monkeypatch.setenv("TTW_NUMBA", flag)
        sysn = _model().nonlinear_system(65 / 3.6)
        A, B = sysn.linear_split
        runs[flag] = simulate_split(sysn, A, B, t, u, np.zeros(len(sysn.state_names)), hold="foh", input_index=0,
                                    roll_index=sysn.state_names.index("phi"), roll_limit_rad=1.0, rtol=1e3,
                                    atol=1e3, max_coarse_samples=4, first_coarse_samples=4).x
    peak = np.maximum(np.abs(runs["0"]).max(axis=1), 1e-300)
    assert np.all(np.abs(runs["1"] - runs["0"]).max(axis=1) <= 1e-10 * peak)
