"""The hit and the free-decay window on realistic logs (ttw_core.fitting.window, re-exported by ttw_core.io)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import ttw_core.fitting.window as window
import ttw_core.io as io
from ttw_core.io import LogFormatError, TrackLog

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fitting"))
from realistic_logs import log_set, make_log  # noqa: E402


def test_ttw_core_io_serves_the_new_detection():
    assert io.detect_impulse is window.detect_impulse
    assert io.free_decay_window is window.free_decay_window
    assert io.check_window is window.check_window


@pytest.mark.parametrize("noise", ["white", "ar1"])
def test_hit_and_window_on_realistic_logs(noise):
    """No torque channel; the hit at an unknown time after a quiet pre-trigger of unknown length."""
    for log, truth in log_set(12, seed=11, noise=noise):
        w = io.decay_window(log)
        pulse_end = truth.hit_time_s + truth.pulse_duration_s
        assert w.impulse.method == "signal_onset" and w.impulse.source_channel == "steer_angle"
        assert truth.hit_time_s <= w.impulse.time_s <= pulse_end + 0.01, log.name
        # measured over 54 logs: 5 ms before to 32 ms after the pulse's end
        assert -0.006 <= w.start_s - pulse_end <= 0.04, (log.name, w.start_s - pulse_end)
        assert w.stop_s - w.start_s >= 1.0 and w.stop_s <= log.time_s[-1]
        assert w.describe().startswith(f"free decay {w.start_s:.3f}")


def test_a_noisy_quantised_first_sample_is_not_the_hit():
    """Found by the coverage study: on this log the Savitzky-Golay rate's one-sided extrapolation at the record's
    first sample (quantised quiet pre-trigger) was above half the small hit's peak rate, and the hit was taken at
    t = 0. The first and last half-windows of the rate are no longer searched."""
    log, truth = make_log(10_030, "ttw_ct29", 70.0)
    imp = io.detect_impulse(log)
    assert truth.hit_time_s <= imp.time_s <= truth.hit_time_s + truth.pulse_duration_s, imp


def test_window_ends_when_only_drift_and_noise_are_left():
    log, truth = make_log(3, "ttw_ct29", 40.0, duration_s=9.0)     # weave sigma ~3 1/s: gone after ~3 s
    w = io.decay_window(log)
    assert w.stop_s < log.time_s[-1] - 2.0 and "only drift and noise follow" in w.stop_reason


def test_drift_and_capsize_creep_alone_are_not_a_hit():
    t = np.arange(4000) * 1e-3
    rng = np.random.default_rng(4)
    step = np.radians(110.0) / 4096
    creep = 0.01 * (np.exp(0.4 * t) - 1.0) + 2e-3 * t
    y = np.round((creep + 1e-4 * rng.standard_normal(t.size)) / step) * step
    with pytest.raises(ValueError, match="no response"):
        io.detect_impulse(TrackLog(t, {"steer_angle": y, "tilt_lever_angle": y}, speed_mps=20.0))


def test_window_rows_lists_dropouts_and_check_window_refuses_them():
    log, _ = make_log(5, "ttw_ct15", 60.0, duration_s=3.0)
    chans = {k: v.copy() for k, v in log.channels.items()}
    chans["tilt_lever_angle"][1500] = np.nan
    i0, i1, bad = io.window_rows(log.time_s, chans, (0.9, 2.9))
    assert bad.tolist() == [1500] and i0 == 900 and i1 == 2901
    with pytest.raises(LogFormatError) as exc:
        io.check_window(log.time_s, chans, (0.9, 2.9))
    assert (exc.value.row, exc.value.column) == (1500, "tilt_lever_angle")
