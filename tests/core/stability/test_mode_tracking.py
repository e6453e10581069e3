"""One root, one label, at every speed; a label never jumps between branches.

For every preset, with no effect and with each effect of the registry that applies to its
model, over 5-120 km/h (or from just above the model's minimum speed):

* the roots the labels hold (representative + partner of every mode) are exactly the
  eigenvalues of the state matrix (``scipy.linalg.eigvals`` of ``model.linearize(v).A``),
  each used once, so no two labels hold one root;
* each label's representative and partner continue into their values at the next speed
  through a continuous path of eigenvalues (:func:`independent_roots.reachable`), so the
  trajectory is continuous, with a step tolerance set by the local motion of the roots;
* the labels do not depend on the grid.

These hold for the physics, not for today's numbers of the base model.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

sys.path.insert(0, str(Path(__file__).parent))
import independent_roots as ind  # noqa: E402

from ttw_core.effects import EFFECTS  # noqa: E402
from ttw_core.models import build_model  # noqa: E402
from ttw_core.params.presets import PRESETS, get_preset  # noqa: E402
from ttw_core.stability import eigen_sweep  # noqa: E402


def _cases():
    out = []
    for pname, preset in sorted(PRESETS.items()):
        out.append(pytest.param(pname, None, id=f"{pname}-base"))
        for ename in sorted(EFFECTS):
            if preset.model in EFFECTS[ename].applies_to:
                out.append(pytest.param(pname, ename, id=f"{pname}-{ename}"))
    return out


def build(pname: str, ename: str | None):
    p = get_preset(pname)
    return build_model(p.model, p.params, effects=[] if ename is None else [EFFECTS[ename]()])


def speed_grid_kmh(model, lo_kmh=5.0, hi_kmh=120.0, step_kmh=1.0) -> np.ndarray:
    lo = max(lo_kmh, 1.05 * model.min_speed_mps() * 3.6)
    return np.arange(lo, hi_kmh + 1e-9, step_kmh)


def labelled_roots(sweep, k: int) -> list[tuple[str, complex]]:
    out = []
    for m in sweep.modes:
        out.append((m.label, complex(m.eigenvalues[k])))
        if m.partner is not None:
            out.append((m.label, complex(m.partner[k])))
    return out


@pytest.mark.parametrize("pname, ename", _cases())
def test_one_root_one_label_and_continuous_trajectories(pname, ename):
    model = build(pname, ename)
    v = speed_grid_kmh(model) / 3.6
    sweep = eigen_sweep(model, v, critical_speeds=False)
    n = len(sweep.state_names)
    assert len(set(sweep.labels)) == len(sweep.labels)
    # 1. the labelled roots are exactly the eigenvalues, each used once
    for k, vk in enumerate(v):
        held = labelled_roots(sweep, k)
        assert len(held) == n
        ev = scipy.linalg.eigvals(model.linearize(float(vk)).A)
        z = np.array([h[1] for h in held])
        cost = np.abs(z[:, None] - ev[None, :])
        rows, cols = scipy.optimize.linear_sum_assignment(cost)
        worst = float(cost[rows, cols].max())
        scale = max(float(np.abs(ev).max()), 1.0)
        assert worst <= 1e-6 * scale, (
            f"{pname}/{ename} at {vk * 3.6:.2f} km/h: labelled roots are not the eigenvalues "
            f"(worst mismatch {worst:.3g}); labels hold {held}")
    # 2. every label's roots move continuously from one speed to the next
    tracks = [(m.label, name, z) for m in sweep.modes
              for name, z in (("representative", m.eigenvalues), ("partner", m.partner)) if z is not None]
    Z = np.stack([z for _, _, z in tracks], axis=1)                      # (s, q)
    reach = ind.reachable(model, v[:-1], v[1:], Z[:-1], Z[1:])
    for col, (label, name, z) in enumerate(tracks):
        bad = np.flatnonzero(~reach[:, col])
        assert bad.size == 0, (
            f"{pname}/{ename}: the {name} of {label!r} jumps between "
            + ", ".join(f"{v[k] * 3.6:.2f}->{v[k + 1] * 3.6:.2f} km/h ({z[k]:.3f} -> {z[k + 1]:.3f})"
                        for k in bad[:4]))


FIG13_LABELS = ("weave", "wobble", "front_lateral", "front_torsion", "rear_wobble", "front_vertical_antiphase",
                "rear_vertical", "front_vertical_inphase", "capsize")


@pytest.mark.parametrize("pname", sorted(PRESETS))
def test_labels_and_roots_do_not_depend_on_the_grid(pname):
    """A coarse grid and a fine one that contains it give the same labels and, at the
    common speeds, each label holds the same roots."""
    for ename in (None, "tyre_relaxation_lag") if get_preset(pname).model == "sharp71_equivalent" else (None,):
        model = build(pname, ename)
        coarse = speed_grid_kmh(model, step_kmh=5.0)
        fine = np.union1d(coarse, speed_grid_kmh(model, step_kmh=0.5))
        a = eigen_sweep(model, coarse / 3.6, critical_speeds=False)
        b = eigen_sweep(model, fine / 3.6, critical_speeds=False)
        checked = a.labels
        if get_preset(pname).model == "ttw_multibody":
            # The model labels the modes of Fig. 13 itself; the generic names of its fast overdamped
            # real roots (tyre lag, wheel hop, lever servo) follow whichever coordinate dominates, and two
            # such roots with nearly equal shares may swap names between grids. Those are not compared.
            # Below about 20 km/h its wobble pair turns real and re-forms (near 13 km/h), and which
            # branch continues it there still depends on the grid (a known limit, README): compared
            # from 20 km/h on.
            checked = tuple(lab for lab in a.labels if lab in FIG13_LABELS)
            assert set(checked) == set(FIG13_LABELS) and set(checked) <= set(b.labels)
            keep = coarse >= 20.0
        else:
            assert a.labels == b.labels
            keep = np.ones(coarse.size, dtype=bool)
        idx = np.searchsorted(fine, coarse)
        for ma in (a.mode(lab) for lab in checked):
            mb = b.mode(ma.label)
            np.testing.assert_allclose(ma.eigenvalues[keep], mb.eigenvalues[idx][keep],
                                       atol=1e-6 * max(1, np.abs(ma.eigenvalues).max()),
                                       err_msg=f"{pname}/{ename} {ma.label}")


def test_ttw_ct46_weave_and_wobble_never_share_a_root_at_low_speed():
    """The reported case: at low speed, where the wobble pair splits and re-forms, the
    weave was given the wobble's root (two labels on one root, the decay-rate plot
    dropping to the wobble's). With exact lag states the model goes down to 5 km/h; at
    every speed weave and wobble hold different roots and the weave's representative
    moves continuously."""
    model = build("ttw_ct46", "tyre_relaxation_lag")
    v = np.arange(5.0, 30.01, 0.5) / 3.6
    sweep = eigen_sweep(model, v, critical_speeds=False)
    weave, wobble = sweep.mode("weave"), sweep.mode("wobble")
    held_w = np.stack([weave.eigenvalues, weave.partner])
    held_b = np.stack([wobble.eigenvalues, wobble.partner])
    d = np.abs(held_w[:, None, :] - held_b[None, :, :]).min(axis=(0, 1))
    assert np.all(d > 1e-6 * np.abs(held_b).max(axis=0))
    assert np.all(ind.reachable(model, v[:-1], v[1:], weave.eigenvalues[:-1], weave.eigenvalues[1:]))


@pytest.mark.parametrize("grid_kmh", [[14.0, 15.0], [14.0, 14.7, 15.0], [13.0, 14.0, 14.7, 15.0, 16.0]])
def test_a_split_and_a_merge_four_micrometres_per_second_apart_are_resolved(grid_kmh):
    """The multibody ``ttw16_ct46`` near 14.664 km/h (eigenvalues of its state matrix, printed at 2e-6 km/h
    steps, 2026-12-25): the wobble pair (-45.5 +- 0.1j 1/s) turns into two real roots, and the larger of them
    meets the real castor root (-44.3 1/s) and forms a new pair, 1.6e-5 km/h (4.4e-6 m/s) later. The step
    holding both events is bisected until they are apart (``TRACKING_MAX_SPLIT_REFINE`` = 24 levels; with 14,
    the finest step of the [14, 14.7] km/h interval is 1.2e-5 m/s and this test fails on the 14.0 km/h root);
    the split rule then gives the wobble label at 14 km/h the castor root (-26.862 1/s, real), on every grid."""
    from ttw_core.models.ttw16 import TTWMultibody

    v = np.asarray(grid_kmh) / 3.6
    wobble = np.asarray(eigen_sweep(TTWMultibody(get_preset("ttw16_ct46").params), v).mode("wobble").eigenvalues)
    at14, at15 = wobble[grid_kmh.index(14.0)], wobble[grid_kmh.index(15.0)]
    assert abs(at14 - (-26.862)) < 1e-3, at14
    assert abs(at15 - (-34.459 + 12.525j)) < 1e-3, at15
