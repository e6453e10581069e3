"""Mode intervals that hold when a real term is weakly identified (Andrews & Cheng 2012).

A track log's fast real root (about 31 1/s for ttw_ct29 at 70 km/h) decays within a
tenth of a second of the hit, beside the wobble's envelope (13.6 1/s). When its amplitude
is small against the noise, its rate is not determined by the data (the likelihood is
nearly flat in it, and at zero amplitude the rate is not identified at all). The fit
then lands anywhere along that flat direction (at 207 1/s, or on two coinciding slow
rates), and the Wald interval of the wobble's decay rate, computed at that point, is both
off-centre and too short: on the realistic generator's AR(1) logs, half the fits lost the
fast root and their wobble decay-rate intervals covered the truth 77 % of the time.

The rule, after Andrews & Cheng's identification-category selection:

1. **Identification statistic** of each real term: ``A = sqrt(g^T V_g^-1 g / C)``, the Wald
   statistic of its C amplitudes (one per channel) per degree of freedom. ``A >= kappa_n =
   sqrt(ln n)`` (n samples per channel) means strongly identified: the Wald intervals stand.
   The terms tested are those of the fast band, ``lambda >= 10 / T``, or when the fit holds
   none there, those that may stand for a fast root it put elsewhere (:func:`weak_terms`).
2. For a **weakly identified** term the rate is held at each value of a grid over the fast
   band, from the faster of 10/T and the modes' largest decay rate to a tenth of the sample
   rate (:func:`rate_grid`), every other parameter refitted from the estimate. A held rate
   whose fit costs less than ``chi2_1(0.95) s^2`` more than the best fit is one the data do
   not reject.
3. Each mode's interval (frequency and decay rate) is the union of its Wald interval at the
   estimate and its conditional Wald intervals at the rates not rejected; the standard error
   reported is the union's larger half-width over 1.96 (never below the Wald one). The
   estimates themselves are the fit's.

The "not resolved" rule (:mod:`.rules`) still reads the Wald covariance: whether the data
show a mode is a question of their information about it; the union says how well its value
is known when a nuisance rate is not.

Measured on the realistic generator (tests/core/fitting/test_eq9_coverage.py) and in the
README's fit section. The widening is reported in the fit's notes, with the term, its
statistic and the factors.

References
----------
D. W. K. Andrews, X. Cheng, Estimation and inference with weak, semi-strong, and strong
identification, Econometrica 80(5) (2012) 2153-2211.
"""

from __future__ import annotations

import math

import numpy as np

from . import varpro
from .basis import ModelSpec

__all__ = ["identification_statistic", "kappa", "weak_terms", "rate_grid", "mode_interval_factors", "LR_THRESHOLD",
           "Z95"]

#: chi2_1 95 % quantile: a held rate costing more than this times s^2 above the best fit is rejected.
LR_THRESHOLD = 3.841458820694124
#: Two-sided 95 % normal quantile (the reported interval is estimate +- Z95 SE).
Z95 = 1.959963984540054
#: A conditional fit whose mode frequencies move by more than this fraction lost or swapped a mode.
MAX_FREQUENCY_MOVE = 0.3


def identification_statistic(amplitudes: np.ndarray, covariance: np.ndarray) -> float:
    """``sqrt(g^T V^-1 g / C)`` of a real term's C amplitudes ``g`` and their (C, C) covariance ``V``.

    0 when ``V`` is singular or not finite (nothing is identified).
    """
    g = np.asarray(amplitudes, dtype=float)
    V = np.asarray(covariance, dtype=float)
    if not np.all(np.isfinite(V)) or not np.all(np.isfinite(g)):
        return 0.0
    try:
        w = float(g @ np.linalg.solve(V, g))
    except np.linalg.LinAlgError:
        return 0.0
    return math.sqrt(w / g.size) if w > 0 else 0.0


def kappa(n_samples: int) -> float:
    """Andrews & Cheng's threshold ``sqrt(ln n)``."""
    return math.sqrt(math.log(max(n_samples, 2)))


def weak_terms(rates: np.ndarray, statistics: list[float], kappa_n: float, duration_s: float) -> list[int]:
    """Indices of the real terms whose rates the modes' intervals must be robust to.

    The fast band (``lambda >= 10 / T``: a time constant under a tenth of the window) is where
    a vehicle's fast real root lies, confounded with the modes' envelopes. A term there with a
    statistic below ``kappa_n`` is weak. When the fit holds no term in that band, the weak
    terms slower than it (but not drift-like, ``|lambda| T >= 1``) are the ones that may stand
    for a fast root the fit put elsewhere (two coinciding slow rates, say). Slower terms are a
    drift over the window, collinear with the baseline by construction: never weak here. When
    the fast band holds a strongly identified term, the slow terms' weakness is that
    collinearity, which the modes do not share.

    >>> weak_terms(np.array([31.0, -0.1]), [1.2, 0.1], 2.86, 3.5)
    [0]
    >>> weak_terms(np.array([31.0, 2.1]), [5.0, 0.1], 2.86, 3.5)
    []
    >>> weak_terms(np.array([2.1, 2.1]), [0.3, 0.3], 2.86, 3.5)
    [0, 1]
    >>> weak_terms(np.array([0.1]), [0.0], 2.86, 3.5)
    []
    """
    T = float(duration_s)
    fast = [r for r, lam in enumerate(rates) if lam * T >= 10.0]
    if fast:
        return [r for r in fast if statistics[r] < kappa_n]
    return [r for r, lam in enumerate(rates) if statistics[r] < kappa_n and abs(lam) * T >= 1.0]


