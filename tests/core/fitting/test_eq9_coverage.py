"""Coverage of the Eq. 9 fit's 95 % intervals on white and on coloured (AR(1), rho = 0.9) noise.

A cheap synthetic, written here without the fitting code: two damped modes like the
weave and the wobble of the TTW (1.4 Hz, sigma 2.0 1/s; 5.6 Hz, sigma 15 1/s) plus an
offset, 3 s at 1 kHz, Gaussian noise of 1.5 % of the peak, white or AR(1) with the
same marginal variance. Over many seeds the interval ``estimate +- 1.96 se`` of each
frequency and decay rate must contain the truth 90-98 % of the time.

Measured on this synthetic before the AR noise model (ordinary least squares, white-noise
errors): on AR(1) noise the standard errors were 0.15-0.22 of the scatter and the intervals
covered the truth 34-38 % of the time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ttw_core.fitting import fit_decay, fit_log

DT = 1e-3
T = np.arange(3000) * DT
MODES = ((1.4, 2.0, 0.02, 0.4), (5.6, 15.0, 0.015, -1.1))     # (f Hz, sigma 1/s, amplitude rad, phase rad)


def _record(seed: int, rho: float) -> np.ndarray:
    rng = np.random.default_rng(seed)
    y = 0.003 + sum(a * np.exp(-s * T) * np.cos(2 * math.pi * f * T + ph) for f, s, a, ph in MODES)
    sd = 0.015 * float(np.max(np.abs(y)))
    w = rng.normal(0.0, sd * math.sqrt(1.0 - rho ** 2), T.size)
    e = np.empty(T.size)
    e[0] = rng.normal(0.0, sd)
    for i in range(1, T.size):
        e[i] = rho * e[i - 1] + w[i]
    return y + e


def _coverage(n_seeds: int, rho: float, noise_model: str = "ar", seed0: int = 0):
    hits = np.zeros((2, 2))
    est = []
    for seed in range(seed0, seed0 + n_seeds):
        fit = fit_decay(_record(seed, rho), time_s=T, n_modes=2, n_real=0, noise_model=noise_model)
        assert fit.converged
        row = []
        for k, (f, s, _, _) in enumerate(MODES):
            m = fit.modes[k]
            hits[k, 0] += abs(m.frequency_hz - f) <= 1.96 * m.frequency_hz_se
            hits[k, 1] += abs(m.decay_rate_per_s - s) <= 1.96 * m.decay_rate_per_s_se
            row += [m.frequency_hz, m.decay_rate_per_s, m.frequency_hz_se, m.decay_rate_per_s_se]
        est.append(row)
    est = np.array(est)
    scatter = est[:, [0, 1, 4, 5]].std(axis=0)
    mean_se = est[:, [2, 3, 6, 7]].mean(axis=0)
    return hits / n_seeds, mean_se / scatter


@pytest.mark.parametrize("rho", [0.0, 0.9], ids=["white", "ar1_rho0.9"])
def test_95_percent_intervals_cover_the_truth(rho):
    cover, se_over_scatter = _coverage(200, rho)
    assert np.all(cover >= 0.90) and np.all(cover <= 0.98), cover
    assert np.all(se_over_scatter > 0.8) and np.all(se_over_scatter < 1.25), se_over_scatter


def test_ordinary_least_squares_on_coloured_noise_is_flagged_inflated_and_less_precise():
    """``noise_model="white"`` (OLS) on AR(1) noise: the residuals are flagged, the standard errors inflated
    by sqrt(N / N_eff) (not left at the 0.23-0.28 of the scatter the issue measured), and the default fit
    uses the AR noise model instead."""
    y = _record(5, 0.9)
    ols = fit_decay(y, time_s=T, n_modes=2, n_real=0, noise_model="white")
    gls = fit_decay(y, time_s=T, n_modes=2, n_real=0)
    note = next(n for n in ols.notes if "inflated" in n)
    assert float(note.split("sqrt(N / N_eff) = ")[1].split()[0]) > 2.0
    assert any("AR(1)" in n or "AR(2)" in n for n in gls.notes)
    assert not any("inflated" in n for n in gls.notes)


# --- the realistic generator (tests/core/fitting/realistic_logs.py) --------------------------------------------
# One vehicle and speed whose weave and wobble every log carries (the wobble's Cramer-Rao bound on frequency is
# about 1 % with white and 2 % with AR(1) noise), many logs: each seed draws its own hit (time, size, sign and
# length), offset, drift and noise. The fit is the automatic one (window, order, real terms, noise model).
REALISTIC = ("ttw_ct29", 70.0)


def _realistic_coverage(n_seeds: int, noise: str, seed0: int = 0):
    """(2, 2) fraction of logs whose 95 % interval contains the truth (rows weave, wobble; columns frequency,
    decay rate); a mode the fit did not find counts as not covered."""
    from realistic_logs import make_log

    hits = np.zeros((2, 2))
    for seed in range(seed0, seed0 + n_seeds):
        log, truth = make_log(10_000 + seed, *REALISTIC, noise=noise)
        fit = fit_log(log)
        assert fit.converged, (seed, fit.notes)
        for k, pole in enumerate((truth.weave, truth.wobble)):
            f, s = pole.imag / (2 * math.pi), -pole.real
            near = [m for m in fit.modes if abs(m.frequency_hz - f) < 0.3 * f]
            if not near:
                continue
            m = min(near, key=lambda m: abs(m.frequency_hz - f))
            hits[k, 0] += abs(m.frequency_hz - f) <= 1.96 * m.frequency_hz_se
            hits[k, 1] += abs(m.decay_rate_per_s - s) <= 1.96 * m.decay_rate_per_s_se
    return hits / n_seeds


@pytest.mark.parametrize("noise", ["white", "ar1"])
def test_realistic_logs_95_percent_intervals_small(noise):
    """Default run: 10 logs; every interval must cover the truth on at least 6 (plain least-squares errors on
    AR(1) noise covered 34-38 %; the measured coverage over 200 logs is in the slow test). With a true coverage
    of 0.85, fewer than 6 of 10 happens with probability 0.0014 per interval."""
    cover = _realistic_coverage(10, noise, seed0=500)
    assert np.all(cover >= 0.6), cover


@pytest.mark.slow
@pytest.mark.parametrize("noise", [
    # Measured 2026-12-25 (fourth session) over these 200 logs (frequency / decay rate), with the intervals robust
    # to a weakly identified real term (ttw_core.fitting.weakid; widened on 12 % of the logs): weave 96.5 / 95.5 %,
    # wobble 93 / 95 %. Before it (Wald intervals at the estimate): weave 96 / 95 %, wobble 91.5 / 94 %.
    "white",
    # Measured 2026-12-25 (fourth session) over these 200 logs, robust intervals (widened on 91 % of the logs):
    # weave 95 / 95 %, wobble 96.5 / 92 % (95.5 / 97.5 % and 96.5 / 92 % with a first grid that also held rates
    # below the modes' envelopes). With the Wald intervals at the estimate the target was not met:
    # weave 90 / 89.5 %, wobble 93.5 / 85.5 % (a strict xfail until then). Where the fit lost the fast real root
    # (31.1 1/s) the Wald wobble decay-rate intervals covered 77 % (z mean -0.6 to -0.9): a fit that lands
    # anywhere along the flat direction of a weakly identified rate. Still short: the 10 fits that hold no real term
    # in the fast band and none weak (one slow term, the fast root left out): wobble 70 / 60 %.
    "ar1",
])
def test_realistic_logs_95_percent_intervals_200_seeds(noise):
    cover = _realistic_coverage(200, noise)
    assert np.all(cover >= 0.90) and np.all(cover <= 0.98), cover
