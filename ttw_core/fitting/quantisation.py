"""The mean bias of a coarsely quantised channel, and its removal from the Eq. 9 fit.

A sensor reads ``q = Delta round((mu + e) / Delta)`` (an ADC of step ``Delta``)
of the signal ``mu`` plus noise ``e`` of sd ``s``. When ``s`` is not large against
``Delta`` the reading is biased: ``E[q | mu] = g(mu) != mu``; ``g`` is a smoothed
staircase whose deviation ``g(mu) - mu`` is periodic in ``mu`` with period ``Delta``
and amplitude about ``(Delta / pi) exp(-2 pi^2 s^2 / Delta^2)`` (Widrow & Kollar,
Ch. 5): 0.05 Delta at ``s = 0.4 Delta``, 0.3 Delta at ``s = 0.15 Delta``, nothing at
``s >= Delta``. This error is not noise: it follows the signal, so a least-squares
fit takes it for signal. Measured on the realistic generator
(tests/core/fitting/realistic_logs.py, AR(1) noise): on ``ttw_ct46`` at 92 and
100 km/h, where the tilt-lever channel's noise is 0.15-0.2 steps and its weave only a
few steps tall, the joint fit's weave decay rate was 24 % high and 26 % low (5-6
standard errors); with the same noise draws unquantised it was within 1.1 standard
errors; with this correction 18.6 % high and 16 % low.

The bias depends on the noise's marginal sd only, not on its colour, so it is
removed before any noise model: the fit is repeated on ``q - (g(mu_hat) - mu_hat)``
with ``mu_hat`` the previous fit (a fixed-point iteration of the model
``E[q] = g(mu(theta))``; it keeps the separable least-squares structure).

References
----------
B. Widrow, I. Kollar, Quantization Noise, Cambridge University Press (2008), Ch. 4-5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.special import log_ndtr, ndtr

__all__ = ["GRID_TOLERANCE_STEPS", "Quantiser", "detect_step", "expected_reading", "noise_sd_mle"]

#: Noise sd (in steps) above which the bias is below 1e-6 step and is not corrected.
MAX_CORRECTED_NOISE_STEPS = 1.0
#: Largest distance (in steps) of a quantised channel's values from its grid: a CSV in degrees with 5 decimals is off
#: the 12-bit levels over 110 deg by up to 1.9e-4 step, with 3 decimals by up to 0.019 step; 0.5 would be no test.
GRID_TOLERANCE_STEPS = 0.05
#: Noise sd (in steps) assumed at least (a noise-free staircase has no smooth mean to correct towards).
MIN_NOISE_STEPS = 0.1


@dataclass(frozen=True)
class Quantiser:
    """A channel's quantiser: levels ``origin + j step`` [channel unit]."""

    step: float
    origin: float


def detect_step(y: np.ndarray, *, max_levels_fraction: float = 0.5,
                tolerance_steps: float = GRID_TOLERANCE_STEPS) -> Quantiser | None:
    """The quantisation step of a channel whose finite values lie on a uniform grid, else None.

    The gaps between distinct values are whole numbers of steps: each gap is
    counted in steps of the smallest gap, the step is the sum of the gaps over the
    sum of their counts, and the levels are then fitted by least squares. The
    channel counts as quantised when every value lies within ``tolerance_steps``
    of that grid (readings printed to a file at a finite number of decimals are
    off the ADC's levels by up to half the printed resolution:
    :data:`GRID_TOLERANCE_STEPS`) and the number of distinct values is at most
    ``max_levels_fraction`` of the samples.

    >>> import numpy as np
    >>> step = np.radians(110.0) / 4096                  # 12 bits over 110 deg
    >>> y = step * np.round(np.sin(np.arange(2000) / 50.0) * 20.0)
    >>> printed = np.radians(np.round(np.degrees(y), 5))  # a CSV in degrees, 5 decimals
    >>> float(round(detect_step(printed).step / step, 4))
    1.0
    """
    v = np.asarray(y, dtype=float)
    v = v[np.isfinite(v)]
    if v.size < 16:
        return None
    u = np.unique(v)
    if u.size < 3 or u.size > max_levels_fraction * v.size:
        return None
    gaps = np.diff(u)
    first = float(np.min(gaps))
    span = float(u[-1] - u[0])
    if not first > 1e-12 * max(span, 1e-300):
        return None
    counts = np.round(gaps / first)
    if np.max(np.abs(gaps / first - counts)) > 0.25:
        return None                                      # the gaps are not whole numbers of one step
    k = np.concatenate([[0.0], np.cumsum(counts)])
    step, origin = np.polyfit(k, u, 1)
    if not step > 0.0:
        return None
    if np.max(np.abs(u - (origin + step * k))) > tolerance_steps * step + 1e-12 * max(abs(span), 1e-300):
        return None
    return Quantiser(float(step), float(origin))


def expected_reading(mu: np.ndarray, quantiser: Quantiser, noise_sd: float) -> np.ndarray:
    """``E[q | mu]`` for ``q = origin + step round((mu + e - origin) / step)``, ``e ~ N(0, noise_sd^2)``.

    Summed over the levels within 7 sd (plus one) of each ``mu``; ``noise_sd`` is floored at
    ``MIN_NOISE_STEPS`` steps.
    """
    d = quantiser.step
    s = max(float(noise_sd), MIN_NOISE_STEPS * d)
    x = (np.asarray(mu, dtype=float) - quantiser.origin) / d          # in steps
    half = int(math.ceil(7.0 * s / d)) + 1
    base = np.round(x)
    out = np.zeros_like(x)
    for j in range(-half, half + 1):
        lev = base + j
        p = ndtr((lev + 0.5 - x) * d / s) - ndtr((lev - 0.5 - x) * d / s)
        out += lev * p
    return quantiser.origin + d * out


def noise_sd_mle(q: np.ndarray, mu: np.ndarray, quantiser: Quantiser) -> float:
    """Maximum-likelihood noise sd [channel unit] of readings ``q`` of a known signal ``mu`` through the quantiser.

    ``P(q | mu) = Phi((q + step/2 - mu) / s) - Phi((q - step/2 - mu) / s)`` (samples taken as independent: the
    marginal sd is what :func:`expected_reading` needs), maximised over ``s`` in 0.02-3 steps. The residual's
    variance less ``step^2 / 12`` would not do: below about half a step the rounding absorbs the noise.
    """
    d = quantiser.step
    a = (np.asarray(q, dtype=float) - np.asarray(mu, dtype=float)) / d
    lo, hi = a - 0.5, a + 0.5

    def nll(log_s: float) -> float:
        s = math.exp(log_s)
        # log(Phi(hi/s) - Phi(lo/s)) computed stably on the side of the smaller tail.
        up, dn = hi / s, lo / s
        flip = dn > 0
        u = np.where(flip, -dn, up)
        v = np.where(flip, -up, dn)
        lu, lv = log_ndtr(u), log_ndtr(v)
        val = lu + np.log1p(-np.exp(np.minimum(lv - lu, -1e-300)))
        return -float(np.sum(val))

    r = minimize_scalar(nll, bounds=(math.log(0.02), math.log(3.0)), method="bounded", options={"xatol": 1e-3})
    return float(math.exp(r.x) * d)
