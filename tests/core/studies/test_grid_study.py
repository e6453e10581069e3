"""Parameter grid studies: each point's summary equals a direct eigen analysis of that
vehicle, and stable bands agree with an independent count of unstable roots."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose

from ttw_core.models import build_model
from ttw_core.params.presets import get_preset
from ttw_core.studies.grid import grid_study, serial_map
from ttw_core.studies.parameters import GridAxis


@pytest.fixture(scope="module")
def study():
    p = get_preset("ttw_ct29")
    model = build_model(p.model, p.params)
    axes = (GridAxis("castor_trail_m", (0.005, 0.029, 0.06)), GridAxis("steer_damping_Nms_per_rad", (0.0, 10.0, 40.0)))
    return model, grid_study(model, axes, np.arange(20.0, 121.0, 5.0) / 3.6, ("weave", "wobble"))


def _oscillatory_worst(model, v):
    """Independent of the tracker: the largest real part of the complex roots below 15 Hz
    (weave and wobble of the equivalent model) by scipy.linalg.eigvals, speed by speed."""
    out = []
    for s in v:
        ev = scipy.linalg.eigvals(model.linearize(s).A)
        osc = ev[(np.abs(ev.imag) > 1e-6) & (np.abs(ev.imag) < 2 * np.pi * 15)]
        out.append(osc.real.max())
    return np.array(out)


def test_shape_and_point_values(study):
    model, g = study
    assert g.shape == (3, 3) and g.max_real_part_per_s.shape == (3, 3, 2)
    assert g.point_values(5) == (0.029, 40.0)
    # zero damping: the wobble is unstable at every trail (README: cdelta = 17 damps it heavily)
    assert np.all(g.max_real_part_per_s[:, 0, 1] > 0)
    assert not g.all_stable[:, 0].any()


def test_points_match_a_direct_sweep(study):
    model, g = study
    from ttw_core.stability import eigen_sweep
    for flat in (0, 4, 8):
        tr, c = g.point_values(flat)
        m = model.with_params(model.params.with_overrides(castor_trail_m=tr, steer_damping_Nms_per_rad=c))
        sweep = eigen_sweep(m, g.speeds_mps)
        for i, lab in enumerate(g.labels):
            mode = sweep.mode(lab)
            sig = np.maximum(mode.eigenvalues.real, mode.partner.real)
            assert_allclose(g.max_real_part_per_s.reshape(-1, 2)[flat, i], sig.max(), rtol=0, atol=1e-12)


def test_stable_bands_against_the_sign_of_the_roots(study):
    """Inside each reported band the oscillatory roots (weave, wobble) have Re < 0 on a fine
    independent scan, and outside every band (0.05 m/s away from its edges) one has Re > 0."""
    model, g = study
    fine = np.linspace(g.speeds_mps[0], g.speeds_mps[-1], 121)
    for flat, p in enumerate(g.points):
        tr, c = g.point_values(flat)
        m = model.with_params(model.params.with_overrides(castor_trail_m=tr, steer_damping_Nms_per_rad=c))
        worst = _oscillatory_worst(m, fine)
        inside = np.zeros(fine.size, bool)
        near = np.zeros(fine.size, bool)
        for lo, hi in p.stable_bands_mps:
            inside |= (fine > lo) & (fine < hi)
            near |= (np.abs(fine - lo) < 0.05) | (np.abs(fine - hi) < 0.05)
        assert np.all(worst[inside & ~near] < 0), (flat, p.stable_bands_mps)
        assert np.all(worst[~inside & ~near] > 0), (flat, p.stable_bands_mps)


def test_invalid_points_are_reported_not_dropped():
    p = get_preset("ttw_ct29")
    model = build_model(p.model, p.params)
    g = grid_study(model, (GridAxis("h_m", (0.587, 0.65)),), np.arange(20.0, 61.0, 10.0) / 3.6, ("weave",),
                   map_chunks=serial_map, chunk_points=1)
    assert g.points[0].error is None and np.isfinite(g.max_real_part_per_s[0, 0])
    assert "inertia tensor" in g.points[1].error and np.isnan(g.max_real_part_per_s[1, 0])


def test_bad_requests_name_the_field():
    p = get_preset("ttw_ct29")
    model = build_model(p.model, p.params)
    v = np.arange(20.0, 61.0, 10.0) / 3.6
    with pytest.raises(ValueError, match="modes\\[1\\]: no mode 'wibble'"):
        grid_study(model, (GridAxis("castor_trail_m", (0.02, 0.03)),), v, ("weave", "wibble"))
    with pytest.raises(ValueError, match="castor_trail_mm"):
        grid_study(model, (GridAxis("castor_trail_mm", (20.0, 30.0)),), v, ("weave",))
    with pytest.raises(ValueError, match="speeds_mps"):
        grid_study(model, (GridAxis("castor_trail_m", (0.02, 0.03)),), [1.0, 2.0], ("weave",))


def test_whipple_benchmark_stable_band_is_meijaards():
    """Reference: Meijaard, Papadopoulos, Ruina & Schwab 2007 (Proc. R. Soc. A 463), benchmark bicycle:
    weave speed 4.29238 m/s, capsize speed 6.02426 m/s, self-stable between them. The grid point at
    the benchmark trail (0.08 m) must give that band; a longer trail moves both up."""
    p = get_preset("meijaard2007_benchmark")
    model = build_model(p.model, p.params)
    g = grid_study(model, (GridAxis("trail_m", (0.06, 0.08, 0.10)),), np.linspace(1.0, 10.0, 19), ("weave", "capsize"))
    (band,) = g.points[1].stable_bands_mps
    assert_allclose(band, (4.29238, 6.02426), atol=1e-5)
    lows = [p.stable_bands_mps[0][0] for p in g.points]
    highs = [p.stable_bands_mps[0][1] for p in g.points]
    assert lows == sorted(lows) and highs == sorted(highs)
