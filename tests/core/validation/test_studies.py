"""The shipped studies are what their generator makes (deterministic seeds)."""

import math

import numpy as np
import pytest

from ttw_core.validation import studies as S


@pytest.mark.parametrize("name", ["control", "hidden_frame_torsional_compliance"])
def test_generator_reproduces_the_shipped_logs(name):
    meta, shipped = S.load_study(name)
    made = S.generate(S.STUDIES[name])
    assert [lg.name for lg in made] == [lg.name for lg in shipped]
    for a, b in zip(shipped, made):
        for ch in a.channels:
            # the CSV keeps 5 decimals of a degree
            assert np.max(np.abs(a.channels[ch] - b.channels[ch])) <= math.radians(0.5e-5) + 1e-12
    assert meta["expected_verdict"] == S.STUDIES[name].expected_verdict
    assert set(S.available_studies()) == set(S.STUDIES)
