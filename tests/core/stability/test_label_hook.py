"""Model-specific labels (Model.label_modes) come first; the generic rule labels the rest."""

from __future__ import annotations

import numpy as np

from ttw_core.models.sharp71 import Sharp71Equivalent
from ttw_core.params.presets import get_preset
from ttw_core.stability import eigen_sweep

SPEEDS = np.arange(20.0, 121.0, 5.0) / 3.6


class _SteerLabelled(Sharp71Equivalent):
    """Calls the steer-dominated oscillatory mode 'steer_shimmy' and leaves the rest to the generic rule."""

    seen: list = []

    def label_modes(self, features):
        type(self).seen = list(features)
        osc = [i for i, f in enumerate(features) if f.oscillatory and not f.zero]
        best = max(osc, key=lambda i: features[i].shares["delta"])
        return ["steer_shimmy" if i == best else None for i in range(len(features))]


def test_the_model_hook_labels_first_and_the_generic_rule_fills_in():
    params = get_preset("ttw_ct29").params
    generic = eigen_sweep(Sharp71Equivalent(params), SPEEDS)
    own = eigen_sweep(_SteerLabelled(params), SPEEDS)
    assert "steer_shimmy" in own.labels and "wobble" not in own.labels
    assert {"weave", "capsize"} <= set(own.labels)
    # the hooked label holds the generic wobble's roots
    assert np.allclose(own.mode("steer_shimmy").eigenvalues, generic.mode("wobble").eigenvalues)
    feats = _SteerLabelled.seen
    assert len(feats) == len(own.modes)
    for f in feats:
        assert abs(sum(f.shares.values()) - 1.0) < 1e-9 and f.dominant in f.shares
        assert f.eigenvalues.shape == f.speeds_mps.shape
