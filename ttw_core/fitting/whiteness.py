"""Residual whiteness: the Ljung-Box portmanteau test."""

from __future__ import annotations

import numpy as np
from scipy import stats


def ljung_box(x: np.ndarray, lags: int) -> tuple[float, float]:
    """Ljung-Box statistic and p-value of one residual series.

    ``Q = n (n + 2) sum_{k=1..h} rho_k^2 / (n - k)``, ``p = P(chi^2_h > Q)``, with
    rho_k the sample autocorrelation at lag k (mean removed) and h = ``lags``.
    Under white residuals Q is approximately chi^2 with h degrees of freedom.

    Parameters
    ----------
    x : (n,) residuals.
    lags : h >= 1, lags < n.

    References
    ----------
    G. M. Ljung, G. E. P. Box, On a measure of lack of fit in time series models,
    Biometrika 65(2), 1978.
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    if not 1 <= lags < n:
        raise ValueError(f"lags must be in [1, {n - 1}], got {lags}")
    x = x - x.mean()
    denom = float(x @ x)
    if denom == 0.0:
        return 0.0, 1.0
    k = np.arange(1, lags + 1)
    rho = np.array([float(x[:-j] @ x[j:]) for j in k]) / denom
    q = float(n * (n + 2) * np.sum(rho ** 2 / (n - k)))
    return q, float(stats.chi2.sf(q, lags))
