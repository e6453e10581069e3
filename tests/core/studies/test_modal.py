"""The batched eigen path with labels carried over from a reference sweep agrees with one
tracked eigen_sweep per parameter set (ttw_core.stability: eigenvector tracking, its own labels).
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from ttw_core.models import build_model
from ttw_core.params.presets import get_preset
from ttw_core.stability import eigen_sweep
from ttw_core.studies.grid import build_point_model
from ttw_core.studies.modal import Crossing, batched_curves, stable_bands, tracked_curves
from ttw_core.studies.parameters import declared_distributions
from ttw_core.studies.uncertainty import _to_values

import scipy.stats.qmc

LABELS = ("weave", "wobble", "capsize")


@pytest.fixture(scope="module")
def ttw29():
    p = get_preset("ttw_ct29")
    return build_model(p.model, p.params)


def _sampled_models(model, n, seed, speeds):
    dists = declared_distributions(model.params, cut_sigmas=2.0)
    u = scipy.stats.qmc.LatinHypercube(len(dists), seed=seed).random(n)
    values = _to_values(u, [d.frozen() for d in dists])
    return [build_point_model(model, [d.name for d in dists], row, speeds)[0] for row in values]


def test_batched_equals_tracked_on_sampled_sets(ttw29):
    """All twelve declared uncertainties at once (2 sd), 25-120 km/h: same roots, same labels."""
    v = np.arange(25.0, 121.0, 2.5) / 3.6
    models = _sampled_models(ttw29, 24, seed=4, speeds=v)
    assert sum(m is not None for m in models) >= 12
    ref = eigen_sweep(ttw29, v, critical_speeds=False)
    b = batched_curves(models, v, LABELS, ref)
    t = tracked_curves(models, v, LABELS)
    ok = [k for k, m in enumerate(models) if m is not None]
    assert np.all(np.isnan(b.real_part_per_s[[k for k in range(len(models)) if k not in ok]]))
    osc = [0, 1]                                     # weave, wobble: the same root at every speed
    assert_allclose(b.real_part_per_s[ok][:, osc], t.real_part_per_s[ok][:, osc], rtol=0, atol=1e-9)
    assert_allclose(b.damping_ratio[ok][:, osc], t.damping_ratio[ok][:, osc], rtol=0, atol=1e-9)
    assert_allclose(b.frequency_hz[ok][:, osc], t.frequency_hz[ok][:, osc], rtol=0, atol=1e-9)
    # capsize: a real root; where a sample's weave has split into two real roots next to it (the
    # lowest speeds), the per-speed match may take the other real root. Measured: 1 of 741 entries
    # (this seed), at 25 km/h. Bound it, and require agreement wherever the roots are apart.
    diff = np.abs(b.real_part_per_s[ok][:, 2] - t.real_part_per_s[ok][:, 2]) > 1e-9
    assert diff.mean() <= 0.01
    assert not diff[:, v * 3.6 >= 40.0].any()


def test_batched_critical_speeds_match_the_tracked_ones():
    """The weave of ttw_ct46 turns stable at 20.46 km/h and its capsize unstable at 37.70 km/h
    (README); the batched crossings, refined inside a 2.5 km/h bracket, agree with the
    tracked sweep's (solved to 1e-11 m/s) for sets around it."""
    p = get_preset("ttw_ct46")
    model = build_model(p.model, p.params)
    v = np.arange(17.5, 60.0, 2.5) / 3.6
    variants = [model.with_params(p.params.with_overrides(steer_damping_Nms_per_rad=c, castor_trail_m=t))
                for c, t in ((17.0, 0.046), (15.0, 0.045), (20.0, 0.047), (17.0, 0.044))]
    ref = eigen_sweep(model, v, critical_speeds=False)
    b = batched_curves(variants, v, ("weave", "capsize"), ref)
    t = tracked_curves(variants, v, ("weave", "capsize"))
    for kb, kt in zip(b.crossings, t.crossings):
        # the tracked sweep reports a crossing of a pair held by two labels (weave and capsize at
        # low speed) under both; the batched path under the label whose largest real part crosses
        assert {(c.label, c.direction) for c in kb} <= {(c.label, c.direction) for c in kt}
        assert len({round(c.speed_mps, 6) for c in kb}) == len({round(c.speed_mps, 6) for c in kt})
        assert {"weave", "capsize"} <= {c.label for c in kb}
        for c in kb:
            match = min((x for x in kt if x.label == c.label), key=lambda x: abs(x.speed_mps - c.speed_mps))
            assert abs(c.speed_mps - match.speed_mps) * 3.6 < 1e-3      # km/h
    assert abs(b.crossings[0][0].speed_mps * 3.6 - 20.46) < 0.01


def test_stable_bands_edges_are_the_crossings():
    v = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    sig = np.array([[1.0, -1.0, -1.0, -1.0, 1.0], [-1.0, -1.0, -1.0, 1.0, 1.0]])
    cross = (Crossing("a", 1.3, "stabilising"), Crossing("b", 3.7, "destabilising"),
             Crossing("a", 4.6, "destabilising"))
    assert stable_bands(v, sig, cross, ("a", "b")) == ((1.3, 3.7),)
    assert stable_bands(v, sig[1:], (), ("b",)) == ((1.0, 3.5),)        # interpolated, starts at the grid end
    assert stable_bands(v, np.full((1, 5), np.nan), (), ("a",)) == ()   # an absent mode is not stable


def test_eigenvalue_matching_agrees_with_eigenvector_matching(monkeypatch, ttw29):
    """Roots matched by eigenvalue alone where that is unambiguous, by eigenvectors elsewhere, give
    the same curves as eigenvectors everywhere (VALUE_MATCH_RATIO = 0 makes every match ambiguous),
    down to 10 km/h with exact lag states, where the weave's pair splits next to the capsize root."""
    from ttw_core.effects import EFFECTS
    from ttw_core.studies import modal

    model = ttw29.with_effects([EFFECTS["tyre_relaxation_lag"]()])
    v = np.arange(10.0, 121.0, 2.0) / 3.6
    models = _sampled_models(model, 24, seed=9, speeds=v)
    ref = eigen_sweep(model, v, critical_speeds=False)
    mixed = batched_curves(models, v, LABELS, ref)
    monkeypatch.setattr(modal, "VALUE_MATCH_RATIO", 0.0)
    vectors = batched_curves(models, v, LABELS, ref)
    assert_allclose(mixed.real_part_per_s, vectors.real_part_per_s, rtol=0, atol=1e-12, equal_nan=True)
    assert [[(c.label, c.direction) for c in k] for k in mixed.crossings] == \
           [[(c.label, c.direction) for c in k] for k in vectors.crossings]