def rate_grid(duration_s: float, dt: float, slowest_s: float = 0.0) -> np.ndarray:
    """Rates ``lambda`` [1/s] at which a weak term is held: ten values evenly spaced in log over the fast band,
    from ``max(10 / T, slowest_s)`` up to a tenth of the sample rate (at least twice the bottom).

    ``slowest_s`` is the largest decay rate of the fit's modes. The term is a fast-band term (or stands for
    one, :func:`weak_terms`): a vehicle's fast real root, faster than its modes' envelopes (ttw_ct29: 58.7 1/s
    against a wobble decaying at 26 1/s at 31 km/h, 31.1 against 13.6 at 70 km/h). A real term held slower than
    a mode's envelope takes a part of that envelope (a 0.65 Hz weave decaying at 2.5 1/s at 31 km/h widened
    six-fold): the union would be that of another model, one with a real root among the modes, which is a
    question for the order, not for the interval.

    >>> np.round(rate_grid(2.0, 1e-3), 2)
    array([  5.  ,   6.97,   9.73,  13.57,  18.93,  26.41,  36.84,  51.39,
            71.69, 100.  ])
    >>> np.round(rate_grid(3.5, 1e-3, slowest_s=13.6)[[0, -1]], 2)
    array([ 13.6, 100. ])
    """
    bottom = max(10.0 / float(duration_s), float(slowest_s))
    return np.geomspace(bottom, max(0.1 / dt, 2.0 * bottom), 10)


def mode_interval_factors(theta: np.ndarray, Zw: np.ndarray, zmask: np.ndarray, dt: float, spec: ModelSpec,
                          residual_variance: float, weak: list[int]) -> tuple[np.ndarray, list[float]]:
    """(factors (K, 2), rates): how much the union interval widens each mode's (decay rate, frequency), and the
    held rates [1/s] the data did not reject.

    Parameters
    ----------
    theta : (2K + R,) the estimate, modes in ascending frequency.
    Zw, zmask : the (prewhitened, weighted) record that was fitted and its row mask.
    residual_variance : s^2 of that fit, times any whiteness inflation.
    weak : indices r of the weakly identified real terms.

    Factors are >= 1: the union's larger half-width over the Wald half-width at the estimate.
    """
    K, R = spec.n_modes, spec.n_real
    factors = np.ones((K, 2))
    # The Wald covariance by the same formula as the conditional ones, so that the factors compare like with like.
    base = varpro.theta_covariance(theta, Zw, dt, spec, residual_variance, zmask)
    if base is None or not K or not weak:
        return factors, []
    best = varpro.evaluate(theta, Zw, dt, spec, zmask)
    if best is None:
        return factors, []
    est = np.column_stack([theta[0:2 * K:2], theta[1:2 * K:2]])                       # (K, 2): sigma, omega
    half = Z95 * np.sqrt(np.column_stack([np.diag(base)[0:2 * K:2], np.diag(base)[1:2 * K:2]]))
    lo, hi = est - half, est + half
    n = Zw.shape[0]
    tau = np.arange(n) * dt
    spec_c = ModelSpec(K, R - 1, spec.baseline)
    fits, cost_min = [], best[0]
    for r in weak:
        start = np.delete(theta, 2 * K + r)
        for lam in rate_grid(n * dt, dt, float(np.max(theta[0:2 * K:2]))):
            fixed = (np.exp(-lam * tau) * zmask)[:, None]
            sol = varpro.solve(Zw, dt, spec_c, start, mask=zmask, fixed=fixed)
            if sol is None or not sol.converged:
                continue
            w = sol.theta[1:2 * K:2]
            if np.max(np.abs(w - theta[1:2 * K:2]) / theta[1:2 * K:2]) > MAX_FREQUENCY_MOVE:
                continue
            fits.append((sol.cost, sol.theta, fixed, float(lam)))
            cost_min = min(cost_min, sol.cost)
    used = []
    for cost, th, fixed, lam in fits:
        if cost - cost_min > LR_THRESHOLD * residual_variance:
            continue
        cov = varpro.theta_covariance(th, Zw, dt, spec_c, residual_variance, zmask, fixed)
        if cov is None:
            continue
        e = np.column_stack([th[0:2 * K:2], th[1:2 * K:2]])
        h = Z95 * np.sqrt(np.column_stack([np.diag(cov)[0:2 * K:2], np.diag(cov)[1:2 * K:2]]))
        lo, hi = np.minimum(lo, e - h), np.maximum(hi, e + h)
        used.append(lam)
    factors = np.maximum(np.maximum(hi - est, est - lo) / np.where(half > 0, half, 1.0), 1.0)
    return factors, used
