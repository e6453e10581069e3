"""Variable projection (Golub & Pereyra 1973) with Kaufman's Jacobian and Levenberg-Marquardt steps.

Minimises ``||Y - Phi(theta) L||_F^2`` over ``theta`` with ``L`` eliminated by
linear least squares at every ``theta``: ``L(theta) = Phi^+ Y`` and the projected
residual ``R(theta) = P_perp Y``. Kaufman's approximation of the Jacobian,
``J_j = -P_perp dPhi/dtheta_j L``, gives the exact gradient ``J^T r`` (the term it
drops is orthogonal to the residual), so the minimiser is the exact
least-squares (= maximum-likelihood for white Gaussian noise) estimate.

Only the 2K + R nonlinear parameters are iterated; each iteration costs one basis
evaluation, one symmetric eigendecomposition of the (p, p) scaled Gram matrix and
a few small products.

Damping: Marquardt's diagonal scaling, ``mu`` updated by the gain ratio (actual over predicted cost
reduction) after an accepted step and doubled, then quadrupled, ... after rejected ones (Nielsen 1999). The
factor-of-ten rule it replaced rejected about 0.7 trial steps per iteration on track logs; measured 2026-12-25
on 12 realistic logs (ttw_ct29 at 70 km/h, white and AR(1)): 987 residual evaluations per log instead of 1448,
0.80 s per log instead of 1.14 s, the same estimates on 11 of the 12 logs and within 0.03 standard errors on
the twelfth (a flat optimum where the iteration stalls).

Stopping: converged when the relative cost reduction falls below ``ftol`` or the
step below ``xtol``; also when the iteration stalls (no step lowers the cost, or
the cap is reached while creeping) at a point where the Gauss-Newton model
promises less than :data:`STALL_CHI2` of the residual variance (tested against
MINPACK's Levenberg-Marquardt started there, tests/core/fitting/test_varpro.py).

References
----------
G. H. Golub, V. Pereyra, The differentiation of pseudo-inverses and nonlinear
least squares problems whose variables separate, SIAM J. Numer. Anal. 10 (1973).
L. Kaufman, A variable projection method for solving separable nonlinear least
squares problems, BIT 15 (1975).
H. B. Nielsen, Damping parameter in Marquardt's method, Report IMM-REP-1999-05,
Technical University of Denmark (1999).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .basis import ModelSpec, design_matrix, exponent_ok, model_derivatives
from .linalg import GramSolver, dot, tdot

#: A fit that stalls (no step lowers the cost, or the iteration cap is reached) counts as converged when what the
#: Gauss-Newton model still promises (:func:`newton_decrement`; at the cap, also what the last ``STALL_STEPS`` steps
#: gained) is below this fraction of the residual variance: a change of chi^2 of 1e-3, what moving one parameter by
#: 0.03 of its standard error costs. Flat directions (a nuisance real term whose rate the data barely fix) stall that way at their optimum; they
#: were rejected as "did not converge", and the order search fell back to fits without the vehicle's fast real root.
#: Measured 2026-12-15 on the realistic AR(1) logs of tests/core/fitting (ttw_ct29 at 70 km/h, seeds 0-99): R = 2
#: kept on 71 logs instead of 54; over the 54-log set every log that carries both modes now succeeds (28 of 28).
STALL_CHI2 = 1e-3
STALL_STEPS = 5


@dataclass(frozen=True)
class VarproSolution:
    """Result of :func:`solve`.

    Attributes
    ----------
    theta : (2K + R,) nonlinear parameters (sigma_k, omega_k, ..., lambda_r).
    L : (p, C) linear coefficients (same scaling as the Y that was fitted).
    residual : (n, C) ``Y - Phi L``.
    cost : sum of squared residuals.
    n_iter : LM iterations taken.
    converged : stopping test met (rather than the iteration cap).
    collapsed : indices of modes whose damped frequency went to zero
        (``omega_k T < 1e-3``): the least-squares optimum is on the boundary,
        a non-oscillatory pair ``(a + b tau) e^{-sigma tau}``, which this
        parametrisation reaches only in the limit; the iteration stops there.
    """

    theta: np.ndarray
    L: np.ndarray
    residual: np.ndarray
    cost: float
    n_iter: int
    converged: bool
    collapsed: tuple[int, ...] = ()


def _project(Phi: np.ndarray, Y: np.ndarray):
    """Linear least squares: (solver, L, residual), or None when Phi is rank deficient."""
    if Phi.shape[1] == 0:
        return None, np.empty((0, Y.shape[1])), Y.copy()
    gs = GramSolver(Phi)
    if not gs.ok:
        return None
    L = gs.solve(tdot(Phi, Y))
    return gs, L, Y - dot(Phi, L)


def _projected_jacobian(Phi: np.ndarray, L: np.ndarray, gs: GramSolver, spec: ModelSpec,
                        tau: np.ndarray) -> np.ndarray:
    """Kaufman's Jacobian of the projected residual, ``-P_perp (dPhi/dtheta) L``, as (n C, m).

    ``tau`` (n,) sample times from the window start [s]; ``gs`` solves Phi^T Phi.
    """
    n, C = Phi.shape[0], L.shape[1]
    m = spec.n_nonlinear
    D = model_derivatives(Phi, L, spec, tau).reshape(n, m * C)   # (n, m, C) flattened
    D = D - dot(Phi, gs.solve(tdot(Phi, D)))                    # P_perp dPhi L
    return -D.reshape(n, m, C).transpose(0, 2, 1).reshape(n * C, m)


def evaluate(theta: np.ndarray, Y: np.ndarray, dt: float, spec: ModelSpec, mask: np.ndarray | None = None,
             fixed: np.ndarray | None = None):
    """(cost, solver, L, residual, Phi) at theta, or None when infeasible/rank deficient.

    ``mask`` (n,) of 0/1 drops rows (dropouts): their basis rows are zeroed, and
    Y must be zero there. A damped frequency at or above the Nyquist frequency
    ``pi / dt`` is infeasible (it would alias onto a lower one). ``fixed`` (n, q):
    basis columns with no nonlinear parameter (a real term whose rate is held),
    appended after the baseline; their coefficients are the last q rows of L.
    """
    n = Y.shape[0]
    if not exponent_ok(theta, spec, n * dt):
        return None
    if spec.n_modes and np.max(theta[1:2 * spec.n_modes:2]) >= np.pi / dt:
        return None
    Phi = design_matrix(theta, spec, n, dt)
    if fixed is not None:
        Phi = np.column_stack([Phi, fixed])
    if mask is not None:
        Phi = Phi * mask[:, None]
    if not np.all(np.isfinite(Phi)):
        return None
    proj = _project(Phi, Y)
    if proj is None:
        return None
    gs, L, Res = proj
    return float(np.einsum("ij,ij->", Res, Res)), gs, L, Res, Phi


def solve(Y: np.ndarray, dt: float, spec: ModelSpec, theta0: np.ndarray, *,
          max_iter: int = 60, ftol: float = 1e-12, xtol: float = 1e-9,
          mask: np.ndarray | None = None, fixed: np.ndarray | None = None) -> VarproSolution | None:
    """Fit theta by variable projection from ``theta0``.

    Parameters
    ----------
    Y : (n, C) samples, uniformly spaced by ``dt`` [s], already weighted.
    dt : sample interval [s].
    spec : model shape.
    theta0 : (2K + R,) starting point (``omega_k > 0``).
    max_iter : cap on LM iterations.
    mask : (n,) 0/1 row weights (0 = dropout; Y must be 0 there), or None.
    fixed : (n, q) basis columns without a nonlinear parameter (:func:`evaluate`), or None.
    ftol, xtol : stop when the relative cost reduction is below ``ftol`` or the
        largest step is below ``xtol (|theta| + 1/T)``.

    Returns
    -------
    VarproSolution, or None when ``theta0`` is infeasible.
    """
    Y = np.asarray(Y, dtype=float)
    n, C = Y.shape
    theta = np.asarray(theta0, dtype=float).copy()
    tau = np.arange(n) * dt
    duration = n * dt
    cur = evaluate(theta, Y, dt, spec, mask, fixed)
    if cur is None:
        return None
    cost, gs, L, Res, Phi = cur
    m = theta.size
    if m == 0:
        return VarproSolution(theta, L, Res, cost, 0, True)
    mu = None
    nu = 2.0           # growth of mu over successive rejected steps (Nielsen)
    converged = False
    collapsed: tuple[int, ...] = ()
    # Rounding floor of the cost: below it no step can be told from another.
    cost_floor = 1e-24 * float(np.einsum("ij,ij->", Y, Y))
    n_rows = n if mask is None else float(np.count_nonzero(mask))

    def s2_of(c: float) -> float:
        return c / max(n_rows * C - m, 1.0)

    gains: list[float] = []
    it = 0
    for it in range(1, max_iter + 1):
        J = _projected_jacobian(Phi, L, gs, spec, tau)
        r = Res.reshape(n * C)
        g = tdot(J, r)
        H = tdot(J, J)
        dH = np.diag(H).copy()
        dH[dH <= 0] = 1.0
        if mu is None:
            mu = 1e-4
        accepted = False
        stationary = False
        for attempt in range(12):
            A = H + mu * np.diag(dH)
            try:
                step = -np.linalg.solve(A, g)
            except np.linalg.LinAlgError:
                mu *= 10.0
                continue
            predicted = -(g @ step + 0.5 * step @ (H @ step))
            small_step = np.max(np.abs(step) / (np.abs(theta) + 1.0 / duration)) < xtol
            if small_step or predicted <= ftol * cost + cost_floor:
                stationary = attempt == 0   # judged at the adaptive damping only
                break
            trial = theta + step
            # omega -> |omega|: the sign flip is absorbed by the sine coefficient.
            trial[1:2 * spec.n_modes:2] = np.abs(trial[1:2 * spec.n_modes:2])
            new = evaluate(trial, Y, dt, spec, mask, fixed)
            if new is not None and new[0] <= cost:
                accepted = True
                break
            mu *= nu
            nu *= 2.0
        if stationary:
            converged = True
            break
        if not accepted:
            # An exact fit (nothing left to reduce), or a stall at a statistically flat optimum.
            converged = cost <= 1e4 * cost_floor or newton_decrement(H, g, dH) <= STALL_CHI2 * s2_of(cost)
            break
        new_cost = new[0]
        cost_before = cost
        gains.append(cost - new_cost)
        small_gain = (cost - new_cost) <= ftol * cost + cost_floor
        theta = trial
        cost, gs, L, Res, Phi = new
        # Nielsen's update: damping lowered by up to 3x where the step did what the model promised, raised where it
        # gained little of it.
        gain_ratio = (cost_before - cost) / max(predicted, 1e-300)
        mu = max(mu * max(1.0 / 3.0, 1.0 - (2.0 * gain_ratio - 1.0) ** 3), 1e-12)
        nu = 2.0
        collapsed = tuple(int(k) for k in np.flatnonzero(theta[1:2 * spec.n_modes:2] * duration < 1e-3))
        if small_gain or collapsed:
            converged = True
            break
    if not converged and it == max_iter and len(gains) >= STALL_STEPS and \
            sum(gains[-STALL_STEPS:]) <= STALL_CHI2 * s2_of(cost) and \
            newton_decrement(H, g, dH) <= STALL_CHI2 * s2_of(cost):
        converged = True      # creeping along a flat direction at the cap
    return VarproSolution(theta, L, Res, cost, it, converged, collapsed)


def theta_covariance(theta: np.ndarray, Y: np.ndarray, dt: float, spec: ModelSpec, residual_variance: float,
                     mask: np.ndarray | None = None, fixed: np.ndarray | None = None) -> np.ndarray | None:
    """Covariance of the nonlinear parameters alone, ``s^2 (J^T J)^-1`` with Kaufman's projected Jacobian.

    The theta block of :func:`full_covariance` (the linear coefficients eliminated: the
    Schur complement of the Fisher information), here also with ``fixed`` columns.
    None when theta is infeasible or the information is singular.
    """
    ev = evaluate(theta, Y, dt, spec, mask, fixed)
    if ev is None:
        return None
    _, gs, L, _, Phi = ev
    J = _projected_jacobian(Phi, L, gs, spec, np.arange(Y.shape[0]) * dt)
    H = tdot(J, J)
    scale = np.sqrt(np.diag(H))
    if not np.all(np.isfinite(scale)) or np.any(scale <= 0):
        return None
    w, V = sla.eigh(H / np.outer(scale, scale), driver="ev", check_finite=False)
    if not w[0] > 1e-13 * w[-1]:
        return None
    return residual_variance * ((V / w) @ V.T) / np.outer(scale, scale)


def newton_decrement(H: np.ndarray, g: np.ndarray, dH: np.ndarray) -> float:
    """``g^T H^-1 g / 2``: the cost reduction the Gauss-Newton model promises from here (inf when H is singular)."""
    try:
        step = np.linalg.solve(H + 1e-10 * np.diag(dH), g)
    except np.linalg.LinAlgError:
        return float("inf")
    val = 0.5 * float(g @ step)
    return val if np.isfinite(val) else float("inf")


def full_covariance(theta: np.ndarray, L: np.ndarray, Y: np.ndarray, dt: float,
                    spec: ModelSpec, residual_variance: float, mask: np.ndarray | None = None) -> np.ndarray:
    """Covariance of all parameters, ``s^2 (J^T J)^-1`` with the full (unprojected) Jacobian.

    Parameter order: theta (2K + R), then the p linear coefficients of channel 0,
    then channel 1, ... (``L[:, c]``). Singular directions give ``inf`` variances.
    """
    n, C = Y.shape
    p, m = spec.n_linear, spec.n_nonlinear
    tau = np.arange(n) * dt
    Phi = design_matrix(theta, spec, n, dt)
    if mask is not None:
        Phi = Phi * mask[:, None]
    D = model_derivatives(Phi, L, spec, tau)          # (n, m, C)
    P = m + p * C
    # Fisher information in blocks: theta-theta, theta-linear, linear-linear.
    F = np.zeros((P, P))
    Dc = np.ascontiguousarray(D.transpose(2, 0, 1))    # (C, n, m)
    G = tdot(Phi, Phi)
    for c in range(C):
        F[:m, :m] += tdot(Dc[c], Dc[c])
        sl = slice(m + c * p, m + (c + 1) * p)
        cross = tdot(Dc[c], Phi)                       # (m, p)
        F[:m, sl] = cross
        F[sl, :m] = cross.T
        F[sl, sl] = G
    scale = np.sqrt(np.diag(F))
    scale[scale == 0] = 1.0
    Fs = F / np.outer(scale, scale)
    w, V = sla.eigh(Fs, driver="ev", check_finite=False)   # see pencil.py: no divide and conquer
    tol = 1e-13 * max(w.max(), 1e-300)
    inv_w = np.where(w > tol, 1.0 / np.where(w > tol, w, 1.0), np.inf)
    if np.all(np.isfinite(inv_w)):
        cov = (V * inv_w) @ V.T
    else:
        # Directions the data do not determine: infinite variance along them.
        good = np.isfinite(inv_w)
        cov = (V[:, good] * inv_w[good]) @ V[:, good].T
        bad = V[:, ~good]
        weight = np.sum(bad ** 2, axis=1)
        diag = np.diag(cov).copy()
        diag[weight > 1e-6] = np.inf
        np.fill_diagonal(cov, diag)
    # A parameter the data do not determine (a nuisance real term with no amplitude) may have a column scale so
    # small that its variance overflows: an infinite variance is the answer (reported as not resolved).
    with np.errstate(over="ignore"):
        return residual_variance * cov / np.outer(scale, scale)
