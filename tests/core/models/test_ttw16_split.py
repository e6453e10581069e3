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
    """Through ``simulate``: the default nonlinear path of ttw_multibody equals the split run."""
    model = _model()
    res = simulate(model, 65 / 3.6, HalfSinePulse(20.0, 0.05), duration_s=0.3, method="nonlinear")
    sysn = model.nonlinear_system(65 / 3.6)
    t = res.time_s
    A, B = sysn.linear_split
    split = simulate_split(sysn, A, B, t, res.steer_torque_nm, np.zeros(len(sysn.state_names)), hold="foh",
                           input_index=0, roll_index=sysn.state_names.index("phi"), roll_limit_rad=1.0,
                           rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(res.states["delta"], split.x[sysn.state_names.index("delta")], rtol=0, atol=1e-14)
