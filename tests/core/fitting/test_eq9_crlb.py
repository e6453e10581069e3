"""Monte-Carlo study: the Eq. 9 fit's scatter against the Cramer-Rao lower bound.

The issue's easy record: weave-like 2 Hz, sigma = 1.5 1/s; wobble-like 8 Hz,
sigma = 6 1/s; white noise of 2 % of the peak; 5 s at 1 kHz. The bound is computed
here (eq9_reference.crlb: complex-step Jacobian of an independently written
model, Fisher information J^T J / sigma_n^2) for the parametrisation the fit
estimates: two modes (sigma, omega, a, b) plus the offset (baseline="offset").

Acceptance (issue 4): over the seeds, std of each frequency and decay rate
within 1.2x its bound, |bias| below one std, reported standard errors within
30 % of the observed scatter. With the default run's 100 seeds the sample std is
known to about 7 %, so an efficient estimator passes 1.2x with a margin of three
of those, and a std below 0.8x the bound would mean the test itself is wrong
(nothing beats the bound). The slow set's 2000 seeds hold it to 1.1x
(``test_large_study_within_1p1_crlb``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from eq9_reference import DT, WEAVE, WOBBLE, Mode, crlb, modal_signal, noise_sd_2pct
from montecarlo import seed_counts
from ttw_core.fitting import fit_decay

N_SEEDS = 100
T = np.arange(5000) * DT
NOISE = noise_sd_2pct([WEAVE, WOBBLE], T)
CLEAN = modal_signal([WEAVE, WOBBLE], T)
TRUTH = np.array([WEAVE.f_hz, WEAVE.sigma, WOBBLE.f_hz, WOBBLE.sigma])
NAMES = ("weave f", "weave sigma", "wobble f", "wobble sigma")


def run_study(n_seeds, seed0=0):
    est, se, white = [], [], []
    for seed in range(seed0, seed0 + n_seeds):
        y = CLEAN + NOISE * np.random.default_rng(seed).standard_normal(T.size)
        fit = fit_decay(y, time_s=T, n_modes=2)
        assert fit.converged
        w, b = fit.modes
        est.append([w.frequency_hz, w.decay_rate_per_s, b.frequency_hz, b.decay_rate_per_s])
        se.append([w.frequency_hz_se, w.decay_rate_per_s_se, b.frequency_hz_se, b.decay_rate_per_s_se])
        white.append(fit.white)
    return np.array(est), np.array(se), np.array(white)


@pytest.fixture(scope="module")
def study():
    return run_study(N_SEEDS)


@pytest.fixture(scope="module")
def bound():
    return np.ravel(crlb([[WEAVE, WOBBLE]], T, NOISE, nb=1))


def test_bound_sanity(bound):
    # Reference magnitudes of the bound itself (computed with this file's record):
    # the frequencies to ~1e-3 Hz and ~1e-2 Hz, the decay rates to ~1e-2 and ~1e-1 1/s.
    assert 5e-4 < bound[0] < 2e-3 and 5e-3 < bound[2] < 2e-2
    assert 4e-3 < bound[1] < 2e-2 and 4e-2 < bound[3] < 2e-1
    # Estimating the (zero) offset costs almost nothing here: the modes decay well
    # inside the record.
    no_offset = np.ravel(crlb([[WEAVE, WOBBLE]], T, NOISE, nb=0))
    np.testing.assert_allclose(no_offset, bound, rtol=0.05)


def test_scatter_within_1p2_crlb(study, bound):
    est, _, _ = study
    ratio = est.std(axis=0, ddof=1) / bound
    for name, r in zip(NAMES, ratio):
        assert 0.8 < r < 1.2, f"{name}: std / CRLB = {r:.3f}"


def test_bias_below_one_std(study):
    est, _, _ = study
    bias = est.mean(axis=0) - TRUTH
    std = est.std(axis=0, ddof=1)
    for name, b, s in zip(NAMES, bias, std):
        assert abs(b) < s, f"{name}: bias {b:.3g}, std {s:.3g}"


def test_reported_standard_errors_match_the_scatter(study):
    est, se, _ = study
    ratio = np.median(se, axis=0) / est.std(axis=0, ddof=1)
    for name, r in zip(NAMES, ratio):
        assert 0.7 < r < 1.3, f"{name}: reported SE / observed std = {r:.3f}"


def test_whiteness_false_alarm_rate(study):
    # alpha = 0.01: about 2 of 200 white-noise records flagged; allow up to 5 %.
    _, _, white = study
    assert white.mean() >= 0.95


@seed_counts(5, 40)
def test_order_selection_picks_two_modes(n_seeds):
    """BIC picks K = 2 on >= 95 % of the records (40 seeds in the slow set; 5 in the default run, where it
    must be every record)."""
    ks = []
    for seed in range(n_seeds):
        y = CLEAN + NOISE * np.random.default_rng(10_000 + seed).standard_normal(T.size)
        fit = fit_decay(y, time_s=T)
        ks.append(fit.n_modes)
        assert fit.order.method == "bic"
    assert np.mean(np.array(ks) == 2) >= 0.95, ks


@seed_counts(40, 80)
def test_joint_two_channel_fit_at_the_bound(n_seeds):
    """delta and phi_l see the same poles: a joint fit with per-channel noise reaches the joint bound.

    80 seeds (slow set): the sample std is known to about 8 %, and each ratio must lie in 0.75-1.25; 40 seeds
    (default run): about 11 %, 0.7-1.3."""
    tilt = [Mode(WEAVE.f_hz, WEAVE.sigma, 0.015, -1.2), Mode(WOBBLE.f_hz, WOBBLE.sigma, 0.002, 2.0)]
    clean2 = modal_signal(tilt, T)
    noise2 = 3 * 0.02 * float(np.max(np.abs(clean2)))     # a noisier tilt-lever channel
    est = []
    for seed in range(n_seeds):
        rng = np.random.default_rng(20_000 + seed)
        Y = np.column_stack([CLEAN + NOISE * rng.standard_normal(T.size),
                             clean2 + noise2 * rng.standard_normal(T.size)])
        fit = fit_decay(Y, time_s=T, n_modes=2, channels=["steer_angle", "tilt_lever_angle"])
        w, b = fit.modes
        est.append([w.frequency_hz, w.decay_rate_per_s, b.frequency_hz, b.decay_rate_per_s])
    est = np.array(est)
    joint = np.ravel(crlb([[WEAVE, WOBBLE], tilt], T, [NOISE, noise2], nb=1))
    single = np.ravel(crlb([[WEAVE, WOBBLE]], T, NOISE, nb=1))
    assert np.all(joint < single)          # the second channel adds information
    ratio = est.std(axis=0, ddof=1) / joint
    lo, hi = (0.75, 1.25) if n_seeds >= 80 else (0.7, 1.3)
    for name, r in zip(NAMES, ratio):
        assert lo < r < hi, f"{name}: std / joint CRLB = {r:.3f}"


@pytest.mark.slow
def test_large_study_within_1p1_crlb(bound):
    est, se, white = run_study(2000, seed0=100_000)
    ratio = est.std(axis=0, ddof=1) / bound
    assert np.all(ratio < 1.1) and np.all(ratio > 0.9), ratio
    assert np.all(np.abs(est.mean(axis=0) - TRUTH) < 0.2 * est.std(axis=0, ddof=1))
    r_se = np.median(se, axis=0) / est.std(axis=0, ddof=1)
    assert np.all(np.abs(r_se - 1) < 0.1), r_se
    assert 0.97 <= white.mean() <= 1.0
    assert math.isfinite(float(np.sum(est)))
