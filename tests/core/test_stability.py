"""Tests of the speed sweep: tracking, labels, critical speeds, mode shapes.

References: Meijaard et al. 2007, Proc. R. Soc. A 463, Table 2 (eigenvalues and
the weave and capsize speeds of the Whipple benchmark; transcription with its
sources in ``models/meijaard2007_reference.py``).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from numpy.testing import assert_allclose

sys.path.insert(0, str(Path(__file__).parent / "models"))
import meijaard2007_reference as ref  # noqa: E402

from ttw_core.models import build_model  # noqa: E402
from ttw_core.models.base import Model  # noqa: E402
from ttw_core.params.base import ParameterSet, param  # noqa: E402
from ttw_core.params.presets import get_preset  # noqa: E402
from ttw_core.stability import eigen_sweep, mode_shapes  # noqa: E402


def preset_model(name: str):
    p = get_preset(name)
    return build_model(p.model, p.params)


WHIPPLE = preset_model("meijaard2007_benchmark")


# -- Whipple benchmark ----------------------------------------------------------------

def test_whipple_critical_speeds_match_meijaard_2007():
    sweep = eigen_sweep(WHIPPLE, np.linspace(0.5, 10.0, 39))
    crit = {c.label: c for c in sweep.critical_speeds}
    assert set(crit) == {"weave", "capsize"}
    # Meijaard 2007 Table 2(a): v_w = 4.29238253634111, v_c = 6.02426201538837 m/s
    assert crit["weave"].speed_mps == pytest.approx(ref.V_WEAVE, abs=1e-8)
    assert crit["capsize"].speed_mps == pytest.approx(ref.V_CAPSIZE, abs=1e-8)
    assert crit["weave"].direction == "stabilising" and crit["capsize"].direction == "destabilising"
    # weave frequency at v_w: eigenvalues +-3.43503384866144 i (same table)
    assert crit["weave"].frequency_hz == pytest.approx(ref.WEAVE_IMAG_AT_VW / (2 * np.pi), rel=1e-8)
    assert crit["capsize"].frequency_hz == pytest.approx(0.0, abs=1e-12)


def test_whipple_tracked_modes_reproduce_table_2():
    speeds = np.arange(1.0, 10.5, 0.5)   # includes the Table 2 speeds 1..10
    sweep = eigen_sweep(WHIPPLE, speeds)
    assert sweep.labels[:3] == ("weave", "capsize", "castor")
    for k, v in enumerate(speeds):
        if v not in ref.TABLE2_WEAVE:
            continue
        assert sweep.mode("weave").eigenvalues[k] == pytest.approx(ref.TABLE2_WEAVE[v], abs=1e-10)
        assert sweep.mode("capsize").eigenvalues[k].real == pytest.approx(ref.TABLE2_CAPSIZE[v], abs=1e-10)
        assert sweep.mode("castor").eigenvalues[k].real == pytest.approx(ref.TABLE2_CASTOR[v], abs=1e-10)


def test_whipple_low_speed_weave_split_stays_one_mode():
    """Below v_d = 0.684 m/s the weave is two real roots (Meijaard 2007): tracking
    must keep them as one mode (representative = larger root, partner = other)."""
    speeds = np.linspace(0.05, 2.0, 60)
    sweep = eigen_sweep(WHIPPLE, speeds)
    weave = sweep.mode("weave")
    below = speeds < ref.V_BIFURCATION
    assert np.all(~weave.oscillatory[below]) and np.all(weave.oscillatory[speeds > ref.V_BIFURCATION + 0.01])
    assert weave.partner is not None
    assert np.all(weave.eigenvalues.real[below] >= weave.partner.real[below])
    # the two real roots meet at the double root 3.78290405129320 (Table 2(a))
    k = int(np.argmin(np.abs(speeds - ref.V_BIFURCATION)))
    # (the pair's mean is smooth through the square-root branch point)
    assert (weave.eigenvalues[k] + weave.partner[k]).real / 2 == pytest.approx(ref.DOUBLE_ROOT_AT_VD, rel=1e-2)
    assert len(sweep.modes) == 3


def test_vectorised_sweep_equals_per_speed_eigenvalues():
    speeds = np.linspace(1.0, 10.0, 25)
    sweep = eigen_sweep(WHIPPLE, speeds)
    for k, v in enumerate(speeds):
        A = WHIPPLE.linearize(v).A
        expected = np.sort_complex(np.linalg.eigvals(A))
        got = np.sort_complex(sweep.eigenvalues[k])
        assert_allclose(got, expected, atol=1e-10)


# -- tracking by eigenvector continuity ----------------------------------------------------

class CrossingParams(ParameterSet):
    coupling: float = param(0.02, unit="1", description="weak coupling between the two oscillators")


class CrossingModel(Model):
    """Two weakly coupled oscillators whose frequencies cross at V = 2 m/s:
    'phi' has omega = 10 - 2 V, 'delta' has omega = 4 + V (rad/s)."""

    name: ClassVar[str] = "crossing_test_model"
    description: ClassVar[str] = "test model"
    parameter_class: ClassVar[type] = CrossingParams
    dof_names: ClassVar[tuple[str, ...]] = ("phi", "delta")
    dof_units: ClassVar[tuple[str, ...]] = ("rad", "rad")

    def second_order(self, speeds_mps):
        v = np.asarray(speeds_mps)
        s = v.size
        M = np.broadcast_to(np.eye(2), (s, 2, 2)).copy()
        C = np.broadcast_to(np.diag([0.2, 0.1]), (s, 2, 2)).copy()
        K = np.zeros((s, 2, 2))
        K[:, 0, 0] = (10 - 2 * v) ** 2
        K[:, 1, 1] = (4 + v) ** 2
        K[:, 0, 1] = K[:, 1, 0] = self.params.coupling
        F = np.zeros((s, 2, 1)); F[:, 1, 0] = 1.0
        return M, C, K, F


def test_modes_keep_their_identity_where_frequencies_cross():
    sweep = eigen_sweep(CrossingModel(), np.linspace(0.1, 4.0, 40))
    assert len(sweep.modes) == 2
    by_dom = {}
    for m in sweep.modes:
        # the roll-dominated branch keeps falling in frequency through the crossing
        shapes = np.abs(m.shapes[:, :2])
        by_dom["phi" if shapes[0, 0] > shapes[0, 1] else "delta"] = m
        assert np.all((shapes[:, 0] > shapes[:, 1]) == (shapes[0, 0] > shapes[0, 1]))
    f_phi = by_dom["phi"].eigenvalues.imag
    f_delta = by_dom["delta"].eigenvalues.imag
    assert f_phi[0] > f_delta[0] and f_phi[-1] < f_delta[-1]     # they did cross
    assert np.all(np.diff(f_phi) < 0) and np.all(np.diff(f_delta) > 0)


def low_kmh(model, lo_kmh: float) -> float:
    """``lo_kmh``, or just above the model's minimum speed where that is higher."""
    return max(lo_kmh, 1.05 * model.min_speed_mps() * 3.6)


