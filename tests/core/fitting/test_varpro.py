"""Variable projection's stopping rules (ttw_core.fitting.varpro), checked with another optimiser.

A record like the TTW's (weave-like 1.4 Hz, sigma 2 1/s; wobble-like 5.6 Hz, sigma 15 1/s; offset and drift; white
noise) is fitted with a nuisance real term the data barely determine. Where the Levenberg-Marquardt iteration stalls
(no step lowers the cost, or the cap is reached while creeping), the fit counts as converged only when the point is
an optimum: scipy's MINPACK ``least_squares(method="lm")``, started there, must not lower the cost by more than a
hundredth (chi^2 units: the record is divided by its noise sd). A fit stopped far from its optimum must not count.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

from ttw_core.fitting import varpro
from ttw_core.fitting.basis import ModelSpec

DT = 1e-3
T = np.arange(3000) * DT
NOISE = 4e-4
SPEC = ModelSpec(2, 1, "drift")


def _record(seed: int) -> np.ndarray:
    y = (0.02 * np.exp(-2 * T) * np.cos(2 * np.pi * 1.4 * T + 0.4)
         + 0.015 * np.exp(-15 * T) * np.cos(2 * np.pi * 5.6 * T - 1.1) + 0.003 + 0.002 * T)
    return ((y + NOISE * np.random.default_rng(seed).standard_normal(T.size)) / NOISE)[:, None]


def _start(rate: float) -> np.ndarray:
    return np.array([2.0, 2 * np.pi * 1.4, 15.0, 2 * np.pi * 5.6, rate])


def _minpack_gain(Y: np.ndarray, theta: np.ndarray) -> float:
    def residual(x):
        ev = varpro.evaluate(x, Y, DT, SPEC)
        return np.full(Y.size, 1e6) if ev is None else ev[3].ravel()
    r0 = residual(theta)
    r = least_squares(residual, theta, method="lm", xtol=1e-14, ftol=1e-14)
    return float(r0 @ r0 - r.fun @ r.fun)


# (seed, start rate of the real term [1/s]): stalls on this record under Nielsen's damping update, both at the
# cap (60 iterations) while creeping along the real term's rate: the only two among seeds 0-99 and start rates
# -2, -0.5, 0.3, 3, 10, 30 and 80 1/s (searched 2026-12-25).
STALLS = [(60, 3.0), (90, 0.3)]
#: Stalls of the factor-of-ten damping rule (found 2026-12-15), some at the cap, some with no acceptable step.
OLD_STALLS = [(42, -0.5), (44, 0.3), (47, 80.0), (56, 3.0), (57, 0.3), (59, 0.3)]


@pytest.mark.parametrize("seed,rate", STALLS)
def test_a_stall_at_a_flat_optimum_counts_as_converged(seed, rate, monkeypatch):
    Y = _record(seed)
    sol = varpro.solve(Y, DT, SPEC, _start(rate))
    assert sol.converged
    assert _minpack_gain(Y, sol.theta) < 1e-2
    # the stall rule is what decides: without it the same iteration is reported as not converged
    monkeypatch.setattr(varpro, "STALL_CHI2", 0.0)
    assert not varpro.solve(Y, DT, SPEC, _start(rate)).converged


@pytest.mark.parametrize("seed,rate", OLD_STALLS)
def test_the_stalls_of_the_factor_of_ten_damping_now_converge_at_the_optimum(seed, rate, monkeypatch):
    """Nielsen's gain-ratio update of the damping reaches these optima by the ordinary stopping test (no stall
    rule needed), at MINPACK's optimum."""
    monkeypatch.setattr(varpro, "STALL_CHI2", 0.0)
    Y = _record(seed)
    sol = varpro.solve(Y, DT, SPEC, _start(rate))
    assert sol.converged
    assert _minpack_gain(Y, sol.theta) < 1e-2


@pytest.mark.parametrize("max_iter", [2, 4])
def test_a_fit_stopped_far_from_its_optimum_is_not_converged(max_iter):
    Y = _record(1)
    start = np.array([1.0, 2 * np.pi * 1.2, 25.0, 2 * np.pi * 6.5, 5.0])
    sol = varpro.solve(Y, DT, SPEC, start, max_iter=max_iter)
    assert not sol.converged
    assert _minpack_gain(Y, sol.theta) > 1.0
