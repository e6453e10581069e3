"""The automatic Eq. 9 fit on realistic track logs (issue 11).

Logs from :mod:`realistic_logs` (the sharp71 truth integrated by DOP853 on a continuous
half-sine hit at an unknown time, quiet pre-trigger, offset, drift, 12-bit quantisation
over 110 deg, 1.5 % noise, the capsize root drifting the roll, no torque channel,
delta and phi_l). The truth's eigenvalues are computed from the model at run time.

Whether a log carries a mode at all is judged by the Cramer-Rao bound of its frequency and decay rate
(:mod:`realistic_crlb`, written apart from the fitting code): the issue's criterion (weave and wobble both
resolved within 5 % / 20 %) is required on every mode whose tolerances are at least two bounds, and a mode
that is not carried must never be resolved and confidently wrong.

Default run: a smaller set spanning 30-100 km/h and the three trails; ``-m slow``: 54
white-noise and 54 AR(1) logs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from realistic_crlb import mode_crlb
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


#: A log carries a mode when the 5 % / 20 % tolerances are at least two Cramer-Rao bounds of its frequency and
#: decay rate (realistic_crlb.mode_crlb: the window from the pulse's end, the quantisation left out).
CARRIED = (FREQ_TOL / 2, DECAY_TOL / 2)


def _assess(logs):
    """Fit every log; return (failures, successes, per-log rows).

    A failure is: no convergence; a 0 Hz, super-Nyquist or sub-half-period mode; a mode the log carries that
    is not resolved within 5 % / 20 % of the truth; a mode the log does not carry that is resolved more than
    4 of its standard errors from the truth (confidently wrong). A mode the log does not carry may be left
    unresolved or missing. A success is both modes resolved within tolerance (the issue's criterion).
    """
    bad, ok, rows = [], 0, []
    for log, truth in logs:
        fit = fit_log(log)
        bounds = mode_crlb(truth, float(log.time_s[-1]))
        if not fit.converged:
            bad.append((log.name, "not converged"))
            continue
        assert fit.window_method == "auto" and fit.window[0] > truth.hit_time_s, log.name
        for m in fit.modes:                                   # never a 0 Hz or super-Nyquist "mode"
            assert 0.0 < m.frequency_hz < 0.5 * log.sample_rate_hz, log.name
            assert m.damped_frequency_rad_s * (fit.window[1] - fit.window[0]) >= math.pi, log.name
        both = True
        for label, pole in (("weave", truth.weave), ("wobble", truth.wobble)):
            carried = bounds[label][0] <= CARRIED[0] and bounds[label][1] <= CARRIED[1]
            m = _matched(fit, pole)
            if m is None:
                both = False
                if carried:
                    bad.append((log.name, label, "not resolved", bounds[label]))
                continue
            ef, es = mode_error(m.frequency_hz, m.decay_rate_per_s, pole)
            within = ef <= FREQ_TOL and es <= DECAY_TOL
            both &= within
            z = max(abs(m.frequency_hz - pole.imag / (2 * math.pi)) / m.frequency_hz_se,
                    abs(m.decay_rate_per_s + pole.real) / m.decay_rate_per_s_se)
            if (carried and not within) or (not carried and not within and z > 4.0):
                bad.append((log.name, label, f"frequency {ef:.1%}, decay {es:.1%} off, z = {z:.1f}", bounds[label]))
        ok += both
        rows.append((log.name, both, bounds))
    return bad, ok, rows


def test_realistic_white_noise_logs_fit_automatically():
    """Default run, 6 logs at 30-100 km/h over the three trails. Measured: 5 succeed (both modes within 5 % /
    20 %); the sixth, at 30 km/h, does not carry its wobble (Cramer-Rao bound 6.2 % on its frequency)."""
    bad, ok, _ = _assess(log_set(6, seed=101, speeds_kmh=(30.0, 100.0)))
    assert bad == [], bad
    assert ok >= 5, ok


@pytest.mark.slow
def test_realistic_white_noise_logs_fit_automatically_54_logs():
    """Measured (54 logs, seed 0; again 2026-12-15 after the stall rule): 54 converge, 52 succeed (the same with
    the BIC's real terms and with every valid real term kept); 47 logs carry both modes and all 47 succeed. The two misses are wobbles the logs do
    not carry at 30 and 31 km/h (frequency bounds 6.7 % and 3.9 %). Before the issue-11 work: 35/54 converged,
    33/54 succeeded."""
    bad, ok, _ = _assess(log_set(54, seed=0))
    assert bad == [], bad
    assert ok >= 51, ok


def test_realistic_ar1_noise_logs():
    """Default run: 3 AR(1) logs (rho = 0.9, the same variance as the white noise). Measured: 2 succeed; the
    third, at 30 km/h, does not carry its wobble (frequency bound 17 %)."""
    bad, _, _ = _assess(log_set(3, seed=202, noise="ar1"))
    assert bad == [], bad


@pytest.mark.slow
def test_realistic_ar1_noise_logs_54():
    """Measured (54 logs, seed 0, 2026-12-15, after the stall rule of the least squares): 54 converge, 41 succeed.
    AR(1) noise of the same variance is 16 times denser in power at the wobble, and the wobble's frequency bound
    exceeds 5 % on 16 logs (30-51 km/h): no fit can resolve those with honest standard errors; they are reported
    unresolved or resolved within their errors. 28 logs carry both modes; all 28 succeed.

    Before the stall rule (ttw_core.fitting.varpro.STALL_CHI2) two weaves failed: ttw_ct15 at 34 km/h, 8.4 % low
    in frequency at 2.9 standard errors, and ttw_ct46 at 100 km/h, weave decay rate 26.6 % off (5.2 standard
    errors), where a second real term stood for nothing; the (K, 2) fits that stalled at a flat optimum were
    rejected as not converged, and the fit fell back to other orders. Before the ADC-aware noise level two more
    weaves failed (ttw_ct29 at 35 km/h, 5.5 % in frequency; ttw_ct46 at 48 km/h, unresolved). With the BIC's
    real terms ttw_ct46 at 88 km/h fails (weave decay rate 23 % high, 6.1 standard errors): the BIC leaves out
    the fast real root.

    The count of successes among the 26 logs that do not carry both modes depends on rounding: 41 on the
    machine of 2026-12-15, 40 on an AMD EPYC with numpy 2.4.6 and OpenBLAS 0.3.31 (2026-12-25), the carried
    28 succeeding on both; 41 on the AMD EPYC with Nielsen's damping update of the least squares (2026-12-25). The guard is the carried logs (``bad == []``) and a floor two below the first count."""
    bad, ok, _ = _assess(log_set(54, seed=0, noise="ar1"))
    assert bad == [], bad
    assert ok >= 39, ok


@pytest.mark.parametrize("every", [pytest.param(1, marks=pytest.mark.slow, id="12_logs"),
                                   pytest.param(2, id="6_logs")])
def test_joint_fit_of_delta_and_tilt_lever_helps_the_weave(every):
    """Both channels by default, with shared poles: the joint fit's weave decay rate is more precise
    (median standard error) than delta's alone or phi_l's alone, and right (median error below 10 %).
    Measured 2026-12-15 over these 12 logs at 40-95 km/h: median decay-rate error 1.0 % joint, 1.5 % delta,
    3.1 % phi_l; median standard error 0.044, 0.056 and 0.082 1/s. Over 3 logs the median rested on one log
    (ttw_ct15 at 40 km/h) whose joint fit keeps an undetermined nuisance real term (19.5 +- 46 1/s) in its
    1.4 s window: weave decay-rate SE 0.165 against 0.043 with R = 1. The default run takes every second log
    (6 logs; the slow set all 12)."""
    errs = {"joint": [], "steer_angle": [], "tilt_lever_angle": []}
    ses = {k: [] for k in errs}
    for log, truth in log_set(12, seed=303, speeds_kmh=(40.0, 95.0))[::every]:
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