def test_labels_do_not_depend_on_grid_spacing_and_crit_speeds_agree():
    model = preset_model("ttw_ct46")
    lo = low_kmh(model, 10.0)
    coarse = eigen_sweep(model, np.arange(lo, 121.0, 5.0) / 3.6)
    fine = eigen_sweep(model, np.linspace(lo, 120.0, 400) / 3.6)
    assert coarse.labels == fine.labels
    assert len(coarse.critical_speeds) == len(fine.critical_speeds) >= 1
    for a, b in zip(coarse.critical_speeds, fine.critical_speeds):
        assert a.label == b.label
        assert a.speed_mps == pytest.approx(b.speed_mps, abs=1e-6)


# -- TTW -------------------------------------------------------------------------------------

def test_ttw_modes_and_structural_zeros():
    sweep = eigen_sweep(preset_model("ttw_ct29"), np.arange(20.0, 121.0, 5.0) / 3.6)
    assert {"weave", "wobble", "capsize", "neutral_y", "neutral_psi"} <= set(sweep.labels)
    for lab in ("neutral_y", "neutral_psi"):
        assert np.all(np.abs(sweep.mode(lab).eigenvalues) < 1e-9)
    assert not any(c.label.startswith("neutral_") for c in sweep.critical_speeds)
    # the paper's Fig. 14 band: weave ~ 1-2 Hz, wobble several Hz
    assert np.all((sweep.mode("weave").frequency_hz[4:] > 0.8) & (sweep.mode("weave").frequency_hz[4:] < 2.5))
    assert np.all(sweep.mode("wobble").frequency_hz > 4.0)
    from ttw_core.models.sharp71 import QUASI_STATIC_LAG_LIMIT
    assert np.array_equal(sweep.quasi_static_trusted, sweep.lag_parameter <= QUASI_STATIC_LAG_LIMIT)
    assert sweep.quasi_static_trusted[-1]


