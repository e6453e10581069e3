"""The Cramer-Rao bound of the weave and the wobble on a realistic log: how well *any* unbiased fit could know them.

Written independently of ``ttw_core.fitting``: the clean response after the hit is
rebuilt from the truth of :mod:`realistic_logs` (the same DOP853 integration over
the torque pulse, then the exact modal solution ``C e^{A tau} x1``), and the Fisher
information of the wobble's frequency and decay rate is computed under the
generator's own noise model (1.5 % of each channel's clean peak, white or AR(1)
with rho, the same marginal variance).

The parameters are those of the truth's own free decay, as a fit that does not
know them must estimate them: the weave's and the wobble's poles and per-channel
amplitudes, the rates and amplitudes of the real roots the channels show (the
capsize root and the fast real root: ``known_real_roots=True`` fixes them
instead, an easier problem), and each channel's offset and drift. The bound is
optimistic in two ways (so it is a *lower* bound on any fit's scatter):

* the window starts exactly at the end of the torque pulse (or ``start_delay_s``
  after it), which a fit without a torque channel does not know;
* quantisation noise (12 bit over 110 deg) is left out.

When this bound on se(f_wobble) / f_wobble is near or above the fit's 5 %
resolution limit (rule (c)), no fit can report that wobble as resolved with
honest standard errors, and an estimate within 5 % of the truth is luck.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.integrate

from realistic_logs import LEVER_RATIO, NOISE_FRACTION, Truth, _model

CHANNELS = ("steer_angle", "tilt_lever_angle")


def _after_pulse(truth: Truth):
    """(eigenvalues, (2, n_states) modal coefficients of the two channels at the pulse's end, the clean peaks)."""
    model = _model(truth.preset)
    A, B = model.state_matrices([truth.speed_kmh / 3.6])
    A, b = A[0], B[0][:, 0]
    s, d, pk = truth.hit_time_s, truth.pulse_duration_s, truth.pulse_peak_Nm
    sol = scipy.integrate.solve_ivp(lambda t, x: A @ x + b * pk * math.sin(math.pi * (t - s) / d), (s, s + d),
                                    np.zeros(A.shape[0]), method="DOP853", rtol=1e-11, atol=1e-14,
                                    dense_output=True)
    names = model.state_names
    C = np.zeros((2, A.shape[0]))
    C[0, names.index("delta")] = 1.0
    C[1, names.index("phi")] = LEVER_RATIO
    lam, V = np.linalg.eig(A)
    coef = (C @ V) * np.linalg.solve(V, sol.y[:, -1])[None, :]
    during = C @ sol.sol(np.linspace(s, s + d, 200))
    return lam, coef, np.max(np.abs(during), axis=1)


def mode_crlb(truth: Truth, record_end_s: float, *, start_delay_s: float = 0.0, rate_hz: float = 1000.0,
              noise_fraction: float = NOISE_FRACTION,
              known_real_roots: bool = False) -> dict[str, tuple[float, float]]:
    """Lower bounds of ``se(f) / f`` and ``se(sigma) / sigma``: ``{"weave": (.., ..), "wobble": (.., ..)}``
    (the truth's slowest and fastest complex pairs).

    ``start_delay_s``: the window starts this long after the pulse's end [s]; it ends at ``record_end_s``.
    """
    lam, coef, peak_during = _after_pulse(truth)
    t1 = truth.hit_time_s + truth.pulse_duration_s
    tau = np.arange(0.0, record_end_s - t1 - start_delay_s, 1.0 / rate_hz) + start_delay_s
    cplx = sorted((i for i in range(lam.size) if lam[i].imag > 1e-6), key=lambda i: lam[i].imag)
    E = np.exp(np.outer(tau, lam))                            # (n, states)
    clean = np.real(E @ coef.T)                               # (n, 2)
    peak = np.maximum(np.max(np.abs(clean), axis=0), peak_during)
    pairs = [cplx[0], cplx[-1]]                               # weave, wobble
    # Real roots the channels show (the zero roots of the path coordinates do not appear in delta or phi).
    reals = [] if known_real_roots else \
        [i for i in range(lam.size) if abs(lam[i].imag) <= 1e-6 and np.max(np.abs(coef[:, i])) > 1e-9]
    n = tau.size
    n_nl = 2 * len(pairs) + len(reals)
    n_lin = 2 * len(pairs) + len(reals) + 2                   # cos/sin per mode, one per real root, offset, drift
    P = n_nl + 2 * n_lin
    F = np.zeros((P, P))
    rho = truth.rho if truth.noise != "white" else 0.0
    for c in range(2):
        X = np.zeros((n, P))
        base = n_nl + c * n_lin
        for k, i in enumerate(pairs):
            a = 2.0 * coef[c, i]                              # the pair's part: Re(a e^{lam tau})
            e = E[:, i]
            X[:, 2 * k] = np.real(-tau * a * e)               # d/d sigma  (lam = -sigma + j omega)
            X[:, 2 * k + 1] = np.real(1j * tau * a * e)       # d/d omega
            X[:, base + 2 * k] = np.real(e)
            X[:, base + 2 * k + 1] = np.imag(e)
        for r, i in enumerate(reals):
            e = np.real(E[:, i])
            X[:, 2 * len(pairs) + r] = tau * np.real(coef[c, i]) * e   # d/d rate
            X[:, base + 2 * len(pairs) + r] = e
        X[:, base + n_lin - 2] = 1.0
        X[:, base + n_lin - 1] = tau
        sd = noise_fraction * peak[c]
        if rho:
            Z = np.empty_like(X)
            Z[0] = X[0] * math.sqrt(1.0 - rho ** 2)
            Z[1:] = X[1:] - rho * X[:-1]                      # the AR(1) inverse covariance, exactly
            Z /= sd * math.sqrt(1.0 - rho ** 2)
        else:
            Z = X / sd
        F += Z.T @ Z
    cov = np.linalg.inv(F)
    out = {}
    for k, label in enumerate(("weave", "wobble")):
        w, s = lam[pairs[k]].imag, -lam[pairs[k]].real
        out[label] = (math.sqrt(cov[2 * k + 1, 2 * k + 1]) / w, math.sqrt(cov[2 * k, 2 * k]) / s)
    return out
