"""Design advisor: a known answer found independently by bisection, infeasible ranges, errors."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize

from ttw_core.models import build_model
from ttw_core.params.presets import get_preset
from ttw_core.stability import eigen_sweep
from ttw_core.studies.advisor import DesignVariable, Target, advise

V = tuple(np.arange(20.0, 121.0, 5.0) / 3.6)
SIGMA_MIN = 4.0   # wobble decay rate >= 4 1/s over 20-120 km/h


@pytest.fixture(scope="module")
def low_damping():
    """ttw_ct29 with a weak steering damper (5 N m s/rad instead of 17): wobble under-damped."""
    p = get_preset("ttw_ct29")
    return build_model(p.model, p.params.with_overrides(steer_damping_Nms_per_rad=5.0))


def _worst_wobble(model, c, v):
    m = model.with_params(model.params.with_overrides(steer_damping_Nms_per_rad=c))
    mode = eigen_sweep(m, np.asarray(v), critical_speeds=False).mode("wobble")
    return float(np.max(np.maximum(mode.eigenvalues.real, mode.partner.real)))


def test_single_parameter_threshold_equals_bisection(low_damping):
    """The smallest damping that meets the target is where the worst wobble real part over the
    (advisor's 4x finer) grid equals -4 1/s: found here by Brent's method on that function."""
    fine = np.linspace(V[0], V[-1], 4 * (len(V) - 1) + 1)
    c_star = scipy.optimize.brentq(lambda c: _worst_wobble(low_damping, c, V) + SIGMA_MIN, 5.0, 40.0, xtol=1e-10)
    a = advise(low_damping, [DesignVariable("steer_damping_Nms_per_rad", 0.0, 40.0, 1.0)],
               Target(("wobble",), V, min_decay_rate_per_s=SIGMA_MIN), n_starts=3)
    assert a.feasible
    assert abs(a.values["steer_damping_Nms_per_rad"] - c_star) < 1e-3
    assert abs(a.cost - (c_star - 5.0)) < 1e-3
    assert a.margins[0].max_real_part_per_s <= -SIGMA_MIN + 1e-3
    assert abs(_worst_wobble(low_damping, a.values["steer_damping_Nms_per_rad"], fine) + SIGMA_MIN) < 0.05
    assert a.nominal_margins[0].margin < 0 and "SLSQP" in a.method


def test_infeasible_ranges_say_how_close_the_best_comes(low_damping):
    a = advise(low_damping, [DesignVariable("steer_damping_Nms_per_rad", 0.0, 8.0, 1.0)],
               Target(("wobble",), V, min_decay_rate_per_s=SIGMA_MIN), n_starts=2)
    assert not a.feasible and "no change within the ranges" in a.message
    assert abs(a.values["steer_damping_Nms_per_rad"] - 8.0) < 1e-6            # more damping is always better here
    fine = np.linspace(V[0], V[-1], 4 * (len(V) - 1) + 1)
    assert abs(a.worst_margin - (-(_worst_wobble(low_damping, 8.0, fine) + SIGMA_MIN))) < 1e-9


def test_nominal_already_meeting_the_target_needs_no_change():
    p = get_preset("ttw_ct29")
    a = advise(build_model(p.model, p.params), [DesignVariable("castor_trail_m", 0.005, 0.06, 1000.0)],
               Target(("weave", "wobble"), V, min_decay_rate_per_s=1.0))
    assert a.feasible and a.cost == 0.0 and a.changes == {"castor_trail_m": 0.0}


def test_damping_ratio_target(low_damping):
    a = advise(low_damping, [DesignVariable("steer_damping_Nms_per_rad", 0.0, 40.0, 1.0)],
               Target(("wobble",), V, min_damping_ratio=0.15), n_starts=2)
    assert a.feasible and a.margins[0].min_damping_ratio >= 0.15 - 1e-3


def test_bad_requests_name_the_field(low_damping):
    t = Target(("wobble",), V, min_decay_rate_per_s=1.0)
    with pytest.raises(ValueError, match="steer_damping_Nms_per_rad: low = -1.0"):
        advise(low_damping, [DesignVariable("steer_damping_Nms_per_rad", -1.0, 40.0)], t)
    with pytest.raises(ValueError, match="cost_per_unit"):
        advise(low_damping, [DesignVariable("steer_damping_Nms_per_rad", 0.0, 40.0, 0.0)], t)
    with pytest.raises(ValueError, match="exactly one of"):
        advise(low_damping, [DesignVariable("steer_damping_Nms_per_rad", 0.0, 40.0)], Target(("wobble",), V))
    with pytest.raises(ValueError, match="modes\\[0\\]: no mode 'shimmy'"):
        advise(low_damping, [DesignVariable("steer_damping_Nms_per_rad", 0.0, 40.0)],
               Target(("shimmy",), V, min_decay_rate_per_s=1.0))


@pytest.mark.slow
def test_two_parameter_advice_is_not_beaten_by_a_grid_search():
    """ttw_ct46 misses Re <= -1 1/s (weave at 20 km/h). Independent check of the SLSQP answer: no
    point of a 0.5 mm x 0.5 N m s/rad grid that meets the target (tracked sweeps) is cheaper than the
    advice by more than the grid's own resolution. About 15 s on 2 loaded cores (slow set)."""
    p = get_preset("ttw_ct46")
    model = build_model(p.model, p.params)
    v = tuple(np.arange(20.0, 121.0, 5.0) / 3.6)
    variables = [DesignVariable("castor_trail_m", 0.005, 0.06, 1000.0),
                 DesignVariable("steer_damping_Nms_per_rad", 0.0, 40.0, 1.0)]
    a = advise(model, variables, Target(("weave", "wobble"), v, min_decay_rate_per_s=1.0), n_starts=4)
    assert a.feasible and a.cost > 0
    trail_mm = np.arange(30.0, 46.01, 0.5)
    damping = np.arange(0.0, 20.01, 0.5)
    best = np.inf
    for t in trail_mm:
        for c in damping:
            cost = np.hypot(t - 46.0, c - 17.0)
            if cost >= best or cost >= a.cost + 1.0:
                continue
            m = model.with_params(p.params.with_overrides(castor_trail_m=t / 1000, steer_damping_Nms_per_rad=c))
            sw = eigen_sweep(m, np.asarray(v), critical_speeds=False)
            worst = max(np.max(np.maximum(sw.mode(l).eigenvalues.real, sw.mode(l).partner.real)) for l in ("weave", "wobble"))
            if worst <= -1.0:
                best = cost
    resolution = np.hypot(0.5, 0.5)
    assert best >= a.cost - resolution, (best, a.cost, a.values)


def test_progress_is_reported_inside_a_start_and_can_stop_it(low_damping, monkeypatch):
    """A job's progress callback raises once the job is cancelled: the advisor stops at the next sweep."""
    from ttw_core.studies import advisor

    monkeypatch.setattr(advisor, "PROGRESS_INTERVAL_S", 0.0)
    seen = []

    class Cancelled(Exception):
        pass

    def progress(fraction):
        seen.append(fraction)
        if len(seen) == 5:
            raise Cancelled

    with pytest.raises(Cancelled):
        advise(low_damping, [DesignVariable("steer_damping_Nms_per_rad", 0.0, 40.0, 1.0)],
               Target(("wobble",), V, min_decay_rate_per_s=SIGMA_MIN), n_starts=3, progress=progress)
    assert len(seen) == 5 and all(0.0 <= f <= 1.0 for f in seen)
