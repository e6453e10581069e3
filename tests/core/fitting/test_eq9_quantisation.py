"""The quantisation-bias correction of the Eq. 9 fit (``ttw_core.fitting.quantisation``, issue 11).

A reading ``q = step * round((mu + e) / step)`` with noise ``e`` well below a step is a biased measurement of
``mu``. The expected reading is checked against a Monte-Carlo simulation of the quantiser (no shared code), the
noise estimate against the sd that made the readings, and the correction on the realistic log where it matters
(``ttw_ct46`` at 92 km/h, AR(1) noise: the tilt-lever channel's noise is about 0.2 steps).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from realistic_logs import PRESETS, make_log
from ttw_core.fitting import fit_log
from ttw_core.fitting.quantisation import Quantiser, detect_step, expected_reading, noise_sd_mle

STEP = math.radians(110.0) / 2 ** 12


@pytest.mark.parametrize("noise_steps", [0.12, 0.3, 0.7])
def test_expected_reading_matches_a_simulated_quantiser(noise_steps):
    rng = np.random.default_rng(3)
    mu = np.linspace(-2.3, 1.9, 41) * STEP + 0.25 * STEP
    draws = 40_000
    q = np.round((mu[None, :] + rng.normal(0.0, noise_steps * STEP, (draws, mu.size))) / STEP) * STEP
    mc, mc_se = q.mean(axis=0), q.std(axis=0) / math.sqrt(draws)
    got = expected_reading(mu, Quantiser(STEP, 0.0), noise_steps * STEP)
    assert np.all(np.abs(got - mc) <= 4.0 * mc_se + 1e-6 * STEP), np.max(np.abs(got - mc) / mc_se)
    if noise_steps < 0.2:                       # the bias is real there, so the check above is not vacuous
        assert np.max(np.abs(mc - mu)) > 0.2 * STEP


@pytest.mark.parametrize("noise_steps", [0.15, 0.4, 0.8])
@pytest.mark.parametrize("signal", ["sweeping", "dwelling"])
def test_noise_sd_from_the_readings_of_a_known_signal(noise_steps, signal):
    """Within 5 % of the sd that made the readings, whether the signal sweeps over many steps or dwells near
    one level (as a decayed log does). The residual's variance less step^2 / 12 is checked to fail on the
    dwelling signal with little noise, where the rounding absorbs the noise."""
    rng = np.random.default_rng(11)
    t = np.arange(20_000) * 1e-3
    if signal == "sweeping":
        mu = 3.0 * STEP * np.sin(2 * math.pi * 0.7 * t) + 0.1 * STEP * t
    else:
        mu = STEP * (0.1 + 0.01 * t)
    q = np.round((mu + rng.normal(0.0, noise_steps * STEP, t.size)) / STEP) * STEP
    s = noise_sd_mle(q, mu, Quantiser(STEP, 0.0))
    assert abs(s / (noise_steps * STEP) - 1.0) < 0.05, s / STEP
    naive = math.sqrt(max(np.var(q - mu) - STEP ** 2 / 12, 0.0))
    if noise_steps < 0.2 and signal == "dwelling":
        assert abs(naive / (noise_steps * STEP) - 1.0) > 0.3, naive / STEP


def test_detect_step():
    rng = np.random.default_rng(5)
    y = np.sin(np.arange(3000) * 0.01) * 20 * STEP + rng.normal(0, STEP, 3000)
    found = detect_step(np.round(y / STEP) * STEP)
    assert found is not None and abs(found.step / STEP - 1.0) < 1e-9
    assert detect_step(y) is None                                  # not on a grid
    assert detect_step(np.round(y / STEP) * STEP + 0.3 * STEP).step == pytest.approx(STEP)


@pytest.mark.parametrize("decimals", [7, 5, 3])
def test_detect_step_on_readings_printed_in_degrees(decimals):
    """A CSV in degrees with a few decimals is still an ADC's record: 5 decimals (the shipped studies) put the values
    up to 2e-4 step off the 12-bit grid, 3 decimals up to 0.02 step; 1 decimal (0.1 deg, about 4 steps) is a grid
    of its own, not the ADC's."""
    rng = np.random.default_rng(7)
    y = np.sin(np.arange(3000) * 0.01) * 20 * STEP + rng.normal(0, 0.5 * STEP, 3000)
    printed = np.radians(np.round(np.degrees(np.round(y / STEP) * STEP), decimals))
    found = detect_step(printed)
    assert found is not None and abs(found.step / STEP - 1.0) < 1e-3, found
    coarse = detect_step(np.radians(np.round(np.degrees(y), 1)))
    assert coarse is not None and abs(coarse.step - math.radians(0.1)) < 1e-9
    assert detect_step(np.radians(np.round(np.degrees(y), 6))) is None       # continuous readings, printed finely


