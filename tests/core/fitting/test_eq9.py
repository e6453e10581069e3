"""Unit tests of the Eq. 9 fit: exact recovery, API shapes, whiteness, errors, properties."""

from __future__ import annotations

import doctest
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

import ttw_core.fitting.eq9 as eq9_module
from eq9_reference import DT, WEAVE, WOBBLE, Mode, modal_signal, noise_sd_2pct
from ttw_core.fitting import FitResult, ModeEstimate, fit_decay, fit_log
from ttw_core.fitting.whiteness import ljung_box
from ttw_core.io import LogFormatError, TrackLog, example_log_path, read_csv

T5 = np.arange(5000) * DT


def test_docstring_example_runs():
    result = doctest.testmod(eq9_module, verbose=False)
    assert result.attempted >= 1 and result.failed == 0


def test_noiseless_record_is_recovered_exactly():
    y = modal_signal([WEAVE, WOBBLE], T5)
    fit = fit_decay(y, time_s=T5, n_modes=2)
    assert isinstance(fit, FitResult) and all(isinstance(m, ModeEstimate) for m in fit.modes)
    w, b = fit.modes                                     # sorted by frequency
    for m, ref in ((w, WEAVE), (b, WOBBLE)):
        wn = math.hypot(ref.sigma, ref.omega)
        assert_allclose(m.frequency_hz, ref.f_hz, rtol=1e-9)
        assert_allclose(m.damped_frequency_rad_s, ref.omega, rtol=1e-9)
        assert_allclose(m.decay_rate_per_s, ref.sigma, rtol=1e-8)
        assert m.real_part_per_s == -m.decay_rate_per_s
        assert_allclose(m.natural_frequency_rad_s, wn, rtol=1e-9)
        assert_allclose(m.damping_ratio, ref.sigma / wn, rtol=1e-8)
        assert_allclose(m.amplitude["signal"], ref.amp, rtol=1e-8)
        assert_allclose(m.phase_rad["signal"], ref.phase, atol=1e-8)
        assert m.pole == complex(-ref.sigma, ref.omega) or abs(m.pole - complex(-ref.sigma, ref.omega)) < 1e-7
        assert_allclose(m.complex_amplitude["signal"], ref.amp * np.exp(1j * ref.phase), rtol=1e-7)
    assert_allclose(fit.offset["signal"], 0.0, atol=1e-12)
    assert fit.r_squared == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("case", ["two_modes", "mode_and_real_term", "growing_weave_wobble_and_real_term"])
def test_automatic_order_of_a_noise_free_record_is_the_simplest_exact_one(case):
    """Noise-free records: every order at or above the truth fits them to float64 rounding (residual RMS
    1e-17 to 1e-15 of the record), so the BIC's RSS term alone would pick whichever order fits the rounding
    best. Seen on 2026-12-25 (numpy 2.4.6, OpenBLAS 0.3.31 on an AMD EPYC): the docstring example's record
    was reported with a third "mode" at 277.7 Hz. Costs below EXACT_FIT_RTOL**2 of the record's energy are
    scored as equal (ttw_core.fitting.order.cost_floor), so the smallest exact order wins."""
    t = np.arange(4000) * DT
    modes, n_real, y = {
        "two_modes": ([WEAVE, WOBBLE], 0, modal_signal([WEAVE, WOBBLE], t)),
        "mode_and_real_term": ([WOBBLE], 1, modal_signal([WOBBLE], t, offset=0.002) + 0.01 * np.exp(-4.0 * t)),
        "growing_weave_wobble_and_real_term": (
            [Mode(1.6, -0.4, 0.01, 1.0), WOBBLE], 1,
            modal_signal([Mode(1.6, -0.4, 0.01, 1.0), WOBBLE], t) + 0.004 * np.exp(-2.5 * t)),
    }[case]
    fit = fit_decay(y, time_s=t)
    assert fit.converged
    assert [round(m.frequency_hz, 9) for m in fit.modes] == sorted(round(m.f_hz, 9) for m in modes)
    assert len(fit.real_terms) == n_real, [r.decay_rate_per_s for r in fit.real_terms]


