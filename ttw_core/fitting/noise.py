"""Coloured residual noise: an autoregressive noise model and the prewhitening it allows.

Why an AR noise model (and not a HAC sandwich or an effective sample size):
the Eq. 9 model is closed under linear time-invariant filtering. A prewhitening
filter ``z_t = y_t - sum_j a_j y_{t-j}`` maps ``e^{p tau}`` to
``(1 - sum_j a_j e^{-p j dt}) e^{p tau}``, the same exponential with another
complex amplitude, and maps a constant and a linear trend to a constant and a
linear trend. The filtered record is therefore the *same* Eq. 9 model with the
*same* poles, only other linear coefficients, plus white innovations. Fitting it
by variable projection is generalised least squares under the AR noise model:

* the estimate is the maximum-likelihood one under the AR noise model (a
  sandwich would keep the ordinary least-squares estimate and only widen its
  error bars);
* the standard errors ``s^2 (J^T J)^-1`` of the whitened fit hold without a
  kernel bandwidth to choose (a Newey-West sandwich needs one of the order of
  the noise correlation length: Andrews' AR(1) rule gives about 75 samples for
  rho = 0.9 at n = 3000, a large fraction of a short free decay);
* the order selection (BIC) sees nearly white residuals, the case it assumes,
  instead of adding modes to explain coloured noise.

The AR order (0 to ``MAX_ORDER``) is chosen per channel by BIC on the residuals
of a first (white-noise) fit, with Yule-Walker coefficients; order 0 means no
filtering. The uncertainty of the AR coefficients is neglected (it enters the
pole covariance at second order).

References
----------
D. Cochrane, G. H. Orcutt, Application of least squares regression to
relationships containing auto-correlated error terms, JASA 44 (1949).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

__all__ = ["ARNoise", "fit_ar", "whiten", "MAX_ORDER"]

MAX_ORDER = 4


@dataclass(frozen=True)
class ARNoise:
    """AR(p) noise model of one channel: ``e_t = sum_j a_j e_{t-j} + w_t``.

    Attributes
    ----------
    coefficients : (p,) a_1..a_p (empty for white noise).
    innovation_sd : sd of w [channel unit, as the residual passed].
    marginal_sd : sd of e.
    """

    coefficients: tuple[float, ...]
    innovation_sd: float
    marginal_sd: float

    @property
    def order(self) -> int:
        return len(self.coefficients)

    def describe(self) -> str:
        if not self.coefficients:
            return "white"
        return f"AR({self.order}) " + ", ".join(f"a{j + 1} = {a:.3f}" for j, a in enumerate(self.coefficients))


def _autocov(x: np.ndarray, valid: np.ndarray, max_lag: int) -> np.ndarray:
    x = np.where(valid, x - np.mean(x[valid]), 0.0)
    v = valid.astype(float)
    out = np.empty(max_lag + 1)
    for k in range(max_lag + 1):
        pairs = float(v[k:] @ v[:v.size - k]) if k else float(v.sum())
        out[k] = float(x[k:] @ x[:x.size - k]) / max(pairs, 1.0)
    return out


def fit_ar(residual: np.ndarray, valid: np.ndarray | None = None, *, max_order: int = MAX_ORDER) -> ARNoise:
    """AR model of a residual series, order by BIC, Yule-Walker coefficients.

    Parameters
    ----------
    residual : (n,) residuals.
    valid : (n,) bool, False at dropouts (excluded from the autocovariances).
    max_order : largest order tried.
    """
    r = np.asarray(residual, dtype=float)
    valid = np.isfinite(r) if valid is None else (np.asarray(valid, dtype=bool) & np.isfinite(r))
    r = np.where(valid, r, 0.0)
    n = int(valid.sum())
    gamma = _autocov(r, valid, max_order)
    if gamma[0] <= 0.0:
        return ARNoise((), 0.0, 0.0)
    best = (n * math.log(gamma[0]), (), gamma[0])
    for p in range(1, max_order + 1):
        try:
            a = sla.solve_toeplitz(gamma[:p], gamma[1:p + 1])
        except (np.linalg.LinAlgError, ValueError):
            break
        s2 = float(gamma[0] - a @ gamma[1:p + 1])
        if not s2 > 0.0 or not np.all(np.isfinite(a)):
            break
        # Stationarity: every root of the AR polynomial outside the unit circle.
        if p and np.max(np.abs(np.roots(np.r_[1.0, -a]))) >= 0.999:
            break
        bic = n * math.log(s2) + p * math.log(n)
        if bic < best[0]:
            best = (bic, tuple(float(v) for v in a), s2)
    _, coef, s2 = best
    return ARNoise(coef, float(math.sqrt(s2)), float(math.sqrt(gamma[0])))


def whiten(Y: np.ndarray, models: list[ARNoise], valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Prewhitened channels and the rows where every channel's filter saw valid samples.

    Parameters
    ----------
    Y : (n, C) channels (any value at invalid rows).
    models : one :class:`ARNoise` per channel.
    valid : (n,) bool rows with finite data.

    Returns
    -------
    Z : (n, C) ``y_t - sum_j a_j y_{t-j}``, 0 where not valid.
    valid_z : (n,) bool; the first ``max p`` rows and every row whose filter
        reaches a dropout are invalid.
    """
    Y = np.asarray(Y, dtype=float)
    n, C = Y.shape
    p_max = max((m.order for m in models), default=0)
    vz = valid.copy()
    for j in range(1, p_max + 1):
        vz[j:] &= valid[:-j]
    vz[:p_max] = False
    Y0 = np.where(valid[:, None], Y, 0.0)
    Z = Y0.copy()
    for c, m in enumerate(models):
        for j, a in enumerate(m.coefficients, start=1):
            Z[j:, c] -= a * Y0[:-j, c]
    Z[~vz] = 0.0
    return Z, vz