def test_a_log_read_back_from_its_csv_fits_as_the_log_itself(tmp_path):
    """The realistic log written as the shipped studies are (degrees, 5 decimals) and read back: the same window,
    the quantisation correction applied to both, the weave and the wobble within 0.05 standard errors. Before the
    grid tolerance of 0.05 step (it was 1e-6 step) the CSV's readings were taken for unquantised ones: another
    noise level, another window."""
    from ttw_core.io import read_csv, write_csv

    log, truth = make_log(21, "ttw_ct29", 70.0)
    path = tmp_path / "log.csv"
    write_csv(log, path, angle_unit="deg", float_format="%.5f")
    back = read_csv(path)
    a, b = fit_log(log), fit_log(back)
    assert any("quantisation" in n for n in b.notes), b.notes
    assert a.window == pytest.approx(b.window, abs=2e-3)
    assert len(a.modes) == len(b.modes)
    for ma, mb in zip(a.modes, b.modes):
        assert abs(ma.frequency_hz - mb.frequency_hz) < 0.05 * ma.frequency_hz_se
        assert abs(ma.decay_rate_per_s - mb.decay_rate_per_s) < 0.05 * ma.decay_rate_per_s_se


def test_the_correction_brings_the_ct46_weave_within_tolerance():
    """ttw_ct46 at 92 km/h, AR(1) noise (the log of the 54-log set, seed 0), truth 2.58 1/s. Measured 2026-12-15:
    without the correction the weave decay rate 2.97 +- 0.14 1/s (15 % high, 2.9 SE), with it 2.73 +- 0.12 (5.9 %,
    1.2 SE); before the ADC-aware noise level (:func:`ttw_core.fitting.window.noise_sigma`) 3.16 +- 0.14 (22 %) and
    2.80 +- 0.12 (8.6 %), and when this test was written 3.20 (24 %) and 3.06 (18.6 %). The correction removes
    more than half of the error."""
    rng = np.random.default_rng(0)
    seeds = [int(rng.integers(2 ** 31)) for _ in range(54)]
    i = seeds.index(1389828893)
    log, truth = make_log(seeds[i], PRESETS[i % 3], float(np.linspace(30.0, 100.0, 54)[i]), noise="ar1")
    s_true = -truth.weave.real
    errors = {}
    for qc in (False, True):
        fit = fit_log(log, quantisation_correction=qc)
        weave = min(fit.modes, key=lambda m: abs(m.frequency_hz - truth.weave.imag / (2 * math.pi)))
        errors[qc] = abs(weave.decay_rate_per_s - s_true) / s_true
        assert any("quantisation" in n for n in fit.notes) == qc
    assert errors[True] < 0.1 and errors[True] < 0.5 * errors[False], errors


# --- the noise level of ADC readings (ttw_core.fitting.window.noise_sigma) ---------------------------------------
# The decay window's stop rule and the fit's channel weights use a second-difference noise level. Its plain MAD is
# a whole number of steps on ADC readings (0, 0.61, 1.21, ... steps once divided by 0.6745 sqrt(6)). The truth here
# is the sd of the reading error q - mu of the simulated readings themselves.

def _readings(noise_steps: float, seed: int, n: int = 3000):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    mu = STEP * (6.0 * np.exp(-1.5 * t) * np.sin(2 * math.pi * 1.4 * t) + 0.4 * t + rng.uniform())
    q = np.round((mu + rng.normal(0.0, noise_steps * STEP, n)) / STEP) * STEP
    return q, float(np.std(q - mu))


@pytest.mark.parametrize("noise_steps", [0.4, 0.5, 1.0, 2.0])
def test_noise_level_of_adc_readings_is_not_a_whole_number_of_steps(noise_steps):
    """Within 10 % of the reading error's sd on every one of 10 records (the plain MAD gave 0.61 steps at 0.4 and
    0.5 steps, 23 % and 5 % high; 1.21 at 1.0, 16 % high; 1.82 at 2.0, 10 % low)."""
    from ttw_core.fitting.window import noise_sigma

    for seed in range(10):
        q, sd = _readings(noise_steps, seed)
        got = noise_sigma(q)
        assert abs(got / sd - 1.0) < 0.10, (seed, got / STEP, sd / STEP)


def test_noise_level_of_quiet_adc_readings_is_not_zero():
    """At 0.25-0.3 steps of noise half the second differences are zero, and the plain MAD was 0 (the fit then
    weighted that channel by 1e-3 of its spread). The rounding error follows the signal there, so the estimate
    reads low, but it stays within a factor 2 of the reading error's sd."""
    from ttw_core.fitting.window import noise_sigma

    for noise_steps in (0.25, 0.3):
        for seed in range(10):
            q, sd = _readings(noise_steps, seed)
            assert 0.5 * sd < noise_sigma(q) < 1.5 * sd, (noise_steps, seed, noise_sigma(q) / STEP, sd / STEP)


def test_noise_level_of_continuous_readings_is_the_plain_mad():
    from ttw_core.fitting.window import noise_sigma

    rng = np.random.default_rng(2)
    y = 0.01 * np.sin(np.arange(3000) * 0.01) + rng.normal(0.0, 1e-3, 3000)
    d2 = np.diff(y, 2)
    assert noise_sigma(y) == pytest.approx(np.median(np.abs(d2 - np.median(d2))) / 0.6745 / math.sqrt(6.0))
    assert noise_sigma(y) == pytest.approx(1e-3, rel=0.1)
