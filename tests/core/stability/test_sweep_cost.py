"""Cost of the tracked sweep, counted in decomposed state matrices (not in seconds, so the test
does not depend on the machine's load), and the split rule that keeps it low (issue 15)."""

from __future__ import annotations

import numpy as np
import pytest

from ttw_core.models import build_model
from ttw_core.params.presets import get_preset
from ttw_core.stability import eigen_sweep

#: the paper's sweep, 5-120 km/h at 1 km/h (116 speeds)
PAPER_KMH = np.arange(5.0, 120.5, 1.0)


class _Counting:
    """Wraps a model's ``state_matrices`` to count the speeds decomposed."""

    def __init__(self, model):
        self.model, self.speeds = model, 0
        self._orig = model.state_matrices

        def counted(v):
            self.speeds += int(np.size(v))
            return self._orig(v)
        model.state_matrices = counted


@pytest.mark.parametrize("preset", ["ttw16_ct15", "ttw16_ct29", "ttw16_ct46"])
def test_paper_sweep_decomposes_at_most_twice_the_speeds_asked(preset):
    """Refinement only where a step is doubtful (no blanket sub-grid): with the 24 label
    reference speeds the model's label rule decomposes again, under 2x the 116 speeds asked
    (the blanket 0.25 m/s grid alone took 179 before refinement, 370 in all)."""
    p = get_preset(preset)
    c = _Counting(build_model(p.model, p.params))
    sweep = eigen_sweep(c.model, PAPER_KMH / 3.6)
    assert sweep.eigenvalues.shape[0] == PAPER_KMH.size
    assert PAPER_KMH.size < c.speeds <= 2 * PAPER_KMH.size, c.speeds


def test_wobble_of_the_15mm_set_follows_its_split_on_every_grid():
    """Below about 14 km/h the 15 mm set's wobble pair splits into two real roots while two
    other real roots merge into a pair within 0.03 km/h: on every grid the wobble continues
    into the larger real root (the split rule), not onto the new pair, and its roots at
    5 and 10 km/h (sweeps over 5-120 km/h) are those of a 0.1 km/h grid over 5-20 km/h."""
    p = get_preset("ttw16_ct15")
    model = build_model(p.model, p.params)
    fine_kmh = np.arange(5.0, 20.01, 0.1)
    fine = eigen_sweep(model, fine_kmh / 3.6, critical_speeds=False).mode("wobble")
    at = [int(np.argmin(np.abs(fine_kmh - x))) for x in (5.0, 10.0)]
    ref = fine.eigenvalues[at]
    assert np.all(np.abs(ref.imag) == 0) and np.all(ref.real < 0)
    for step in (1.0, 2.5, 5.0):
        sp = np.arange(5.0, 120.01, step)
        got = eigen_sweep(model, sp / 3.6, critical_speeds=False).mode("wobble").eigenvalues
        idx = [int(np.argmin(np.abs(sp - x))) for x in (5.0, 10.0)]
        np.testing.assert_allclose(got[idx], ref, rtol=1e-9, err_msg=f"{step} km/h")
