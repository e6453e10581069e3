"""Intervals under a weakly identified real term (ttw_core.fitting.weakid, Andrews & Cheng 2012).

The pieces are checked against other formulations: the held-rate fit against the full fit at the
same rate, the projected-Jacobian covariance against the block inverse of the full Fisher
information; the rule itself on records whose fast real term is strong or barely there. Its
coverage on realistic logs is in test_eq9_coverage.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ttw_core.fitting import fit_decay, varpro
from ttw_core.fitting.basis import ModelSpec
from ttw_core.fitting.weakid import identification_statistic, kappa, rate_grid

DT = 1e-3
T = np.arange(3000) * DT
FAST = 30.0          # 1/s, like ttw_ct29's fast real root at 70 km/h (31.1 1/s)


def _record(seed: int, fast_amplitude: float) -> np.ndarray:
    rng = np.random.default_rng(seed)
    y = (0.02 * np.exp(-2.0 * T) * np.cos(2 * math.pi * 1.4 * T + 0.4)
         + 0.015 * np.exp(-13.0 * T) * np.cos(2 * math.pi * 6.2 * T - 1.1)
         + fast_amplitude * np.exp(-FAST * T) + 0.003)
    return y + rng.normal(0.0, 4e-4, T.size)


def test_identification_statistic_is_the_wald_statistic_per_amplitude():
    assert identification_statistic([3.0, 4.0], np.eye(2)) == pytest.approx(math.sqrt(25.0 / 2))
    V = np.array([[4.0, 1.0], [1.0, 2.0]])
    g = np.array([1.0, -2.0])
    assert identification_statistic(g, V) == pytest.approx(math.sqrt(g @ np.linalg.inv(V) @ g / 2))
    assert identification_statistic([1.0, 1.0], np.ones((2, 2))) == 0.0           # singular
    assert identification_statistic([1.0], [[np.inf]]) == 0.0
    assert kappa(3000) == pytest.approx(math.sqrt(math.log(3000)))


def test_rate_grid_spans_the_fast_band():
    g = rate_grid(3.0, 1e-3)
    assert g.min() == pytest.approx(10.0 / 3.0) and g.max() == pytest.approx(100.0)
    assert np.all(np.diff(g) > 0)
    assert np.any((g > 20) & (g < 40))                      # the fast root's decade
    assert rate_grid(3.0, 0.05).max() == pytest.approx(20.0 / 3.0)   # a slow record still spans a factor 2
    assert rate_grid(3.0, 1e-3, slowest_s=13.6).min() == pytest.approx(13.6)   # never among the modes' envelopes


def test_a_held_rate_at_the_estimate_is_the_full_fit_and_the_covariances_agree():
    Y = _record(1, 0.01)[:, None]
    spec = ModelSpec(2, 1, "offset")
    full = varpro.solve(Y, DT, spec, np.array([2.1, 8.9, 12.0, 39.0, 25.0]))
    assert full is not None and full.converged
    lam = full.theta[-1]
    held = varpro.solve(Y, DT, ModelSpec(2, 0, "offset"), full.theta[:4] * 1.01,
                        fixed=np.exp(-lam * T)[:, None])
    assert held.cost == pytest.approx(full.cost, rel=1e-9)
    np.testing.assert_allclose(held.theta, full.theta[:4], rtol=1e-5)
    s2 = full.cost / (T.size - 10)
    reduced = varpro.theta_covariance(full.theta, Y, DT, spec, s2)
    block = varpro.full_covariance(full.theta, full.L, Y, DT, spec, s2)[:5, :5]
    np.testing.assert_allclose(reduced, block, rtol=1e-6)


def test_a_strong_fast_term_keeps_the_wald_errors():
    y = _record(2, 0.05)
    robust = fit_decay(y, time_s=T, n_modes=2, n_real=1)
    wald = fit_decay(y, time_s=T, n_modes=2, n_real=1, robust_intervals=False)
    assert robust.real_terms[0].decay_rate_per_s == pytest.approx(FAST, rel=0.1)
    assert not any("weakly identified" in n for n in robust.notes)
    for a, b in zip(robust.modes, wald.modes):
        assert a.decay_rate_per_s_se == b.decay_rate_per_s_se and a.frequency_hz_se == b.frequency_hz_se


@pytest.mark.parametrize("seed", [3, 4])
def test_a_faint_fast_term_widens_the_modes_intervals_and_says_so(seed):
    y = _record(seed, 1.5e-4)         # about a third of the noise sd at the window start
    robust = fit_decay(y, time_s=T, n_modes=2, n_real=1)
    wald = fit_decay(y, time_s=T, n_modes=2, n_real=1, robust_intervals=False)
    note = next(n for n in robust.notes if "weakly identified" in n)
    assert "Andrews & Cheng" in note and "held rates" in note
    ratios = [(a.decay_rate_per_s_se / b.decay_rate_per_s_se, a.frequency_hz_se / b.frequency_hz_se)
              for a, b in zip(robust.modes, wald.modes)]
    assert all(1.0 <= r < 5.0 for pair in ratios for r in pair), ratios
    assert max(max(pair) for pair in ratios) > 1.05, ratios
    # the estimates themselves are the fit's; only the intervals change
    for a, b in zip(robust.modes, wald.modes):
        assert a.decay_rate_per_s == b.decay_rate_per_s and a.frequency_hz == b.frequency_hz
        assert a.damping_ratio_se >= b.damping_ratio_se