def test_real_term_growing_mode_and_drift_are_recovered():
    weave_unstable = Mode(1.6, -0.4, 0.01, 1.0)         # weave above its critical speed: growing
    t = np.arange(3000) * DT
    y = modal_signal([weave_unstable, WOBBLE], t, offset=0.003, drift=-0.001) + 0.004 * np.exp(-2.5 * t)
    fit = fit_decay(y, time_s=t, n_modes=2, n_real=1, baseline="drift")
    w, b = fit.modes
    assert_allclose([w.frequency_hz, w.decay_rate_per_s], [1.6, -0.4], rtol=1e-7, atol=1e-8)
    assert w.damping_ratio < 0
    assert_allclose([b.frequency_hz, b.decay_rate_per_s], [WOBBLE.f_hz, WOBBLE.sigma], rtol=1e-7)
    (r,) = fit.real_terms
    assert_allclose(r.decay_rate_per_s, 2.5, rtol=1e-6)
    assert_allclose(r.amplitude["signal"], 0.004, rtol=1e-6)
    assert r.real_part_per_s == -r.decay_rate_per_s
    assert_allclose([fit.offset["signal"], fit.drift_per_s["signal"]], [0.003, -0.001], rtol=1e-6)


def test_two_channels_share_poles_and_keep_their_own_amplitudes():
    tilt = [Mode(WEAVE.f_hz, WEAVE.sigma, 0.012, -0.7), Mode(WOBBLE.f_hz, WOBBLE.sigma, 0.003, 2.2)]
    data = {"steer_angle": modal_signal([WEAVE, WOBBLE], T5), "tilt_lever_angle": modal_signal(tilt, T5)}
    fit = fit_decay(data, time_s=T5, n_modes=2)
    assert fit.channels == ("steer_angle", "tilt_lever_angle")
    assert fit.units == {"steer_angle": "rad", "tilt_lever_angle": "rad"}
    assert fit.fitted_signal.shape == (5000, 2) and fit.residual.shape == (5000, 2)
    for m, s_ref, t_ref in zip(fit.modes, (WEAVE, WOBBLE), tilt):
        assert_allclose(m.amplitude["steer_angle"], s_ref.amp, rtol=1e-7)
        assert_allclose(m.amplitude["tilt_lever_angle"], t_ref.amp, rtol=1e-7)
        assert_allclose(m.phase_rad["tilt_lever_angle"], t_ref.phase, atol=1e-7)
    # the same fit from a 2-D array with names, and from a log with a channel subset
    Y = np.column_stack([data["steer_angle"], data["tilt_lever_angle"]])
    fit2 = fit_decay(Y, time_s=T5, n_modes=2, channels=["steer_angle", "tilt_lever_angle"])
    assert_allclose(fit2.theta, fit.theta, rtol=1e-9)
    log = TrackLog(T5, data, speed_mps=20.0)
    fit3 = fit_decay(log, channels=["tilt_lever_angle"], n_modes=2, window=(0.0, 4.999))
    assert fit3.channels == ("tilt_lever_angle",) and fit3.window_method == "user"
    assert_allclose(fit3.modes[1].frequency_hz, WOBBLE.f_hz, rtol=1e-7)


def test_fitted_evaluates_the_model_anywhere():
    rng = np.random.default_rng(3)
    y = modal_signal([WEAVE, WOBBLE], T5) + 0.0005 * rng.standard_normal(T5.size)
    fit = fit_decay(y, time_s=T5 + 12.0, n_modes=2)       # a record that does not start at t = 0
    assert fit.window == (12.0, pytest.approx(12.0 + 4.999))
    assert_allclose(fit.fitted(fit.time_s), fit.fitted_signal, rtol=0, atol=1e-12)
    assert_allclose(fit.observed - fit.fitted_signal, fit.residual, atol=1e-15)
    assert fit.fitted([13.0]).shape == (1, 1)
    assert_allclose(fit.residual_rms["signal"], np.sqrt(np.mean(fit.residual[:, 0] ** 2)))


def test_to_dict_is_strict_json():
    fit = fit_decay(modal_signal([WEAVE, WOBBLE], T5) + 1e-4 * np.random.default_rng(0).standard_normal(5000),
                    time_s=T5)
    d = fit.to_dict()
    text = json.dumps(d, allow_nan=False)              # no numpy types, no NaN/inf
    back = json.loads(text)
    assert back["modes"][0]["pole"].keys() == {"re", "im"}
    assert set(back["modes"][0]["complex_amplitude"]["signal"]) == {"re", "im"}
    assert back["order"]["method"] == "bic" and back["order"]["n_modes"] == 2
    assert "time_s" not in back
    full = json.loads(json.dumps(fit.to_dict(include_series=True), allow_nan=False))
    assert len(full["time_s"]) == 5000 and len(full["residual"]["signal"]) == 5000
    # infinite standard errors become null, not invalid JSON
    short = fit_decay(modal_signal([WEAVE], np.arange(200) * DT), time_s=np.arange(200) * DT, n_modes=2)
    json.dumps(short.to_dict(), allow_nan=False)


