"""Recovery tests of the joint pulse + parameter fit, and the residual statistics."""

from __future__ import annotations

import numpy as np
import pytest

from ttw_core.io import TrackLog
from ttw_core.models import build_model
from ttw_core.params.presets import get_preset
from ttw_core.simulation import HalfSinePulse, simulate
from ttw_core.validation import fit_logs, resolve
from ttw_core.validation.jointfit import noise_sigma, quantisation_step
from ttw_core.validation.residuals import effective_samples, integrated_time, ljung_box


def _model(**overrides):
    p = get_preset("ttw_ct29")
    params = p.params.with_overrides(overrides) if overrides else p.params
    return build_model(p.model, params)


def _logs(model, cases, noise=0.01, seed=0):
    rng = np.random.default_rng(seed)
    logs = []
    for kmh, peak, start, dur in cases:
        r = simulate(model, kmh / 3.6, HalfSinePulse(peak, dur, start), duration_s=2.5, pre_trigger_s=0.3)
        ch = {}
        for name in ("steer_angle", "tilt_lever_angle"):
            y = r.outputs[name]
            ch[name] = y + noise * np.abs(y).max() * rng.standard_normal(y.size) + 0.001
        logs.append(TrackLog(time_s=r.time_s, channels=ch, speed_mps=kmh / 3.6, name=f"{kmh:.0f}kmh"))
    return logs


CASES = [(40.0, 15.0, 0.10, 0.05), (65.0, -22.0, 0.05, 0.04), (90.0, 25.0, 0.0, 0.07)]


def test_pulses_are_recovered_from_noisy_logs():
    logs = _logs(_model(), CASES)
    fit = fit_logs(_model(), logs)
    for (kmh, peak, start, dur), p in zip(CASES, fit.pulses):
        # the impulse (peak x duration) is what the response pins down best
        assert p.peak_Nm * p.duration_s == pytest.approx(peak * dur, rel=0.02)
        assert p.start_s == pytest.approx(start, abs=0.005)
        assert abs(p.peak_Nm - peak) < 5 * p.peak_Nm_se + 0.05 * abs(peak)
    # a perfect model leaves unit-variance weighted residuals
    assert fit.rss / fit.n_samples == pytest.approx(1.0, abs=0.15)


def test_shared_parameter_recovered_with_a_calibrated_standard_error():
    truth = _model(steer_damping_Nms_per_rad=12.0)
    logs = _logs(truth, CASES, seed=3)
    start = _model()
    fit = fit_logs(start, logs, free=[resolve(start, "steer_damping_Nms_per_rad")])
    v, se = fit.values["steer_damping_Nms_per_rad"], fit.se["steer_damping_Nms_per_rad"]
    assert v == pytest.approx(12.0, abs=max(4 * se, 0.05))
    assert 0 < se < 0.5


def test_unknown_parameter_names_are_rejected_naming_them():
    with pytest.raises(KeyError, match="no_such_parameter"):
        resolve(_model(), "no_such_parameter")
    with pytest.raises(KeyError, match="not enabled"):
        resolve(_model(), "frame_torsional_compliance.stiffness_Nm_per_rad")


def test_noise_level_of_white_and_quantised_records():
    rng = np.random.default_rng(0)
    t = np.linspace(0, 3, 3001)
    smooth = 0.05 * np.exp(-t) * np.sin(2 * np.pi * 1.5 * t)
    assert noise_sigma(smooth + 1e-3 * rng.standard_normal(t.size)) == pytest.approx(1e-3, rel=0.1)
    q = np.deg2rad(110.0) / 4096
    quantised = np.round((smooth + 1e-5 * rng.standard_normal(t.size)) / q) * q
    assert quantisation_step(quantised) == pytest.approx(q, rel=1e-6)
    assert noise_sigma(quantised) >= q / np.sqrt(12) * 0.99


def test_effective_samples_of_white_and_coloured_noise():
    rng = np.random.default_rng(1)
    white = rng.standard_normal(20000)
    assert integrated_time(white) == pytest.approx(1.0, abs=0.2)
    # AR(1) with a = 0.9: tau = (1 + a) / (1 - a) = 19
    ar = np.zeros(20000)
    e = rng.standard_normal(20000)
    for k in range(1, ar.size):
        ar[k] = 0.9 * ar[k - 1] + e[k]
    assert integrated_time(ar) == pytest.approx(19.0, rel=0.25)
    assert effective_samples([ar]) == pytest.approx(20000 / 19.0, rel=0.25)
    assert ljung_box(white)[1] > 0.001 and ljung_box(ar)[1] < 1e-6
