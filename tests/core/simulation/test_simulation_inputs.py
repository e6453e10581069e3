"""Torque inputs and the sample grid (ttw_core.simulation.inputs)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from ttw_core.simulation import HalfSinePulse, RectangularPulse, SampledTorque, sample_torque, time_grid
from ttw_core.simulation.inputs import MAX_SAMPLES


# -- pulses ----------------------------------------------------------------------------

def test_half_sine_shape():
    p = HalfSinePulse(20.0, 0.05, start_s=0.1)
    t = np.array([0.0, 0.1, 0.1125, 0.125, 0.15, 0.2])
    assert_allclose(p.torque(t), [0.0, 0.0, 20.0 * math.sin(math.pi / 4), 20.0, 0.0, 0.0], atol=1e-12)
    assert p.end_s == pytest.approx(0.15)
    # impulse of a half-sine: 2 peak T / pi
    tt = np.linspace(0.0, 0.3, 300_001)
    assert_allclose(np.trapezoid(p.torque(tt), tt), 2 * 20.0 * 0.05 / math.pi, rtol=1e-8)


def test_rectangular_pulse_covers_whole_samples():
    """At 1 kHz a 0.05 s pulse from t = 0 covers exactly samples 0 ... 49 (half-open interval)."""
    t = time_grid(0.2, 1000.0, 0.01)
    u = RectangularPulse(3.0, 0.05).torque(t)
    on = np.flatnonzero(u)
    assert_allclose(t[on[[0, -1]]], [0.0, 0.049], atol=1e-12)
    assert on.size == 50 and np.all(u[on] == 3.0)


def test_pulses_are_frozen_and_validated():
    p = HalfSinePulse(1, 2)
    assert isinstance(p.peak_Nm, float)
    with pytest.raises(Exception):
        p.peak_Nm = 3.0  # frozen
    for cls in (HalfSinePulse, RectangularPulse):
        with pytest.raises(ValueError, match="duration_s"):
            cls(1.0, 0.0)
        with pytest.raises(ValueError, match="duration_s"):
            cls(1.0, -0.1)
        with pytest.raises(ValueError, match="peak_Nm"):
            cls(float("nan"), 0.1)
        with pytest.raises(ValueError, match="start_s"):
            cls(1.0, 0.1, start_s=float("inf"))
        with pytest.raises(ValueError, match="peak_Nm"):
            cls("big", 0.1)


def test_sampled_torque_interpolates_and_is_zero_outside():
    s = SampledTorque([0.0, 0.01, 0.02], [0.0, 4.0, 0.0])
    assert_allclose(s.torque([-0.01, 0.0, 0.005, 0.015, 0.02, 0.03]), [0, 0, 2, 2, 0, 0], atol=1e-12)
    assert not s.time_s.flags.writeable and not s.torque_Nm.flags.writeable


@pytest.mark.parametrize("time_s, torque_Nm, field", [
    ([0.0, 0.1, 0.2], [1.0, 2.0], "torque_Nm"),
    ([0.0, 0.1], [1.0, 2.0, 3.0], "torque_Nm"),
    ([0.0, 0.1, 0.1], [1.0, 2.0, 3.0], "time_s"),
    ([0.0, 0.2, 0.1], [1.0, 2.0, 3.0], "time_s"),
    ([0.0, float("nan")], [1.0, 2.0], "time_s"),
    ([0.0, 0.1], [1.0, float("inf")], "torque_Nm"),
    ([0.0], [1.0], "time_s"),
    ([[0.0, 0.1]], [[1.0, 2.0]], "time_s"),
    (["a", "b"], [1.0, 2.0], "time_s"),
])
def test_sampled_torque_rejects(time_s, torque_Nm, field):
    with pytest.raises(ValueError, match=field):
        SampledTorque(time_s, torque_Nm)


# -- grid ------------------------------------------------------------------------------

def test_time_grid_convention():
    """t = 0 is the trigger; the record runs from -pre_trigger_s to duration_s, both ends sampled."""
    t = time_grid(10.0, 1000.0)
    assert t.size == 10_001 and t[0] == 0.0 and t[-1] == pytest.approx(10.0)
    t = time_grid(1.0, 1000.0, pre_trigger_s=0.2)
    assert t.size == 1201 and t[0] == pytest.approx(-0.2) and t[-1] == pytest.approx(1.0)
    assert np.count_nonzero(t == 0.0) == 1
    assert_allclose(np.diff(t), 1e-3, rtol=1e-9)
    # pre-trigger is rounded to whole samples; the end is at or before duration_s
    t = time_grid(0.0105, 1000.0, pre_trigger_s=0.0024)
    assert t[0] == pytest.approx(-0.002) and t[-1] == pytest.approx(0.010)


@pytest.mark.parametrize("kwargs, field", [
    (dict(duration_s=0.0, sample_rate_hz=1000.0), "duration_s"),
    (dict(duration_s=-1.0, sample_rate_hz=1000.0), "duration_s"),
    (dict(duration_s=float("nan"), sample_rate_hz=1000.0), "duration_s"),
    (dict(duration_s=float("inf"), sample_rate_hz=1000.0), "duration_s"),
    (dict(duration_s=1e-4, sample_rate_hz=1000.0), "duration_s"),      # shorter than one sample
    (dict(duration_s=1.0, sample_rate_hz=0.0), "sample_rate_hz"),
    (dict(duration_s=1.0, sample_rate_hz=-5.0), "sample_rate_hz"),
    (dict(duration_s=1.0, sample_rate_hz=float("nan")), "sample_rate_hz"),
    (dict(duration_s=1.0, sample_rate_hz="fast"), "sample_rate_hz"),
    (dict(duration_s=1.0, sample_rate_hz=1000.0, pre_trigger_s=-0.1), "pre_trigger_s"),
    (dict(duration_s=1.0, sample_rate_hz=1000.0, pre_trigger_s=float("nan")), "pre_trigger_s"),
    (dict(duration_s=10_001.0, sample_rate_hz=1000.0), "sample_rate_hz"),   # 10 000 002 samples
    (dict(duration_s=1.0, sample_rate_hz=1e300), "sample_rate_hz"),
])
def test_time_grid_rejects(kwargs, field):
    with pytest.raises(ValueError, match=field):
        time_grid(**kwargs)


def test_time_grid_sample_limit():
    """10 000 s at 1 kHz is 10 000 001 samples: one more than the limit (checked before allocating)."""
    assert MAX_SAMPLES == 10_000_000
    with pytest.raises(ValueError, match="10,000,000"):
        time_grid(MAX_SAMPLES / 1000.0, 1000.0)


# -- sampling a torque on the grid -------------------------------------------------------

def test_sample_torque_accepts_inputs_series_and_none():
    t = time_grid(0.01, 1000.0)
    assert_allclose(sample_torque(None, t), np.zeros(11))
    series = np.linspace(0.0, 1.0, 11)
    assert_allclose(sample_torque(series, t), series)
    assert_allclose(sample_torque(list(series), t), series)
    assert_allclose(sample_torque(RectangularPulse(2.0, 0.005), t), [2.0] * 5 + [0.0] * 6)


@pytest.mark.parametrize("torque", [
    np.zeros(10), np.zeros(12), np.zeros((11, 1)), 5.0, "pulse", {"peak_Nm": 1.0},
    np.r_[np.zeros(10), np.nan], [object()] * 11,
])
def test_sample_torque_rejects(torque):
    t = time_grid(0.01, 1000.0)
    with pytest.raises(ValueError, match="torque"):
        sample_torque(torque, t)


def test_sample_torque_rejects_bad_custom_input():
    class Bad:
        def torque(self, t):
            return np.full(np.shape(t), np.nan)

    class WrongShape:
        def torque(self, t):
            return np.zeros(3)

    t = time_grid(0.01, 1000.0)
    with pytest.raises(ValueError, match="torque.*not finite"):
        sample_torque(Bad(), t)
    with pytest.raises(ValueError, match="torque.*shape"):
        sample_torque(WrongShape(), t)
