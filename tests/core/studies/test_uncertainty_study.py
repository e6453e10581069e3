"""Uncertainty studies on the equivalent model: sampling, outputs, quantiles and indices."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from ttw_core.models import build_model
from ttw_core.params.presets import get_preset
from ttw_core.stability import eigen_sweep
from ttw_core.studies.parameters import Distribution
from ttw_core.studies.uncertainty import uncertainty_study

V = np.arange(25.0, 121.0, 5.0) / 3.6


@pytest.fixture(scope="module")
def model():
    p = get_preset("ttw_ct29")
    return build_model(p.model, p.params)


def test_one_input_explains_everything_and_samples_are_its_distribution(model):
    """Only the steering damping varies: every output's first-order index of it is ~1,
    and the 65 km/h wobble real part of each sample equals a direct sweep of that vehicle."""
    d = Distribution("steer_damping_Nms_per_rad", "uniform", low=12.0, high=22.0)
    st = uncertainty_study(model, [d], 32, V, ("weave", "wobble"), damping_speeds_mps=[65 / 3.6],
                           sampling="lhs", seed=2)
    assert st.n_invalid == 0 and st.inputs.shape == (32, 1) and st.eigen_analyses == 32 * st.speeds_mps.size
    x = st.inputs[:, 0]
    assert x.min() >= 12.0 and x.max() <= 22.0
    assert np.histogram(x, bins=8, range=(12, 22))[0].tolist() == [4] * 8      # Latin hypercube strata
    s = {o.spec.key: o for o in st.summaries}
    wob = s["real_part:wobble@18.0556"]
    for k in (0, 7):
        m = model.with_params(model.params.with_overrides(steer_damping_Nms_per_rad=float(x[k])))
        mode = eigen_sweep(m, st.speeds_mps, critical_speeds=False).mode("wobble")
        j = int(np.argmin(np.abs(st.speeds_mps - 65 / 3.6)))
        col = [o.spec.key for o in st.summaries].index("real_part:wobble@18.0556")
        assert_allclose(st.outputs[k, col], mode.eigenvalues[j].real, rtol=0, atol=1e-9)
    assert wob.first_order[0] > 0.95
    q = [v for _, v in wob.quantiles]
    assert q == sorted(q) and wob.histogram_counts.sum() == 32
    # more damping, more wobble decay: the sample's sd is the spread of a monotone function of x
    assert wob.sd > 0 and s["critical_speed:wobble:destabilising"].n_defined == 0


def test_sobol_design_indices_rank_the_inputs(model):
    """Trail 29 +- 3 mm and damping 17 +- 5 Nms/rad (the preset's uncertainties): the wobble
    real part at 65 km/h depends mostly on the damping; the indices (Saltelli 2010) and total
    effects (Jansen) are in [-0.1, 1.1] and first <= total + noise."""
    ds = [Distribution("castor_trail_m", "truncated_normal", mean=0.029, sd=0.003, low=0.02, high=0.038),
          Distribution("steer_damping_Nms_per_rad", "truncated_normal", mean=17.0, sd=5.0, low=2.0, high=32.0)]
    st = uncertainty_study(model, ds, 64, V, ("wobble",), damping_speeds_mps=[65 / 3.6], sampling="sobol", seed=1)
    assert st.n_evaluations == 64 * 4 and st.inputs.shape == (128, 2)
    wob = {o.spec.key: o for o in st.summaries}["real_part:wobble@18.0556"]
    assert wob.first_order[1] > 0.7 and wob.first_order[0] < 0.3
    assert np.all(wob.total_order >= wob.first_order - 0.1)
    assert "Saltelli" in st.sensitivity_estimator


def test_invalid_samples_are_counted_with_their_reason(model):
    """Roll inertia about the ground and G's height together can make the central inertia
    impossible (Jx - m h^2 < 0): such samples are reported, not dropped silently."""
    ds = [Distribution("Jx_kgm2", "uniform", low=90.0, high=130.0),
          Distribution("h_m", "uniform", low=0.55, high=0.65)]
    st = uncertainty_study(model, ds, 64, V, ("weave",), sampling="lhs", seed=0)
    assert 0 < st.n_invalid < 64
    assert all("Jx_kgm2/Jy_kgm2/Jz_kgm2/Jxz_kgm2" in e for _, e in st.errors)
    out = {o.spec.key: o for o in st.summaries}["max_real_part:weave"]
    assert out.n_defined == 64 - st.n_invalid


def test_batched_and_tracked_methods_give_the_same_study(model):
    ds = [Distribution("Jp1_kgm2", "normal", mean=0.95, sd=0.095)]
    a = uncertainty_study(model, ds, 16, V, ("weave", "wobble"), sampling="lhs", seed=3, method="batched")
    b = uncertainty_study(model, ds, 16, V, ("weave", "wobble"), sampling="lhs", seed=3, method="tracked")
    assert_allclose(a.outputs, b.outputs, rtol=0, atol=1e-8)


def test_bad_requests_name_the_field(model):
    d = Distribution("castor_trail_m", "uniform", low=0.02, high=0.04)
    with pytest.raises(ValueError, match="n_samples: the Sobol' design needs a power of two"):
        uncertainty_study(model, [d], 100, V, ("weave",), sampling="sobol")
    with pytest.raises(ValueError, match="damping_speeds_mps\\[0\\]"):
        uncertainty_study(model, [d], 16, V, ("weave",), damping_speeds_mps=[50.0], sampling="lhs")
    with pytest.raises(ValueError, match="sampling: unknown design 'grid'"):
        uncertainty_study(model, [d], 16, V, ("weave",), sampling="grid")    # type: ignore[arg-type]
    with pytest.raises(ValueError, match="castor_trail_m: high"):
        uncertainty_study(model, [Distribution("castor_trail_m", "uniform", low=0.02, high=0.6)], 16, V, ("weave",))
