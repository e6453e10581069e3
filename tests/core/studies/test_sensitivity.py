"""First-order indices against a function whose indices are known in closed form (Ishigami).

Reference: Ishigami & Homma 1990, a = 7, b = 0.1, inputs uniform on [-pi, pi]:
S1 = 0.3139, S2 = 0.4424, S3 = 0 (Saltelli et al. 2008, Global Sensitivity Analysis, Sect. 4.9),
total indices ST1 = 0.5576, ST2 = 0.4424, ST3 = 0.2437.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.stats
import scipy.stats.qmc
from numpy.testing import assert_allclose

from ttw_core.studies.sensitivity import correlation_ratio, ishigami, ishigami_indices, saltelli_indices, sobol_design


def test_closed_form_matches_the_published_values():
    assert_allclose(ishigami_indices(), [0.3139, 0.4424, 0.0], atol=1e-4)


def _to_box(u):
    return -math.pi + 2 * math.pi * u


def test_saltelli_design_recovers_the_ishigami_indices():
    n = 2 ** 13
    A, B, AB = sobol_design(3, n, seed=3)
    f_A, f_B = ishigami(_to_box(A))[None], ishigami(_to_box(B))[None]
    f_AB = ishigami(_to_box(AB))[:, None, :]
    first, total = saltelli_indices(f_A, f_B, f_AB)
    assert_allclose(first[0], [0.3139, 0.4424, 0.0], atol=0.02)
    assert_allclose(total[0], [0.5576, 0.4424, 0.2437], atol=0.02)


def test_estimator_equals_scipy_sobol_indices_on_a_complete_design():
    n = 2 ** 10
    A, B, AB = sobol_design(3, n, seed=1)
    f_A, f_B = ishigami(_to_box(A))[None], ishigami(_to_box(B))[None]
    f_AB = ishigami(_to_box(AB))[:, None, :]
    ref = scipy.stats.sobol_indices(func={"f_A": f_A, "f_B": f_B, "f_AB": f_AB}, n=n)
    first, total = saltelli_indices(f_A, f_B, f_AB)
    assert_allclose(first[0], ref.first_order, rtol=1e-12, atol=1e-14)
    assert_allclose(total[0], ref.total_order, rtol=1e-12, atol=1e-14)


def test_saltelli_leaves_out_nan_rows_and_refuses_too_few():
    n = 2 ** 12
    A, B, AB = sobol_design(3, n, seed=5)
    f_A, f_B = ishigami(_to_box(A))[None], ishigami(_to_box(B))[None]
    f_AB = ishigami(_to_box(AB))[:, None, :]
    holes = f_A.copy()
    holes[0, ::10] = np.nan                      # 10 % undefined (e.g. no critical speed)
    first, _ = saltelli_indices(holes, f_B, f_AB)
    assert_allclose(first[0], [0.3139, 0.4424, 0.0], atol=0.04)
    mostly = f_A.copy()
    mostly[0, : 3 * n // 4] = np.nan
    first, total = saltelli_indices(mostly, f_B, f_AB)
    assert np.all(np.isnan(first)) and np.all(np.isnan(total))


def test_correlation_ratio_from_a_latin_hypercube_recovers_the_ishigami_indices():
    x = _to_box(scipy.stats.qmc.LatinHypercube(3, seed=11).random(8000))
    s = correlation_ratio(x, ishigami(x))
    assert_allclose(s, [0.3139, 0.4424, 0.0], atol=0.03)


def test_correlation_ratio_sees_a_pure_noise_input_as_zero_and_a_sole_input_as_one():
    rng = np.random.default_rng(0)
    x = rng.uniform(size=(2000, 2))
    s = correlation_ratio(x, np.exp(x[:, 0]))
    assert s[0] > 0.99 and s[1] < 0.01
