"""Critical speeds: found wherever a root's real part changes sign, on any grid.

The reference is :func:`independent_roots.crossings_by_count`: the speeds where the
number of unstable roots changes, from ``scipy.linalg.eigvals`` one speed at a time and
bisection (no eigenvectors, no tracking, no TOMS 748). ``eigen_sweep`` must report exactly
those speeds (a pair whose members carry two labels is one speed) within 0.01 km/h, with
the same direction, on every grid of a bounded set (start, stop, step 0.25-5 km/h), and
the same physics with exact lag states (the ``tyre_relaxation_lag`` effect) must give the
same speeds as the quasi-static model where the two agree (a short relaxation length).
Known answers: Meijaard et al. 2007 Table 2 (``models/meijaard2007_reference.py``).
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parents[1] / "models"))
import independent_roots as ind  # noqa: E402
import meijaard2007_reference as ref  # noqa: E402

from ttw_core.effects import EFFECTS  # noqa: E402
from ttw_core.models import build_model  # noqa: E402
from ttw_core.params.presets import get_preset  # noqa: E402
from ttw_core.stability import eigen_sweep  # noqa: E402

TOL_KMH = 0.01
#: (start, stop, step) in km/h; starts below a model's minimum speed move up to 1.05 x it.
GRIDS_KMH = [(5.0, 120.0, 0.25), (5.0, 120.0, 5.0), (10.0, 120.0, 2.5), (15.0, 110.0, 1.0),
             (7.3, 119.3, 3.7), (13.9, 101.1, 0.6)]
MODELS = [("ttw_ct15", None), ("ttw_ct29", None), ("ttw_ct46", None), ("ttw_ct15", "tyre_relaxation_lag"),
          ("ttw_ct29", "tyre_relaxation_lag"), ("ttw_ct46", "tyre_relaxation_lag"),
          ("meijaard2007_benchmark", None)]


@functools.lru_cache(maxsize=None)
def build(pname: str, ename: str | None, relaxation_length_m: float | None = None):
    p = get_preset(pname)
    params = p.params
    if relaxation_length_m is not None:
        params = params.with_overrides(front_relaxation_length_m=relaxation_length_m,
                                       rear_relaxation_length_m=relaxation_length_m)
    return build_model(p.model, params, effects=[] if ename is None else [EFFECTS[ename]()])


def grid_mps(model, start_kmh, stop_kmh, step_kmh) -> np.ndarray:
    lo = max(start_kmh, 1.05 * model.min_speed_mps() * 3.6)
    return np.arange(lo, stop_kmh + 1e-9, step_kmh) / 3.6


@functools.lru_cache(maxsize=None)
def reference_crossings(pname: str, ename: str | None, relaxation_length_m: float | None = None):
    model = build(pname, ename, relaxation_length_m)
    lo = max(5.0, 1.05 * model.min_speed_mps() * 3.6) / 3.6
    return tuple(ind.crossings_by_count(model, lo, 120.0 / 3.6))


def distinct_speeds(sweep) -> list[tuple[float, str]]:
    """(speed, direction) of the critical speeds, a crossing held by two labels counted once."""
    out: list[tuple[float, str]] = []
    for c in sweep.critical_speeds:
        if not any(abs(c.speed_mps - s) < 1e-6 for s, _ in out):
            out.append((c.speed_mps, c.direction))
    return out


@pytest.mark.parametrize("pname, ename", MODELS, ids=[f"{p}-{e or 'base'}" for p, e in MODELS])
@pytest.mark.parametrize("grid", GRIDS_KMH, ids=[f"{a}:{b}:{c}" for a, b, c in GRIDS_KMH])
def test_critical_speeds_are_every_sign_change_on_any_grid(pname, ename, grid):
    model = build(pname, ename)
    v = grid_mps(model, *grid)
    sweep = eigen_sweep(model, v)
    expected = [(s, d) for s, d in reference_crossings(pname, ename) if v[0] < s < v[-1]]
    got = distinct_speeds(sweep)
    assert len(got) == len(expected), (
        f"{pname}/{ename} on {grid}: got {[(round(s * 3.6, 3), d) for s, d in got]}, "
        f"expected {[(round(s * 3.6, 3), d) for s, d in expected]}")
    for (s, d), (se, de) in zip(got, expected):
        assert abs(s - se) * 3.6 < TOL_KMH and d == de


@pytest.mark.parametrize("pname, ename", MODELS, ids=[f"{p}-{e or 'base'}" for p, e in MODELS])
def test_critical_speed_labels_do_not_depend_on_the_grid(pname, ename):
    model = build(pname, ename)
    seen = set()
    for step_kmh in (0.25, 1.0, 2.5, 3.7, 5.0):
        v = grid_mps(model, 5.0, 100.0, step_kmh)
        seen.add(tuple((c.label, round(c.speed_mps * 3.6, 4), c.direction) for c in eigen_sweep(model, v).critical_speeds))
    assert len(seen) == 1, seen


def test_ttw_ct29_weave_crossing_at_the_split_is_found_with_exact_lag_states():
    """The reported case: on ttw_ct29 the weave's zero crossing at low speed lies at a
    complex-to-real split; with the exact lag states it vanished on every grid start."""
    qs, lag = build("ttw_ct29", None), build("ttw_ct29", "tyre_relaxation_lag")
    for start in (5.0, 10.0, 15.0):
        a = eigen_sweep(qs, grid_mps(qs, start, 60.0, 1.0)).critical_speeds
        b = eigen_sweep(lag, grid_mps(lag, start, 60.0, 1.0)).critical_speeds
        assert len(a) == len(b) >= 1
        for x, y in zip(a, b):
            assert x.label == y.label and x.direction == y.direction
            assert abs(x.speed_mps - y.speed_mps) * 3.6 < TOL_KMH


@pytest.mark.parametrize("pname", ["ttw_ct15", "ttw_ct29", "ttw_ct46"])
def test_exact_lag_states_and_quasi_static_lag_give_the_same_critical_speeds(pname):
    """With a short relaxation length (5 mm) the quasi-static expansion of Appendix 2 is
    accurate (|lambda| sigma / V << 1): both formulations must agree within 0.01 km/h."""
    sigma = 0.005
    qs = build(pname, None, sigma)
    lag = build(pname, "tyre_relaxation_lag", sigma)
    v = grid_mps(qs, 5.0, 120.0, 2.0)
    a, b = eigen_sweep(qs, v), eigen_sweep(lag, v)
    sa, sb = distinct_speeds(a), distinct_speeds(b)
    assert len(sa) == len(sb) == len([s for s, _ in reference_crossings(pname, None, sigma) if v[0] < s < v[-1]])
    for (x, dx), (y, dy) in zip(sa, sb):
        assert dx == dy and abs(x - y) * 3.6 < TOL_KMH


def test_whipple_critical_speeds_on_any_grid_match_meijaard_2007():
    model = build("meijaard2007_benchmark", None)
    for v in (np.linspace(0.5, 10.0, 39), np.arange(1.0, 9.0, 1.3), np.linspace(4.0, 7.0, 3), np.arange(0.3, 10, 0.07)):
        crit = {c.label: c for c in eigen_sweep(model, v).critical_speeds}
        assert set(crit) == {"weave", "capsize"}
        # Table 2(a): v_w = 4.29238253634111, v_c = 6.02426201538837 m/s
        assert crit["weave"].speed_mps == pytest.approx(ref.V_WEAVE, abs=1e-8)
        assert crit["capsize"].speed_mps == pytest.approx(ref.V_CAPSIZE, abs=1e-8)


# -- a crossing at a complex-to-real split, with a known answer ---------------------------

from typing import ClassVar  # noqa: E402

from ttw_core.models.base import Model  # noqa: E402
from ttw_core.params.base import ParameterSet, param  # noqa: E402


class SplitParams(ParameterSet):
    growth_per_s: float = param(0.05, unit="1/s", description="sigma: the pair's real part (unstable)")
    k0_per_s2: float = param(4.0, unit="1/s^2", description="omega0^2 at V = 0")
    k1_per_ms: float = param(1.0, unit="1/(s m)", description="fall of omega0^2 with speed")


class SplitCrossingModel(Model):
    """'phi': ``phi'' - 2 sigma phi' + (k0 - k1 V) phi = 0``, roots ``sigma +- sqrt(sigma^2 - omega0^2)``:
    an unstable pair (Re = sigma > 0) splits into two real roots at ``omega0^2 = sigma^2``
    and the smaller one crosses zero at ``omega0^2 = 0``, i.e. V = k0 / k1, only
    ``sigma^2 / k1`` (2.5 mm/s) after the split. 'delta' is a stable oscillator weakly coupled to it."""

    name: ClassVar[str] = "split_crossing_test_model"
    description: ClassVar[str] = "test model"
    parameter_class: ClassVar[type] = SplitParams
    dof_names: ClassVar[tuple[str, ...]] = ("phi", "delta")
    dof_units: ClassVar[tuple[str, ...]] = ("rad", "rad")

    def second_order(self, speeds_mps):
        p = self.params
        v = np.asarray(speeds_mps)
        s = v.size
        M = np.broadcast_to(np.eye(2), (s, 2, 2)).copy()
        C = np.zeros((s, 2, 2)); C[:, 0, 0] = -2 * p.growth_per_s; C[:, 1, 1] = 1.0
        K = np.zeros((s, 2, 2)); K[:, 0, 0] = p.k0_per_s2 - p.k1_per_ms * v; K[:, 1, 1] = 100.0
        F = np.zeros((s, 2, 1)); F[:, 1, 0] = 1.0
        return M, C, K, F


@pytest.mark.parametrize("grid", [np.linspace(1.0, 7.0, 7), np.arange(2.0, 6.0, 0.37), np.linspace(3.9, 4.1, 3),
                                  np.arange(0.5, 8.0, 1.4)])
def test_a_crossing_one_root_after_a_split_is_found_on_any_grid(grid):
    """The root cause of the missed ct29 crossing: where a pair splits, the mode's
    representative is the larger real root, which stays unstable; the crossing root is the
    other one. The zero crossing is at V = k0 / k1 = 4 m/s exactly (the product of the
    roots, omega0^2, vanishes there)."""
    sweep = eigen_sweep(SplitCrossingModel(), grid)
    crit = [c for c in sweep.critical_speeds]
    assert len(crit) == 1
    assert crit[0].speed_mps == pytest.approx(4.0, abs=1e-9)
    assert crit[0].direction == "stabilising" and crit[0].frequency_hz == pytest.approx(0.0, abs=1e-9)
