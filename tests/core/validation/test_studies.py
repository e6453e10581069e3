"""The shipped studies are what their generator makes (deterministic seeds)."""

import dataclasses
import math

import numpy as np
import pytest

from ttw_core.validation import studies as S


#: Studies whose truth is integrated by Radau on the nonlinear multibody model (about 20 s a log):
#: the default run regenerates their first log only, the slow set all of them.
SLOW_TRUTHS = {"multibody_truth"}


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW_TRUTHS else n
                                  for n in sorted(S.STUDIES)])
def test_generator_reproduces_the_shipped_logs(name):
    _check_generated(name, S.STUDIES[name])


@pytest.mark.parametrize("name", sorted(SLOW_TRUTHS))
def test_generator_reproduces_the_first_log_of_a_slow_truth(name):
    spec = S.STUDIES[name]
    _check_generated(name, dataclasses.replace(spec, speeds_kmh=spec.speeds_kmh[:1]))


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