def test_quasi_static_trust_flag_falls_at_low_speed():
    model = preset_model("ttw_ct29")
    v = np.array([1.05, 1.5, 3.0, 10.0]) * model.min_speed_mps()
    sweep = eigen_sweep(model, v)
    assert not sweep.quasi_static_trusted[0]
    assert sweep.quasi_static_trusted[-1]
    assert np.all(np.diff(sweep.lag_parameter) < 0)


def test_mode_shapes_are_normalised_to_steer():
    shapes = mode_shapes(preset_model("ttw_ct29"), 65 / 3.6)
    by = {s.label: s for s in shapes}
    for lab in ("weave", "wobble"):
        assert by[lab].shape["delta"] == pytest.approx(1.0)
        assert by[lab].frequency_hz > 0
        assert 0 < by[lab].damping_ratio < 1
    # wobble is a steer oscillation: roll takes a smaller part than in the weave
    assert abs(by["wobble"].shape["phi"]) < abs(by["weave"].shape["phi"])


CT15 = preset_model("ttw_ct15")


@settings(max_examples=20, deadline=None)
@given(st.lists(st.floats(min_value=1.05 * CT15.min_speed_mps(), max_value=40.0), min_size=2, max_size=8,
                unique=True))
def test_conjugate_pairs_and_sorted_grid(speeds):
    speeds = np.sort(np.array(speeds))
    if np.any(np.diff(speeds) < 1e-3):
        return
    sweep = eigen_sweep(CT15, speeds)
    for m in sweep.modes:
        if m.partner is not None:
            # a mode that holds a whole pair shows it with Im > 0 first
            own_pair = np.abs(m.partner - m.eigenvalues.conj()) <= 1e-6 * np.abs(m.eigenvalues) + 1e-9
            osc = m.oscillatory & own_pair
            assert np.all(m.eigenvalues.imag[osc] > 0)
    # every root of the grid is shown by exactly the modes (as representative or partner), once
    for k, v in enumerate(speeds):
        shown = np.array([m.eigenvalues[k] for m in sweep.modes]
                         + [m.partner[k] for m in sweep.modes if m.partner is not None])
        assert_allclose(np.sort_complex(shown), np.sort_complex(np.linalg.eigvals(CT15.linearize(v).A)),
                        atol=1e-8 * max(1.0, np.abs(shown).max()))


def test_bad_grids_are_rejected_naming_the_argument():
    with pytest.raises(ValueError, match="strictly increasing"):
        eigen_sweep(WHIPPLE, [2.0, 1.0])
    with pytest.raises(ValueError, match="speeds_mps"):
        eigen_sweep(WHIPPLE, [1.0, float("nan")])
    with pytest.raises(ValueError, match="speeds_mps"):
        eigen_sweep(preset_model("ttw_ct29"), [0.0, 10.0])


def test_labels_are_the_same_on_any_grid():
    """Labels come from a fixed reference grid tracked with the user's grid."""
    model = preset_model("ttw_ct29")
    lo = low_kmh(model, 10.0)
    grids = [np.arange(lo, 121.0, 5.0) / 3.6, np.linspace(lo, 30.0, 5) / 3.6, np.array([65.0]) / 3.6,
             np.arange(20.0, 121.0, 10.0) / 3.6]
    labels = {eigen_sweep(model, g).labels for g in grids}
    assert len(labels) == 1
    whipple = {eigen_sweep(WHIPPLE, g).labels for g in (np.linspace(1, 40, 79), np.linspace(4, 7, 4), [5.0])}
    assert whipple == {("weave", "capsize", "castor")}