def effective_fraction(residual: np.ndarray, valid: np.ndarray | None = None, *, max_lag: int = 2000) -> float:
    """``N_eff / N`` of residual channels, from their autocorrelation (Geyer's initial positive sequence).

    ``tau = -1 + 2 sum_m (rho_2m + rho_2m+1)`` summed while the pair sums stay
    positive; ``N_eff = N / tau`` per channel; the channels' fractions are
    averaged. 1 for white residuals (capped at 1), small when structure is
    left in them (e.g. quantisation steps of a slowly varying signal).

    References
    ----------
    C. J. Geyer, Practical Markov chain Monte Carlo, Statistical Science 7 (1992).
    """
    R = np.asarray(residual, dtype=float)
    if R.ndim == 1:
        R = R[:, None]
    n = R.shape[0]
    valid = np.ones(n, dtype=bool) if valid is None else np.asarray(valid, dtype=bool)
    fr = []
    for c in range(R.shape[1]):
        x = np.where(valid, R[:, c] - np.mean(R[valid, c]), 0.0)
        m = int(min(max_lag, n // 2))
        nfft = 1 << int(np.ceil(np.log2(2 * n)))
        f = np.fft.rfft(x, nfft)
        acov = np.fft.irfft(f * np.conj(f), nfft)[:m + 1]
        v = valid.astype(float)
        fv = np.fft.rfft(v, nfft)
        pairs = np.fft.irfft(fv * np.conj(fv), nfft)[:m + 1]
        acov = acov / np.maximum(pairs, 1.0)
        if acov[0] <= 0:
            fr.append(1.0)
            continue
        rho = acov / acov[0]
        tau = -1.0
        for k in range(0, m - 1, 2):
            g = rho[k] + rho[k + 1]
            if g <= 0:
                break
            tau += 2.0 * g
        fr.append(float(min(1.0, 1.0 / max(tau, 1e-12))))
    return float(np.mean(fr))
