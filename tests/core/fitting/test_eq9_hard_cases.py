"""The hard-case suite of issue 4, each with its success criterion stated next to it.

"Matched" (eq9_reference.matches): every true mode has its own resolved estimate
(nearest in frequency) within 5 Cramer-Rao standard deviations in both frequency
and decay rate, the bound computed in the test for the record at hand. Success
rates are required to be >= 95 % over the seeds (the benchmark prints them for
more seeds, next to scipy's curve_fit).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from eq9_reference import DT, WEAVE, WOBBLE, Mode, crlb, matches, modal_signal, noise_sd_2pct
from montecarlo import seed_counts
from ttw_core.fitting import fit_decay, fit_log
from ttw_core.io import TrackLog

T5 = np.arange(5000) * DT
CLOSE = Mode(2.2, 1.2, 0.020, -1.0)        # 10 % above the weave in frequency
THIRD = Mode(4.5, 3.0, 0.010, 2.0)         # a third mode for the unknown-order case


def noisy(modes, t, seed, sd, offset=0.0, drift=0.0):
    return modal_signal(modes, t, offset, drift) + sd * np.random.default_rng(seed).standard_normal(t.size)


def success_rate(flags):
    flags = np.asarray(flags, dtype=bool)
    return flags.mean()


@seed_counts(20, 40)
def test_two_modes_ten_percent_apart(n_seeds):
    """Criterion: both modes matched in >= 95 % of 40 seeds (the default run: 20); scatter no worse than 1.6x
    the bound."""
    modes = [WEAVE, CLOSE]
    sd = noise_sd_2pct(modes, T5)
    bound = crlb([modes], T5, sd, nb=1)
    ok, est = [], []
    for seed in range(n_seeds):
        fit = fit_decay(noisy(modes, T5, seed, sd), time_s=T5, n_modes=2)
        ok.append(matches(modes, fit.modes, bound))
        est.append([m.frequency_hz for m in fit.modes] + [m.decay_rate_per_s for m in fit.modes])
    assert success_rate(ok) >= 0.95
    # Here the bound is not quite attained at this SNR (the benchmark shows curve_fit at the same
    # least-squares optimum, i.e. the same scatter): a regression guard, not the CRLB claim.
    ratio = np.std(est, axis=0, ddof=1) / np.array([bound[0][0], bound[1][0], bound[0][1], bound[1][1]])
    assert np.all(ratio < 1.6), ratio


@seed_counts(5, 20)
def test_two_close_modes_order_chosen_automatically(n_seeds):
    """Criterion: K = 2 chosen and both matched in >= 90 % of 20 seeds (a merged single mode is the failure);
    the default run, 5 seeds (all of them)."""
    modes = [WEAVE, CLOSE]
    sd = noise_sd_2pct(modes, T5)
    bound = crlb([modes], T5, sd, nb=1)
    ok = []
    for seed in range(100, 100 + n_seeds):
        fit = fit_decay(noisy(modes, T5, seed, sd), time_s=T5)
        ok.append(fit.n_modes == 2 and matches(modes, fit.modes, bound))
    assert success_rate(ok) >= 0.9


def test_offset_and_linear_drift():
    """Criterion: modes matched in >= 95 % of 40 seeds with baseline="drift"; offset and drift within
    4 reported SE of the truth in >= 95 %."""
    offset, drift = 0.005, 0.002
    modes = [WEAVE, WOBBLE]
    sd = noise_sd_2pct(modes, T5)
    bound = crlb([modes], T5, sd, nb=2, baselines=[(offset, drift)])
    ok, base_ok = [], []
    for seed in range(40):
        fit = fit_decay(noisy(modes, T5, seed, sd, offset, drift), time_s=T5, n_modes=2, baseline="drift")
        ok.append(matches(modes, fit.modes, bound))
        base_ok.append(abs(fit.offset["signal"] - offset) < 4 * fit.offset_se["signal"]
                       and abs(fit.drift_per_s["signal"] - drift) < 4 * fit.drift_per_s_se["signal"])
    assert success_rate(ok) >= 0.95
    assert success_rate(base_ok) >= 0.95


def test_snr_10_db():
    """Criterion: modes matched in >= 95 % of 40 seeds at SNR = 10 dB (noise power = mean signal power / 10)."""
    modes = [WEAVE, WOBBLE]
    sd = math.sqrt(float(np.mean(modal_signal(modes, T5) ** 2)) / 10.0)
    bound = crlb([modes], T5, sd, nb=1)
    ok = [matches(modes, fit_decay(noisy(modes, T5, seed, sd), time_s=T5, n_modes=2).modes, bound)
          for seed in range(40)]
    assert success_rate(ok) >= 0.95


PRE_S, PULSE_S = 1.0, 0.04


def impulse_record(seed):
    """Quiet pre-trigger (1 s), a 40 ms half-sine hit, 5 s of decay, offset + drift, 2 % noise; no torque."""
    n = 6000
    t = np.arange(n) * DT
    pulse = np.where((t >= PRE_S) & (t < PRE_S + PULSE_S), np.sin(np.pi * (t - PRE_S) / PULSE_S), 0.0)
    clean = np.zeros(n)
    for m, gain in ((WEAVE, 0.8), (WOBBLE, 1.2)):
        clean += np.convolve(pulse, gain * np.exp(-m.sigma * t) * np.sin(m.omega * t))[:n] * DT
    sd = 0.02 * float(np.max(np.abs(clean)))
    y = clean + 0.002 + 0.0008 * t + sd * np.random.default_rng(seed).standard_normal(n)
    return t, y, clean, sd


@seed_counts(8, 30)
def test_impulse_inside_the_record_with_the_automatic_window(n_seeds):
    """Criterion: the auto window starts after the hit ended (t >= 1.04 s) and within 0.2 s of it, and the
    modes are matched in >= 95 % of 30 seeds (the default run: 8); the bound is computed for each seed's window, with the true
    amplitudes and phases at its start (least squares on the noiseless free decay)."""
    ok = []
    for seed in range(n_seeds):
        t, y, clean, sd = impulse_record(seed)
        log = TrackLog(t, {"steer_angle": y}, speed_mps=77 / 3.6, castor_trail_m=0.029)
        fit = fit_log(log)
        start, stop = fit.window
        assert fit.window_method == "auto"
        assert PRE_S + PULSE_S <= start <= PRE_S + PULSE_S + 0.2
        sel = (t >= start - 1e-9) & (t <= stop + 1e-9)
        tau = t[sel] - t[sel][0]
        cols = []
        for m in (WEAVE, WOBBLE):
            cols += [np.exp(-m.sigma * tau) * np.cos(m.omega * tau), np.exp(-m.sigma * tau) * np.sin(m.omega * tau)]
        coef = np.linalg.lstsq(np.column_stack(cols), clean[sel], rcond=None)[0]
        assert np.allclose(np.column_stack(cols) @ coef, clean[sel], atol=1e-12)   # a free decay indeed
        truth = [Mode(m.f_hz, m.sigma, math.hypot(coef[2 * k], coef[2 * k + 1]),
                      math.atan2(-coef[2 * k + 1], coef[2 * k])) for k, m in enumerate((WEAVE, WOBBLE))]
        bound = crlb([truth], tau, sd, nb=2)
        ok.append(matches(truth, fit.modes, bound))
        assert fit.speed_mps == pytest.approx(77 / 3.6)
    assert success_rate(ok) >= 0.95


@seed_counts(4, 20)
@pytest.mark.parametrize("modes", [[WEAVE], [WEAVE, WOBBLE], [WEAVE, THIRD, WOBBLE]], ids=["1", "2", "3"])
def test_unknown_order_is_chosen(modes, n_seeds):
    """Criterion: the true K (1, 2 or 3) chosen by BIC and every mode matched in >= 95 % of 20 seeds; the
    default run, 4 seeds (all of them)."""
    sd = noise_sd_2pct(modes, T5)
    bound = crlb([modes], T5, sd, nb=1)
    ok = []
    for seed in range(n_seeds):
        fit = fit_decay(noisy(modes, T5, 300 + seed, sd), time_s=T5)
        ok.append(fit.n_modes == len(modes) and matches(modes, fit.modes, bound))
    assert success_rate(ok) >= 0.95


T_SHORT = np.arange(250) * DT      # 0.25 s: half a weave period


@seed_counts(20, 40)
def test_short_record_says_not_resolved(n_seeds):
    """Criterion (0.25 s record, 2 modes asked for): the 8 Hz mode resolved and matched in >= 95 % of
    40 seeds (the default run: 20), and the 2 Hz mode never reported as resolved. The bound shows why: over 0.25 s the weave's
    frequency is known only to ~30 % and its decay rate to ~7 1/s, the wobble's to ~1.5 % and ~0.8 1/s."""
    modes = [WEAVE, WOBBLE]
    sd = noise_sd_2pct(modes, T5)
    bound = crlb([modes], T_SHORT, sd, nb=1)
    assert bound[0][0] / WEAVE.f_hz > 0.2 and bound[0][1] > 3.0
    assert bound[1][0] / WOBBLE.f_hz < 0.03
    fast_ok = []
    for seed in range(n_seeds):
        fit = fit_decay(noisy(modes, T_SHORT, seed, sd), time_s=T_SHORT, n_modes=2)
        slow_claims = [m for m in fit.modes if m.resolved and m.frequency_hz < 5.0]
        assert not slow_claims, [(m.frequency_hz, m.decay_rate_per_s) for m in slow_claims]
        unresolved = [m for m in fit.modes if not m.resolved]
        assert unresolved and all(m.note.startswith("not resolved") for m in unresolved)
        assert any("not resolved" in n for n in fit.notes)
        fast_ok.append(matches([WOBBLE], fit.modes, [bound[1]]))
    assert success_rate(fast_ok) >= 0.95


@seed_counts(5, 20)
def test_short_record_with_automatic_order_reports_no_wrong_number(n_seeds):
    """Criterion: with K chosen automatically, every mode reported as resolved matches a true mode within
    5 CRLB sd, in every one of 20 seeds (the default run: 5)."""
    modes = [WEAVE, WOBBLE]
    sd = noise_sd_2pct(modes, T5)
    bound = crlb([modes], T_SHORT, sd, nb=1)
    for seed in range(n_seeds):
        fit = fit_decay(noisy(modes, T_SHORT, 500 + seed, sd), time_s=T_SHORT)
        for m in fit.resolved_modes:
            k = int(np.argmin([abs(m.frequency_hz - x.f_hz) for x in modes]))
            assert abs(m.frequency_hz - modes[k].f_hz) <= 5 * bound[k][0]
            assert abs(m.decay_rate_per_s - modes[k].sigma) <= 5 * bound[k][1]
