"""The automatic Eq. 9 fit on realistic track logs (issue 11).

Logs from :mod:`realistic_logs` (the sharp71 truth integrated by DOP853 on a continuous
half-sine hit at an unknown time, quiet pre-trigger, offset, drift, 12-bit quantisation
over 110 deg, 1.5 % noise, the capsize root drifting the roll, no torque channel,
delta and phi_l). The truth's eigenvalues are computed from the model at run time.

Default run: a smaller set spanning 30-100 km/h and the three trails; ``-m slow``: 54
white-noise and 54 AR(1) logs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from realistic_logs import log_set, make_log, mode_error
from ttw_core.fitting import fit_log

FREQ_TOL = 0.05
DECAY_TOL = 0.20


def _matched(fit, pole):
    """The resolved fitted mode nearest in frequency to a truth pole (within 30 %), or None."""
    f = pole.imag / (2 * math.pi)
    res = [m for m in fit.modes if m.resolved and abs(m.frequency_hz - f) < 0.3 * f]
    if not res:
        return None
    return min(res, key=lambda m: abs(m.frequency_hz - f))


def _check_white(logs):
    bad = []
    for log, truth in logs:
        fit = fit_log(log)
        assert fit.window_method == "auto" and fit.window[0] > truth.hit_time_s
        for m in fit.modes:                                   # never a 0 Hz or super-Nyquist "mode"
            assert 0.0 < m.frequency_hz < 0.5 * log.sample_rate_hz
            assert m.damped_frequency_rad_s * (fit.window[1] - fit.window[0]) >= math.pi
        for label, pole in (("weave", truth.weave), ("wobble", truth.wobble)):
            m = _matched(fit, pole)
            if not fit.converged or m is None:
                bad.append((log.name, label, "not resolved", truth.speed_kmh))
                continue
            ef, es = mode_error(m.frequency_hz, m.decay_rate_per_s, pole)
            if ef > FREQ_TOL or es > DECAY_TOL:
                bad.append((log.name, label, f"frequency {ef:.1%}, decay {es:.1%} off", truth.speed_kmh))
    return bad


def test_realistic_white_noise_logs_fit_automatically():
    """Every log converges with the weave right. The wobble (zeta 0.5-0.6, sigma 20-27 1/s: gone 0.15-0.2 s
    after the hit) is right on 5 of these 7 logs (measured; unresolved at 30 km/h on ttw_ct15 and at 53 km/h
    on ttw_ct46, where the fit took a fast real term for it). Over 54 logs (slow test): 51/54 both right."""
    bad = _check_white(log_set(7, seed=101, speeds_kmh=(30.0, 100.0)))
    assert all(b[1] == "wobble" for b in bad), bad
    assert len(bad) <= 2, bad


@pytest.mark.slow
def test_realistic_white_noise_logs_fit_automatically_54_logs():
    """Measured after the change: 54/54 converge and 51/54 resolve both modes within tolerance. The three
    misses: ttw_ct15 at 30 km/h (wobble zeta 0.6 within 3 % but unresolved, se of its decay 2.3 1/s),
    ttw_ct29 at 31 km/h (wobble frequency 5.6 % low) and ttw_ct46 at 100 km/h (weave decay 43 % high).
    Before the change (same logs): 35/54 converged, 33/54 resolved both."""
    bad = _check_white(log_set(54, seed=0))
    assert len({b[0] for b in bad}) <= 3, bad


def _check_ar1(logs):
    """AR(1) rho = 0.9 sensor noise has 4x the white noise's amplitude density at the weave and the
    wobble: the weave must still be resolved and right; a resolved wobble must agree with the truth
    within 4 of its standard errors (never a confidently wrong mode)."""
    bad, wobbles = [], 0
    for log, truth in logs:
        fit = fit_log(log)
        if not fit.converged:
            bad.append((log.name, "not converged"))
            continue
        m = _matched(fit, truth.weave)
        if m is None:
            bad.append((log.name, "weave not resolved"))
        else:
            ef, es = mode_error(m.frequency_hz, m.decay_rate_per_s, truth.weave)
            if ef > FREQ_TOL or (es > DECAY_TOL and abs(m.decay_rate_per_s + truth.weave.real)
                                 > 4 * m.decay_rate_per_s_se):
                bad.append((log.name, f"weave frequency {ef:.1%}, decay {es:.1%} off"))
        for est in fit.resolved_modes:
            if est is m:
                continue
            f_true = truth.wobble.imag / (2 * math.pi)
            z_f = (est.frequency_hz - f_true) / est.frequency_hz_se
            z_s = (est.decay_rate_per_s + truth.wobble.real) / est.decay_rate_per_s_se
            if abs(est.frequency_hz - f_true) / f_true < 0.3:
                wobbles += 1
                if abs(z_f) > 4 or abs(z_s) > 4:
                    bad.append((log.name, f"wobble off by z = {z_f:.1f}, {z_s:.1f}"))
    return bad, wobbles


def test_realistic_ar1_noise_logs():
    bad, _ = _check_ar1(log_set(2, seed=202, noise="ar1"))
    assert bad == []


@pytest.mark.slow
def test_realistic_ar1_noise_logs_54():
    """Measured after the change: 54/54 converge, 38/54 resolve weave and wobble within 5 %/20 % (before:
    31/54 and 23/54). Most misses are the wobble left unresolved, which AR(1) noise of the same variance
    (4x the amplitude density at the wobble) makes a matter of the data, not of the fit."""
    ok = 0
    logs = log_set(54, seed=0, noise="ar1")
    for log, truth in logs:
        fit = fit_log(log)
        assert fit.converged, log.name
        hits = []
        for pole in (truth.weave, truth.wobble):
            m = _matched(fit, pole)
            hits.append(m is not None and max(np.array(mode_error(m.frequency_hz, m.decay_rate_per_s, pole))
                                              / (FREQ_TOL, DECAY_TOL)) <= 1.0)
        ok += all(hits)
    assert ok >= 38, ok


def test_joint_fit_of_delta_and_tilt_lever_helps_the_weave():
    """Both channels by default, with shared poles: the joint fit's weave decay rate is more precise
    (median standard error) than delta's alone or phi_l's alone, and right (median error below 10 %).
    Measured over 12 logs at 30-100 km/h: median decay-rate error 1.4 % joint, 1.7 % delta, 3.5 % phi_l;
    median standard error 0.033, 0.040 and 0.079 1/s."""
    errs = {"joint": [], "steer_angle": [], "tilt_lever_angle": []}
    ses = {k: [] for k in errs}
    for log, truth in log_set(3, seed=303, speeds_kmh=(40.0, 95.0)):
        for key in errs:
            fit = fit_log(log) if key == "joint" else fit_log(log, channels=[key])
            if key == "joint":
                assert fit.channels == ("steer_angle", "tilt_lever_angle")
            m = _matched(fit, truth.weave)
            errs[key].append(math.inf if m is None else
                             mode_error(m.frequency_hz, m.decay_rate_per_s, truth.weave)[1])
            ses[key].append(math.inf if m is None else m.decay_rate_per_s_se)
    med_se = {k: float(np.median(v)) for k, v in ses.items()}
    assert med_se["joint"] < min(med_se["steer_angle"], med_se["tilt_lever_angle"]), med_se
    assert float(np.median(errs["joint"])) < 0.10, errs


def test_dropouts_inside_the_window_are_masked_and_noted():
    log, truth = make_log(7, "ttw_ct29", 65.0, duration_s=3.0)
    clean = fit_log(log)
    chans = {k: v.copy() for k, v in log.channels.items()}
    row = int(np.searchsorted(log.time_s, 1.5))
    chans["steer_angle"][row] = np.nan
    chans["tilt_lever_angle"][row + 40:row + 43] = np.nan
    holed = type(log)(log.time_s, chans, speed_mps=log.speed_mps, castor_trail_m=log.castor_trail_m, name="holed")
    fit = fit_log(holed)
    assert fit.window[0] < 1.5 < fit.window[1]
    note = next(n for n in fit.notes if "masked" in n)
    assert f"rows {row} (t = 1.5 s)" in note and "4 sample row(s)" in note
    assert "steer_angle" in note and "tilt_lever_angle" in note
    assert fit.converged and np.isnan(fit.residual[row - int(round(fit.window[0] * 1000)), 0])
    for a, b in zip(clean.resolved_modes, fit.resolved_modes):
        assert abs(a.frequency_hz - b.frequency_hz) < 0.2 * a.frequency_hz_se + 1e-3
