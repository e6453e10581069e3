"""First-order sensitivity indices ``S_i = Var(E[Y | X_i]) / Var(Y)`` of independent inputs.

Two estimators, one per sampling design of :mod:`ttw_core.studies.uncertainty`:

* **Sobol' design** (``sobol``): two independent scrambled-Sobol' matrices A and B
  (N x d each, the halves of one 2d-dimensional Sobol' sequence, scipy.stats.qmc) and
  the d matrices AB_i (A with column i taken from B), N (d + 2) evaluations. First-order
  indices by the Saltelli et al. 2010 estimator and total-effect indices by the Jansen
  1999 form, as scipy.stats.sobol_indices computes them (re-stated here because scipy
  refuses a row count that is not a power of two; a test checks both agree). Rows where any of the d + 2 evaluations is NaN (an invalid sample, a
  critical speed absent) are left out of that output's estimate.
* **Latin hypercube** (``lhs``): the correlation ratio estimated from the one sample by
  binning each input into ``B = round(sqrt(N))`` equal-count bins, with the bias of the
  bin means removed (``(SS_between - (B - 1) MS_within) / SS_total``, the omega-squared
  correction of one-way analysis of variance). Needs only N evaluations; no total
  indices.

Both are checked on the Ishigami function (a = 7, b = 0.1, inputs uniform on
[-pi, pi]), whose indices are known in closed form (S1 = 0.3139, S2 = 0.4424, S3 = 0;
:func:`ishigami_indices`), in ``tests/core/studies/test_sensitivity.py``.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.stats
import scipy.stats.qmc


def sobol_design(d: int, n: int, seed: int | None = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit-cube matrices A, B (n, d) and AB (d, n, d) of the Saltelli design.

    ``n`` must be a power of two (the balance of Sobol' points).
    """
    if d < 1:
        raise ValueError(f"d: need at least one input, got {d}")
    if n < 2 or n & (n - 1):
        raise ValueError(f"n_samples: the Sobol' design needs a power of two, got {n}")
    base = scipy.stats.qmc.Sobol(2 * d, scramble=True, seed=seed).random(n)
    A, B = base[:, :d], base[:, d:]
    AB = np.repeat(A[None], d, axis=0)
    for i in range(d):
        AB[i, :, i] = B[:, i]
    return A, B, AB


def saltelli_indices(f_A: np.ndarray, f_B: np.ndarray, f_AB: np.ndarray, *,
                     min_fraction: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """First-order (Saltelli 2010) and total (Jansen 1999) indices, per output.

    Parameters
    ----------
    f_A, f_B : (K, n) outputs at A and B; f_AB : (d, K, n) outputs at each AB_i.
    min_fraction : an output whose rows with every evaluation finite are fewer than this
        fraction of n gets NaN indices (too few to estimate); a constant output gets 0.

    Returns
    -------
    (K, d) first-order and (K, d) total indices.
    """
    f_A, f_B, f_AB = np.atleast_2d(f_A), np.atleast_2d(f_B), np.asarray(f_AB)
    d, K, n = f_AB.shape
    first = np.full((K, d), np.nan)
    total = np.full((K, d), np.nan)
    for k in range(K):
        ok = np.isfinite(f_A[k]) & np.isfinite(f_B[k]) & np.all(np.isfinite(f_AB[:, k]), axis=0)
        m = int(ok.sum())
        if m < max(2, min_fraction * n):
            continue
        if np.ptp(np.concatenate([f_A[k, ok], f_B[k, ok]])) == 0:
            first[k] = total[k] = 0.0
            continue
        a, b, ab = f_A[k, ok], f_B[k, ok], f_AB[:, k, ok]
        first[k], total[k] = _saltelli_jansen(a, b, ab)
    return first, total


def _saltelli_jansen(a: np.ndarray, b: np.ndarray, ab: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The estimators of scipy.stats.sobol_indices (method 'saltelli_2010'), on rows of any
    count (scipy insists on a power of two, which NaN rows break): outputs centred on the
    mean of A and B, variance from A and B only (Saltelli 2010 Table 2 (b) and (f)).
    ``test_sensitivity.py`` checks it equals scipy's on complete designs."""
    mean = np.mean(np.concatenate([a, b]))
    a, b, ab = a - mean, b - mean, ab - mean
    var = np.var(np.concatenate([a, b]))
    return np.mean(b * (ab - a), axis=-1) / var, 0.5 * np.mean((a - ab) ** 2, axis=-1) / var


def correlation_ratio(x: np.ndarray, y: np.ndarray, *, bins: int | None = None) -> np.ndarray:
    """Bias-corrected first-order indices from one sample (equal-count binning per input).

    Parameters
    ----------
    x : (N, d) inputs; y : (N,) output (NaN rows left out).
    bins : number of bins (default ``round(sqrt(N))``).

    Returns
    -------
    (d,) indices, clipped to [0, 1] (NaN when fewer than 8 finite rows).
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(y) & np.all(np.isfinite(x), axis=1)
    x, y = x[ok], y[ok]
    N, d = x.shape
    if N < 8:
        return np.full(d, np.nan)
    B = int(bins or max(2, round(math.sqrt(N))))
    ss_total = float(np.sum((y - y.mean()) ** 2))
    if ss_total == 0:
        return np.zeros(d)
    out = np.empty(d)
    for i in range(d):
        order = np.argsort(x[:, i], kind="stable")
        groups = np.array_split(y[order], B)
        means = np.array([g.mean() for g in groups])
        sizes = np.array([g.size for g in groups])
        ss_between = float(np.sum(sizes * (means - y.mean()) ** 2))
        ms_within = (ss_total - ss_between) / max(N - B, 1)
        out[i] = (ss_between - (B - 1) * ms_within) / (ss_total + ms_within)
    return np.clip(out, 0.0, 1.0)


def ishigami(x: np.ndarray, a: float = 7.0, b: float = 0.1) -> np.ndarray:
    """The Ishigami function ``sin x1 + a sin^2 x2 + b x3^4 sin x1`` of (..., 3) inputs."""
    x = np.asarray(x, float)
    return np.sin(x[..., 0]) + a * np.sin(x[..., 1]) ** 2 + b * x[..., 2] ** 4 * np.sin(x[..., 0])


def ishigami_indices(a: float = 7.0, b: float = 0.1) -> np.ndarray:
    """Closed-form first-order indices of :func:`ishigami` with inputs uniform on [-pi, pi]
    (Ishigami & Homma 1990; Sobol' & Levitan 1999): (S1, S2, S3)."""
    pi = math.pi
    v1 = 0.5 * (1 + b * pi ** 4 / 5) ** 2
    v2 = a ** 2 / 8
    v13 = b ** 2 * pi ** 8 * (1 / 18 - 1 / 50)
    var = v1 + v2 + v13
    return np.array([v1 / var, v2 / var, 0.0])
