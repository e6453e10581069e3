"""Test-side reference for the Eq. 9 fit: synthetic records and the Cramer-Rao bound.

Written independently of ``ttw_core.fitting``: the model is coded again here and
its Jacobian taken by complex-step differentiation (exact to rounding), so a
wrong analytic Jacobian in the library cannot hide in its own bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

FS_HZ = 1000.0
DT = 1.0 / FS_HZ


@dataclass(frozen=True)
class Mode:
    """``amp e^{-sigma t} cos(2 pi f t + phase)``; sigma > 0 decays."""

    f_hz: float
    sigma: float
    amp: float
    phase: float

    @property
    def omega(self) -> float:
        return 2 * math.pi * self.f_hz


# The record of the issue: weave-like ~2 Hz with real part -1.5 1/s, wobble-like
# ~8 Hz with real part -6 1/s (Amati et al. 2011, Fig. 14 range); angles in rad.
WEAVE = Mode(2.0, 1.5, 0.020, 0.3)
WOBBLE = Mode(8.0, 6.0, 0.015, -1.0)


def modal_signal(modes, t, offset=0.0, drift=0.0):
    y = np.full(np.shape(t), offset, dtype=float) + drift * np.asarray(t)
    for m in modes:
        y = y + m.amp * np.exp(-m.sigma * t) * np.cos(m.omega * t + m.phase)
    return y


def noise_sd_2pct(modes, t):
    """White noise of 2 % of the record's peak."""
    return 0.02 * float(np.max(np.abs(modal_signal(modes, t))))


def _model(p, t, K, C, nb):
    """Channels stacked: p = [sigma_k, omega_k]*K + [a_kc, b_kc]*K per channel + baseline per channel."""
    out = []
    base = 2 * K
    per = 2 * K + nb
    for c in range(C):
        q = p[base + c * per: base + (c + 1) * per]
        y = np.zeros(t.shape, dtype=p.dtype)
        for k in range(K):
            s, w = p[2 * k], p[2 * k + 1]
            y = y + np.exp(-s * t) * (q[2 * k] * np.cos(w * t) + q[2 * k + 1] * np.sin(w * t))
        if nb >= 1:
            y = y + q[2 * K]
        if nb == 2:
            y = y + q[2 * K + 1] * t
        out.append(y)
    return np.concatenate(out)


def crlb(modes_per_channel, t, noise_sd, nb=1, baselines=None):
    """Cramer-Rao standard deviations of (f_hz, sigma) for each mode.

    Parameters
    ----------
    modes_per_channel : list over channels of lists of Mode (same f, sigma in each
        channel; amplitude and phase per channel).
    t : (n,) time since the window start [s].
    noise_sd : per-channel white-noise standard deviations (sequence) or a scalar.
    nb : baseline parameters fitted per channel (0 none, 1 offset, 2 offset + drift).
    baselines : per-channel (offset, drift) true values (they do not change the bound).

    Returns
    -------
    list of (sd_f_hz, sd_sigma) per mode.
    """
    C = len(modes_per_channel)
    K = len(modes_per_channel[0])
    sds = np.broadcast_to(np.asarray(noise_sd, dtype=float), (C,))
    p = []
    for m in modes_per_channel[0]:
        p += [m.sigma, m.omega]
    for c, modes in enumerate(modes_per_channel):
        for m in modes:
            p += [m.amp * math.cos(m.phase), -m.amp * math.sin(m.phase)]
        b = (0.0, 0.0) if baselines is None else baselines[c]
        p += list(b)[:nb]
    p = np.array(p, dtype=float)
    h = 1e-30
    J = np.empty((C * t.size, p.size))
    for i in range(p.size):
        pc = p.astype(complex)
        pc[i] += 1j * h
        J[:, i] = _model(pc, t.astype(complex), K, C, nb).imag / h
    w = np.repeat(1.0 / sds ** 2, t.size)
    fisher = J.T @ (J * w[:, None])
    cov = np.linalg.inv(fisher)
    sd = np.sqrt(np.diag(cov))
    return [(sd[2 * k + 1] / (2 * math.pi), sd[2 * k]) for k in range(K)]


def matches(truth, modes, sd, tol=5.0, resolved_only=True):
    """Every true mode matched one-to-one (nearest frequency) within tol sd in f and sigma."""
    pool = [m for m in modes if m.resolved or not resolved_only]
    if len(pool) < len(truth):
        return False
    for m, (sf, ss) in zip(truth, sd):
        j = int(np.argmin([abs(e.frequency_hz - m.f_hz) for e in pool]))
        e = pool.pop(j)
        if abs(e.frequency_hz - m.f_hz) > tol * sf or abs(e.decay_rate_per_s - m.sigma) > tol * ss:
            return False
    return True