def test_whiteness_detects_a_missing_mode():
    rng = np.random.default_rng(5)
    sd = noise_sd_2pct([WEAVE, WOBBLE], T5)
    y = modal_signal([WEAVE, WOBBLE], T5) + sd * rng.standard_normal(T5.size)
    good = fit_decay(y, time_s=T5, n_modes=2)
    assert good.white and good.whiteness.p_value > 0.01 and good.whiteness.lags == 20
    bad = fit_decay(y, time_s=T5, n_modes=1)
    assert not bad.white and bad.ljung_box_pvalue < 1e-6
    assert any("not white" in n for n in bad.notes)


def test_ljung_box_against_the_formula():
    # Q = n (n + 2) sum_k rho_k^2 / (n - k), written out with loops
    x = np.random.default_rng(7).standard_normal(300)
    h = 10
    xm = x - x.mean()
    c0 = sum(v * v for v in xm)
    q_ref = 0.0
    for k in range(1, h + 1):
        rho = sum(xm[i] * xm[i + k] for i in range(len(x) - k)) / c0
        q_ref += rho ** 2 / (len(x) - k)
    q_ref *= len(x) * (len(x) + 2)
    q, p = ljung_box(x, h)
    assert_allclose(q, q_ref, rtol=1e-10)
    from scipy.stats import chi2
    assert_allclose(p, chi2.sf(q_ref, h), rtol=1e-10)
    with pytest.raises(ValueError, match="lags"):
        ljung_box(x, 0)


def test_window_shorter_than_half_a_period_is_not_resolved():
    t = np.arange(400) * DT                                  # 0.4 s of a 1 Hz mode: 0.4 periods
    y = modal_signal([Mode(1.0, 0.5, 0.02, 0.0), WOBBLE], t)
    y = y + 1e-4 * np.random.default_rng(2).standard_normal(t.size)
    fit = fit_decay(y, time_s=t, n_modes=2)
    slow = min(fit.modes, key=lambda m: m.frequency_hz)
    assert not slow.resolved and "not resolved" in slow.note
    assert fit.modes[-1].resolved


def test_fit_log_uses_the_auto_window_and_a_drift_baseline():
    log = read_csv(example_log_path())
    fit = fit_log(log)
    assert fit.window_method == "auto" and fit.baseline == "drift"
    assert fit.window[0] > 0.54 and fit.window[1] <= 3.0
    assert fit.source == "ct29_77kmh_synthetic" and fit.castor_trail_m == pytest.approx(0.029)
    # The example's header states the modes it was made with: 2.1 Hz / 1.4 1/s and 7.6 Hz / 5.5 1/s.
    (w, b) = fit.modes
    assert w.resolved and b.resolved
    assert abs(w.frequency_hz - 2.1) < 5 * w.frequency_hz_se and abs(w.decay_rate_per_s - 1.4) < 5 * w.decay_rate_per_s_se
    assert abs(b.frequency_hz - 7.6) < 5 * b.frequency_hz_se and abs(b.decay_rate_per_s - 5.5) < 5 * b.decay_rate_per_s_se
    with pytest.raises(TypeError):
        fit_log(np.zeros(10))


def test_auto_window_on_arrays_and_torque_is_not_fitted():
    t = np.arange(6000) * DT
    hit = np.where((t >= 1.0) & (t < 1.03), 10 * np.sin(np.pi * (t - 1.0) / 0.03), 0.0)
    y = np.zeros_like(t)
    for m, g in ((WEAVE, 0.05), (WOBBLE, 0.08)):
        y += np.convolve(hit, g * np.exp(-m.sigma * t) * np.sin(m.omega * t))[:t.size] * DT
    y += 1e-5 * np.random.default_rng(9).standard_normal(t.size)
    fit = fit_decay(y, time_s=t, window="auto")
    assert fit.window_method == "auto" and 1.03 <= fit.window[0] < 1.2
    assert [round(m.frequency_hz, 2) for m in fit.resolved_modes] == [2.0, 8.0]
    log = TrackLog(t, {"steer_angle": y, "steer_torque": hit}, speed_mps=15.0)
    fit = fit_decay(log)                       # a log: the auto window, from the torque
    assert fit.channels == ("steer_angle",) and fit.window[0] == pytest.approx(1.03, abs=2e-3)


# --- errors --------------------------------------------------------------------------------------

