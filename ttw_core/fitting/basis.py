"""The Eq. 9 model as a linear combination of nonlinear basis functions.

For C channels observed at N uniformly spaced times ``tau_n = n dt`` (the time
since the start of the fitted window) the model is::

    y_c(tau) = sum_k e^{-sigma_k tau} (a_kc cos(omega_k tau) + b_kc sin(omega_k tau))   (modes)
             + sum_r g_rc e^{-lambda_r tau}                                              (real terms)
             + o_c [+ d_c tau]                                                            (baseline)

i.e. ``Y = Phi(theta) L`` with the nonlinear parameters shared by every channel,
``theta = (sigma_1, omega_1, ..., sigma_K, omega_K, lambda_1, ..., lambda_R)``, and
the linear coefficients ``L`` (p, C) one column per channel. Each mode is the
real part of one term of Amati et al. (2011) Eq. 9,
``delta_0k exp(omega_nk (-zeta_k + j sqrt(1 - zeta_k^2)) t)`` with
``sigma_k = omega_nk zeta_k`` and ``omega_k = omega_nk sqrt(1 - zeta_k^2)``.

Column order of ``Phi``: ``[cos_1, sin_1, ..., cos_K, sin_K, exp_1, ..., exp_R,
1, tau]`` (the last two as the baseline asks).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

BASELINES = ("none", "offset", "drift")

# Largest |growth| e^{x} allowed over the window; beyond it a step is rejected.
MAX_EXPONENT = 60.0


@dataclass(frozen=True)
class ModelSpec:
    """Shape of an Eq. 9 model.

    Attributes
    ----------
    n_modes : K, damped oscillatory modes (two nonlinear parameters each).
    n_real : R, real (non-oscillatory) exponential terms (one each).
    baseline : ``"none"``, ``"offset"`` (a constant per channel) or ``"drift"``
        (a constant plus a linear trend per channel).
    """

    n_modes: int
    n_real: int = 0
    baseline: str = "offset"

    def __post_init__(self):
        if self.n_modes < 0 or self.n_real < 0:
            raise ValueError(f"n_modes and n_real must be >= 0, got {self.n_modes}, {self.n_real}")
        if self.baseline not in BASELINES:
            raise ValueError(f"baseline must be one of {BASELINES}, got {self.baseline!r}")

    @property
    def n_baseline(self) -> int:
        return {"none": 0, "offset": 1, "drift": 2}[self.baseline]

    @property
    def n_nonlinear(self) -> int:
        return 2 * self.n_modes + self.n_real

    @property
    def n_linear(self) -> int:
        return 2 * self.n_modes + self.n_real + self.n_baseline

    def n_parameters(self, n_channels: int) -> int:
        """All free parameters of a joint fit of ``n_channels`` channels."""
        return self.n_nonlinear + self.n_linear * n_channels

    def theta_names(self) -> tuple[str, ...]:
        names = []
        for k in range(self.n_modes):
            names += [f"sigma_{k}", f"omega_{k}"]
        names += [f"lambda_{r}" for r in range(self.n_real)]
        return tuple(names)


def poles_of(theta: np.ndarray, spec: ModelSpec) -> np.ndarray:
    """Continuous-time poles [1/s]: ``-sigma_k + j omega_k`` then ``-lambda_r``."""
    theta = np.asarray(theta, dtype=float)
    K = spec.n_modes
    s = np.empty(K + spec.n_real, dtype=complex)
    s[:K] = -theta[0:2 * K:2] + 1j * theta[1:2 * K:2]
    s[K:] = -theta[2 * K:]
    return s


def uniform_exponentials(poles: np.ndarray, n: int, dt: float, block: int = 64) -> np.ndarray:
    """``exp(p tau_i)`` for ``tau_i = i dt``, i < n, as an (n, len(poles)) complex array.

    Computed as ``exp(p B m dt) * exp(p j dt)`` with ``i = B m + j``: two short
    exponentials and one outer product instead of n * len(poles) complex
    exponentials; exact to rounding (no recurrence).
    """
    poles = np.asarray(poles, dtype=complex)
    if poles.size == 0:
        return np.empty((n, 0), dtype=complex)
    n_blocks = -(-n // block)
    small = np.exp(np.outer(np.arange(block) * dt, poles))
    big = np.exp(np.outer(np.arange(n_blocks) * (block * dt), poles))
    return (big[:, None, :] * small[None, :, :]).reshape(n_blocks * block, poles.size)[:n]


def design_matrix(theta: np.ndarray, spec: ModelSpec, n: int, dt: float,
                  tau: np.ndarray | None = None) -> np.ndarray:
    """The basis ``Phi`` (n, p) at ``tau = i dt`` (or at the given ``tau`` [s])."""
    s = poles_of(theta, spec)
    if tau is None:
        E = uniform_exponentials(s, n, dt)
        tau_col = np.arange(n) * dt
    else:
        tau_col = np.asarray(tau, dtype=float)
        E = np.exp(np.outer(tau_col, s))
    return _assemble(E, spec, tau_col)


def _assemble(E: np.ndarray, spec: ModelSpec, tau: np.ndarray) -> np.ndarray:
    K, R = spec.n_modes, spec.n_real
    Phi = np.empty((E.shape[0], spec.n_linear))
    Phi[:, 0:2 * K:2] = E[:, :K].real
    Phi[:, 1:2 * K:2] = E[:, :K].imag
    Phi[:, 2 * K:2 * K + R] = E[:, K:].real
    if spec.n_baseline >= 1:
        Phi[:, 2 * K + R] = 1.0
    if spec.n_baseline == 2:
        Phi[:, 2 * K + R + 1] = tau
    return Phi


def model_derivatives(Phi: np.ndarray, L: np.ndarray, spec: ModelSpec, tau: np.ndarray) -> np.ndarray:
    """``d(Phi L)/d theta_j`` for every nonlinear parameter, shape (n, n_theta, C).

    With ``E = e^{(-sigma + j omega) tau}``: ``dE/dsigma = -tau E`` and
    ``dE/domega = j tau E``; for a real term ``d e^{-lambda tau}/dlambda = -tau e^{-lambda tau}``.
    """
    K, R = spec.n_modes, spec.n_real
    n, C = Phi.shape[0], L.shape[1]
    D = np.empty((n, spec.n_nonlinear, C))
    t = tau[:, None, None]
    if K:
        c, s = Phi[:, 0:2 * K:2, None], Phi[:, 1:2 * K:2, None]          # (n, K, 1)
        a, b = L[None, 0:2 * K:2, :], L[None, 1:2 * K:2, :]              # (1, K, C)
        D[:, 0:2 * K:2, :] = -t * (c * a + s * b)
        D[:, 1:2 * K:2, :] = t * (c * b - s * a)
    if R:
        D[:, 2 * K:2 * K + R, :] = -t * (Phi[:, 2 * K:2 * K + R, None] * L[None, 2 * K:2 * K + R, :])
    return D


def exponent_ok(theta: np.ndarray, spec: ModelSpec, duration_s: float) -> bool:
    """False when a growing term would overflow over the window, or omega <= 0."""
    K = spec.n_modes
    rates = np.concatenate([theta[0:2 * K:2], theta[2 * K:]])
    if rates.size and np.max(-rates) * duration_s > MAX_EXPONENT:
        return False
    if K and np.min(theta[1:2 * K:2]) <= 0.0:
        return False
    return bool(np.all(np.isfinite(theta)))
