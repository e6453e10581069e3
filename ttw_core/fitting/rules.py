"""The "not resolved" rule of the Eq. 9 fit: when the data show a mode well enough to report it.

A mode is resolved only if (a) the fit converged and its Fisher information is
non-singular; (b) the window holds at least half a damped period,
``omega_d T >= pi``; (c) ``se(omega_d) / omega_d <= 5 %``; (d) ``se(sigma) <= 5 %
of omega_n`` (the damping ratio known to about +-0.05); (e) its amplitude is
significant on at least one channel, ``A / se(A) >= 5``; (f) ``omega_d`` is
below 90 % of the Nyquist frequency. The data do not show a mode at all when
(e) fails or its frequency is known to no better than 50 % (:func:`shows_mode`;
the order search drops such modes); a real but heavily damped mode may fail
(c) or (d) and is kept, reported unresolved.
"""

from __future__ import annotations

import math

import numpy as np

from .linalg import quad_form, se_of

__all__ = ["RESOLUTION_RULES", "mode_amplitudes", "mode_failures", "shows_mode"]

#: Thresholds of the "not resolved" rule.
RESOLUTION_RULES = {
    "min_periods": 0.5,            # (b) window >= half a damped period
    "max_rel_se_frequency": 0.05,  # (c) se(omega_d) / omega_d
    "max_se_decay_over_wn": 0.05,  # (d) se(sigma) / omega_n
    "min_amplitude_snr": 5.0,      # (e) max_c A_c / se(A_c)
    "max_nyquist_fraction": 0.9,   # (f) omega_d / (pi fs)
}


def mode_amplitudes(L: np.ndarray, cov: np.ndarray, k: int, lin_index) -> tuple[list, float]:
    """Per channel (A, se(A), phase, se(phase)) of mode k, and the best amplitude/SE over the channels.

    ``L`` (p, C) linear coefficients (cosine at ``2k``, sine at ``2k + 1``) of
    ``A cos(omega tau + phase)``; ``cov`` the full covariance; ``lin_index(i, c)``
    the row of coefficient i of channel c in it.
    """
    out, snr = [], 0.0
    for c in range(L.shape[1]):
        a, b = float(L[2 * k, c]), float(L[2 * k + 1, c])
        ia, ib = lin_index(2 * k, c), lin_index(2 * k + 1, c)
        cab = cov[np.ix_([ia, ib], [ia, ib])]
        A = math.hypot(a, b)
        if A > 0:
            se_a = se_of(quad_form(np.array([a / A, b / A]), cab))
            se_ph = se_of(quad_form(np.array([b / A ** 2, -a / A ** 2]), cab))
        else:
            se_a = se_ph = math.inf
        out.append((A, se_a, math.atan2(-b, a), se_ph))
        if se_a > 0:
            snr = max(snr, A / se_a)
        elif A > 0:
            snr = math.inf
    return out, snr


#: A mode whose frequency is known to no better than this (relative SE) is not shown by the data at all.
#: (At 5 %, rule (c)'s limit, heavily damped wobbles that AR(1) noise leaves at 7-21 % were dropped, and the
#: weave then took up their early energy: 6.5-10 % off in frequency on three of 54 realistic logs.)
UNSHOWN_REL_SE_FREQUENCY = 0.5


def shows_mode(omega_d: float, se_omega_d: float, snr: float) -> bool:
    """The data show the mode: its amplitude is significant (test (e)) and its frequency determined to
    ``UNSHOWN_REL_SE_FREQUENCY``."""
    return se_omega_d <= UNSHOWN_REL_SE_FREQUENCY * omega_d and snr >= RESOLUTION_RULES["min_amplitude_snr"]


def mode_failures(sigma: float, omega_d: float, c2: np.ndarray, snr: float, window_s: float, dt: float,
                  valid_fit: bool) -> list[str]:
    """The tests (a)-(f) that mode (sigma [1/s], omega_d [rad/s], 2x2 covariance ``c2``) fails, as sentences."""
    rules = RESOLUTION_RULES
    wn = math.hypot(sigma, omega_d)
    se_w, se_s = se_of(c2[1, 1]), se_of(c2[0, 0])
    T = window_s
    fails = []
    if not valid_fit:
        fails.append("no valid fit (see notes)")
    if omega_d * T < 1e-3:
        fails.append("the mode collapsed to a non-oscillatory pair (omega_d -> 0)")
    if not np.all(np.isfinite(c2)):
        fails.append("the Fisher information is singular")
    if omega_d * T < 2 * math.pi * rules["min_periods"]:
        fails.append(f"the window holds {omega_d * T / (2 * math.pi):.2f} damped periods (< {rules['min_periods']})")
    if not se_w <= rules["max_rel_se_frequency"] * omega_d:
        fails.append(f"relative SE of the frequency {se_w / omega_d:.1%} (> {rules['max_rel_se_frequency']:.0%})")
    if not se_s <= rules["max_se_decay_over_wn"] * wn:
        fails.append(f"SE of the decay rate {se_s:.3g} 1/s (> {rules['max_se_decay_over_wn']:.0%} of omega_n "
                     f"= {rules['max_se_decay_over_wn'] * wn:.3g} 1/s)")
    if not snr >= rules["min_amplitude_snr"]:
        fails.append(f"amplitude/SE {snr:.2g} (< {rules['min_amplitude_snr']:g}) on every channel")
    if omega_d > rules["max_nyquist_fraction"] * math.pi / dt:
        fails.append("frequency near the Nyquist frequency")
    return fails
