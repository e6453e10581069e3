"""The comparison's pole z-scores (``ttw_core.validation.compare``) on coloured noise (issue 11).

The realistic logs (:mod:`realistic_logs`) are compared with the very model that made them, so every true
difference is zero and each z-score ``(model - fitted) / se`` should be a standard normal draw when the fit's
standard errors hold. With plain least-squares errors on AR(1) noise (rho = 0.9) the issue measured standard
errors of 0.23-0.28 of the scatter, i.e. |z| > 3 "significant pole differences" on most logs.
Speeds 55-100 km/h, where both modes are resolved (below, the wobble is often not, and is not compared).
"""

from __future__ import annotations

import numpy as np
import pytest

from realistic_logs import _model, log_set
from ttw_core.validation.compare import Z_SIGNIFICANT, mode_comparisons


def _zscores(n_logs: int, noise: str, seed: int):
    z, significant = [], []
    for log, truth in log_set(n_logs, seed=seed, speeds_kmh=(55.0, 100.0), noise=noise):
        for m in mode_comparisons(_model(truth.preset), log):
            z += [m.z_frequency, m.z_real_part]
            significant.append((log.name, m.label) if m.significant else None)
    return np.array(z), [s for s in significant if s]


@pytest.mark.parametrize("noise", ["white", "ar1"])
def test_pole_zscores_between_a_model_and_its_own_logs_stay_small(noise):
    """4 logs, about 16 z-scores, none beyond 4 (a standard normal exceeds 4 with probability 6e-5; with
    standard errors 0.25 of the scatter, as plain least squares gave on AR(1) noise, most would)."""
    z, _ = _zscores(4, noise, seed=606)
    assert z.size >= 12 and np.all(np.abs(z) <= 4.0), z


def _standard_normal(noise):
    """30 logs, about 120 z-scores: their sd within 0.7-1.4 and at most 3 % beyond |z| > 3 (a standard normal
    has 0.27 %)."""
    z, significant = _zscores(30, noise, seed=707)
    assert z.size >= 100, z.size
    assert 0.7 < float(np.std(z)) < 1.4, float(np.std(z))
    assert np.mean(np.abs(z) > Z_SIGNIFICANT) <= 0.03, (significant, z)


@pytest.mark.slow
def test_pole_zscores_are_standard_normal_on_coloured_noise():
    """AR(1) noise, rho = 0.9. Measured 2026-12-15 (30 logs, seed 707) with every valid real term kept
    (``real_terms="all_valid"``): 120 z-scores, sd 1.31, 2.5 % beyond 3 (max 3.3), mean -0.09; sd 1.29 after the
    ADC-aware noise level; with the BIC's real terms it was sd 1.53, 4.2 % beyond 3 (max 4.7). 2026-12-25, with
    Nielsen's damping update of the least squares: 120 z-scores, sd 1.25, 1.7 % beyond 3 (max 3.3), mean -0.11.
    2026-12-25 (fourth session), with the intervals robust to a weakly identified real term
    (ttw_core.fitting.weakid): 114 z-scores (three modes fewer resolved), sd 0.98, none beyond 3 (max 2.5),
    mean -0.08."""
    _standard_normal("ar1")


@pytest.mark.slow
def test_pole_zscores_are_standard_normal_on_white_noise():
    """Measured 2026-12-15 (30 logs, seed 707): 116 z-scores, sd 0.99, none beyond 3 (max 2.5), mean 0.10. Before
    the ADC-aware noise level (:func:`ttw_core.fitting.window.noise_sigma`) 120 z-scores, sd 1.48, 5.8 % beyond 3
    (max 5.7), mostly ttw_ct46 weaves; the log that gave 5.7 (``ttw_ct46_77``, 0.2-0.3 steps of noise) now has
    no valid fit and is not compared. 2026-12-25, with Nielsen's damping update of the least squares: 120
    z-scores, sd 1.10, one beyond 3 (0.8 %), mean -0.01: ``ttw_ct46_77`` fits again (K = 2, R = 1), and its weave
    decay rate is 2.70 +- 0.05 1/s against the truth's 2.96 (z = -5.3, 8.7 % off, inside the 20 % of the
    realistic-log test): its channels' noise is 0.21 and 0.26 ADC steps, below the 0.3 steps under which the
    quantisation correction cannot undo the rounding (README, "The noise level of an ADC's readings").
    2026-12-25 (fourth session), robust intervals: 120 z-scores, sd 1.06, the same one beyond 3 (max 5.3; that
    log's fast term is strongly identified, so its interval is the Wald one), mean -0.03."""
    _standard_normal("white")
