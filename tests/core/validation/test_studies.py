"""The shipped studies are what their generator makes (deterministic seeds)."""

import math

import numpy as np
import pytest

from ttw_core.validation import studies as S


#: Studies whose truth is integrated by Radau on the nonlinear multibody model (about 20 s of CPU a log): the slow
#: set regenerates them; the default run checks their truth path on a short record
#: (test_multibody_truth_is_the_nonlinear_multibody_model).
SLOW_TRUTHS = {"multibody_truth"}


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW_TRUTHS else n
                                  for n in sorted(S.STUDIES)])
def test_generator_reproduces_the_shipped_logs(name):
    _check_generated(name, S.STUDIES[name])


def test_multibody_truth_is_the_nonlinear_multibody_model():
    """The smaller version of the slow regeneration: the truth path of ``multibody_truth`` (Radau on
    the nonlinear 16-DOF equations, continuous pulse) over 0.4 s against the linear multibody model
    (exact FOH recursion at 10 kHz): equal to 0.5 % of the peaks at a 20 N m hit, not equal."""
    from ttw_core.simulation import HalfSinePulse, simulate

    spec = S.STUDIES["multibody_truth"]
    model = S.truth_model(spec)
    assert model.name == "ttw_multibody" and S.vehicle_model(spec).name == "sharp71_equivalent"
    t = np.arange(-1000, 4001) / 1e4
    truth = S._truth_response(model, 65 / 3.6, 20.0, 0.0, 0.05, t, None, True)
    lin = simulate(model, 65 / 3.6, HalfSinePulse(20.0, 0.05), duration_s=0.4, pre_trigger_s=0.1, sample_rate_hz=1e4)
    for ch in ("steer_angle", "tilt_lever_angle"):
        peak = np.max(np.abs(lin.outputs[ch]))
        diff = np.max(np.abs(truth[ch] - lin.outputs[ch])) / peak
        assert 1e-7 < diff < 5e-3, (ch, diff)


def _check_generated(name, spec):
    meta, shipped = S.load_study(name)
    made = S.generate(spec)
    shipped = shipped[:len(made)]
    assert [lg.name for lg in made] == [lg.name for lg in shipped]
    for a, b in zip(shipped, made):
        for ch in a.channels:
            # the CSV keeps 5 decimals of a degree
            assert np.max(np.abs(a.channels[ch] - b.channels[ch])) <= math.radians(0.5e-5) + 1e-12
    assert meta["expected_verdict"] == S.STUDIES[name].expected_verdict
    assert set(S.available_studies()) == set(S.STUDIES)


@pytest.mark.parametrize("name", ["roll_inertia_mismatch", "front_cornering_stiffness_mismatch"])
def test_parameter_studies_are_a_few_declared_sigmas_off(name):
    """The recalibration studies' truth differs only in one declared-uncertain parameter,
    by 2-3 of its standard deviations."""
    spec = S.STUDIES[name]
    assert not spec.truth_effects and spec.truth_mechanism is None
    (key, value), = spec.truth_parameters.items()
    params = S.vehicle_model(spec).params
    z = (value - getattr(params, key)) / params.uncertainty[key]
    assert 2.0 <= abs(z) <= 3.0, z
    assert spec.expected_verdict == "recalibrate" and spec.expected_candidate == key