def test_bad_arguments_name_themselves():
    y = modal_signal([WEAVE], T5)
    for kwargs, word in [({"baseline": "quadratic"}, "baseline"), ({"n_modes": -1}, "n_modes"),
                         ({"n_modes": 1.5}, "n_modes"), ({"n_real": -1}, "n_real"),
                         ({"max_modes": 0}, "max_modes"), ({"alpha": 1.5}, "alpha"), ({"lags": 0}, "lags"),
                         ({"window": "middle"}, "window"), ({"window": (1.0,)}, "window")]:
        with pytest.raises(ValueError, match=word):
            fit_decay(y, time_s=T5, **kwargs)
    with pytest.raises(ValueError, match="time_s"):
        fit_decay(y)
    with pytest.raises(ValueError, match="channels"):
        fit_decay(np.column_stack([y, y]), time_s=T5, channels=["a"])
    with pytest.raises(ValueError, match="axis 0"):
        fit_decay(np.vstack([y, y]), time_s=T5)


def test_bad_records_raise_log_format_errors():
    y = modal_signal([WEAVE], T5).copy()
    y[3000] = np.nan
    # A dropout inside the window is masked (issue 11), and the notes name its row and time.
    fit = fit_decay(y, time_s=T5)
    assert any("rows 3000 (t = 3 s)" in n and "masked" in n for n in fit.notes)
    assert abs(fit.modes[0].frequency_hz - WEAVE.f_hz) < 1e-6 and np.isnan(fit.residual[3000, 0])
    with pytest.raises(LogFormatError) as exc:                 # too few finite samples is still refused
        fit_decay(np.full_like(y, np.nan), time_s=T5)
    assert exc.value.field == "window"
    fit = fit_decay(y, time_s=T5, window=(0.0, 2.9))            # the NaN is outside this window
    assert fit.n_samples == 2901
    with pytest.raises(LogFormatError, match="200"):
        fit_decay(y, time_s=T5, window=(0.0, 0.15))
    with pytest.raises(LogFormatError, match="outside"):
        fit_decay(y, time_s=T5, window=(10.0, 12.0))
    t_bad = T5.copy()
    t_bad[100] += 0.0005
    with pytest.raises(LogFormatError) as exc:
        fit_decay(modal_signal([WEAVE], T5), time_s=t_bad)
    assert exc.value.field == "time_s" and exc.value.row == 100


def test_pure_noise_finds_no_mode():
    y = 0.01 * np.random.default_rng(11).standard_normal(3000)
    fit = fit_decay(y, time_s=np.arange(3000) * DT)
    assert fit.n_modes == 0 or not any(m.resolved for m in fit.modes)


# --- properties ------------------------------------------------------------------------------------

settings_fast = settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@settings_fast
@given(scale=st.floats(1e-3, 1e3), seed=st.integers(0, 2 ** 31))
def test_property_scaling_changes_amplitudes_not_poles(scale, seed):
    rng = np.random.default_rng(seed)
    t = np.arange(3000) * DT
    y = modal_signal([WEAVE, WOBBLE], t) + 3e-4 * rng.standard_normal(t.size)
    a = fit_decay(y, time_s=t, n_modes=2)
    b = fit_decay(scale * y, time_s=t, n_modes=2)
    assert_allclose(b.theta, a.theta, rtol=1e-6)
    for ma, mb in zip(a.modes, b.modes):
        assert_allclose(mb.amplitude["signal"], scale * ma.amplitude["signal"], rtol=1e-6)
        assert_allclose(mb.amplitude_se["signal"], scale * ma.amplitude_se["signal"], rtol=1e-4)
        assert_allclose(mb.frequency_hz_se, ma.frequency_hz_se, rtol=1e-4)


@settings_fast
@given(shift=st.floats(-100.0, 100.0), seed=st.integers(0, 2 ** 31))
def test_property_time_origin_does_not_matter(shift, seed):
    rng = np.random.default_rng(seed)
    t = np.arange(3000) * DT
    y = modal_signal([WEAVE, WOBBLE], t) + 3e-4 * rng.standard_normal(t.size)
    a = fit_decay(y, time_s=t, n_modes=2)
    b = fit_decay(y, time_s=t + shift, n_modes=2)
    assert_allclose(b.theta, a.theta, rtol=1e-6)
    assert b.window[0] == pytest.approx(shift + 0.0, abs=1e-9)


@settings_fast
@given(seed=st.integers(0, 2 ** 31))
def test_property_sign_flip_shifts_phase_by_pi(seed):
    rng = np.random.default_rng(seed)
    t = np.arange(3000) * DT
    y = modal_signal([WEAVE, WOBBLE], t) + 3e-4 * rng.standard_normal(t.size)
    a = fit_decay(y, time_s=t, n_modes=2)
    b = fit_decay(-y, time_s=t, n_modes=2)
    assert_allclose(b.theta, a.theta, rtol=1e-7)
    for ma, mb in zip(a.modes, b.modes):
        d = (mb.phase_rad["signal"] - ma.phase_rad["signal"]) % (2 * np.pi)
        assert_allclose(d, np.pi, atol=1e-6)
