"""The nonlinear path of the equivalent model: saturating tyres, exact lag states.

:func:`nonlinear_system` builds the right-hand side, its analytic Jacobian and the
outputs for one speed; :meth:`ttw_core.models.sharp71.Sharp71Equivalent.nonlinear_system`
calls it.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..effects.contributions import TyreLag
from .base import NonlinearSystem


def nonlinear_system(model, speed_mps: float) -> NonlinearSystem:
    """Small-angle mechanics with saturating tyres and exact lag states.

    States: (q, q', front_slip_lagged, rear_slip_lagged), q including the
    coordinates added by effects. Tyre characteristics are
    Magic-Formula-type curves ``D sin(C atan(B x))`` (shapes of Fig. 7)
    whose slope at zero equals the linear coefficient of Table 4 (B C D = C),
    peaks from ``params.tyre_shape``:

    * side force ``Fy_alpha(alphabar)``, aligning torque ``Mz(alphabar)`` (sign
      reverses beyond its peak when the shape factor exceeds 1),
    * camber thrust ``Fy_gamma(gamma)``; combined side force is their sum
      (the paper neglects slip-camber interaction, Sect. 3 assumption 6).

    Relaxation lengths are the parameter set's, or those of a
    ``tyre_relaxation_lag`` / ``tyre_lateral_compliance`` effect; a tyre with
    zero relaxation length has no lag state (its slip is algebraic).
    Effects' structural coordinates and steer impedances enter the (linear)
    mechanics; nonlinear generalised forces (``steering_coulomb_friction``)
    are added to the right-hand side. Vertical loads stay at their static
    values (no lateral load transfer: a single-track equivalent).
    Linearising this system about x = 0 gives exactly :meth:`state_matrices`
    of the same model with a tyre-lag effect (except for nonlinear-only
    effects, whose linearisation at zero is not their linear contribution).
    """
    V = float(model.check_speeds([speed_mps], name="speed_mps")[0])
    asm = model._assembly_for("nonlinear")
    if asm.lag is None:
        asm = replace(asm, lag=TyreLag())          # lag states with the parameter set's sigma
    P = asm.parts
    n = P.M_mech.shape[0]
    sig_all = asm.sigma(np.array([V]))[0]
    lagged = np.flatnonzero(sig_all > 0)
    sig = sig_all[lagged]
    ts = model.params.tyre_shape
    Dy = ts.side_force_peak_per_load * P.Fz
    Cy = ts.side_force_shape
    By = P.C_alpha / (Cy * Dy)
    Dm = ts.aligning_peak_per_load_m * P.Fz
    Cm = ts.aligning_shape
    Bm = np.where(P.C_Mz > 0, P.C_Mz / (Cm * Dm), 0.0)
    Dg = ts.camber_force_peak_per_load * P.Fz
    Cg = ts.camber_force_shape
    Bg = np.where(P.C_gamma > 0, P.C_gamma / (Cg * Dg), 0.0)
    Cmech = P.C_mech0 + V * P.C_mech1
    # Everything linear is folded into one matrix once per speed (M_mech is constant):
    # x' = L x + G_F fy + G_M mz + b u + sum_k e_k f_k(q_k, q_k'),
    # with the tyre forces acting through M^-1 wF^T and M^-1 wM^T.
    Minv = np.linalg.inv(P.M_mech)
    nl = lagged.size
    N = 2 * n + nl
    L = np.zeros((N, N))
    L[:n, n:2 * n] = np.eye(n)
    L[n:2 * n, :n] = -Minv @ P.K_mech
    L[n:2 * n, n:2 * n] = -Minv @ Cmech
    S = np.hstack([P.sq, P.sqd / V])                   # slip = S @ x[:2n]
    Gq = np.hstack([P.gq, np.zeros_like(P.gq)])         # camber = Gq @ x[:2n]
    GF = Minv @ P.wF.T                                  # (n, 2)
    GM = Minv @ P.wM.T
    bu = Minv @ P.F[:, 0]
    k_over_sig = V / sig
    for j, i in enumerate(lagged):                      # lag rows: z' = (V/sigma)(alpha - z)
        L[2 * n + j, :2 * n] = k_over_sig[j] * S[i]
        L[2 * n + j, 2 * n + j] = -k_over_sig[j]
    algebraic = np.setdiff1d(np.arange(2), lagged)
    forces = tuple((k, fn, Minv[:, k].copy()) for k, fn in asm.forces)
    ratio = model.params.tilt_lever_ratio

    def tyre_forces(abar: np.ndarray, gamma: np.ndarray):
        fy = Dy * np.sin(Cy * np.arctan(By * abar)) - Dg * np.sin(Cg * np.arctan(Bg * gamma))
        mz = -Dm * np.sin(Cm * np.arctan(Bm * abar))
        return fy, mz

    def slips(x: np.ndarray) -> np.ndarray:
        abar = S @ x[:2 * n] if algebraic.size else np.empty(2)
        abar[lagged] = x[2 * n:]
        return abar

    def rhs(t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        abar = slips(x)
        fy, mz = tyre_forces(abar, Gq @ x[:2 * n])
        dx = L @ x
        dx[n:2 * n] += GF @ fy + GM @ mz + bu * float(u[0])
        for k, fn, col in forces:
            dx[n:2 * n] += col * float(fn(x[k], x[n + k]))
        return dx

    def _dmf(D, C, B, xv):
        # d/dx [D sin(C atan(B x))]
        return D * np.cos(C * np.arctan(B * xv)) * C * B / (1.0 + (B * xv) ** 2)

    def jacobian(t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        abar = slips(x)
        gamma = Gq @ x[:2 * n]
        dfy_da = _dmf(Dy, Cy, By, abar)
        dfy_dg = -_dmf(Dg, Cg, Bg, gamma)
        dmz_da = -_dmf(Dm, Cm, Bm, abar)
        J = L.copy()
        # slip sensitivity: lagged tyres through their state, algebraic ones through S
        dA = np.zeros((2, N))
        for j, i in enumerate(lagged):
            dA[i, 2 * n + j] = 1.0
        for i in algebraic:
            dA[i, :2 * n] = S[i]
        dG = np.zeros((2, N)); dG[:, :2 * n] = Gq
        J[n:2 * n] += GF @ (dfy_da[:, None] * dA + dfy_dg[:, None] * dG) + GM @ (dmz_da[:, None] * dA)
        for k, fn, col in forces:
            qk, vk = x[k], x[n + k]
            hq = 1e-7 * max(1.0, abs(qk)); hv = 1e-7 * max(1e-3, abs(vk))
            dq = (float(fn(qk + hq, vk)) - float(fn(qk - hq, vk))) / (2 * hq)
            dv = (float(fn(qk, vk + hv)) - float(fn(qk, vk - hv))) / (2 * hv)
            J[n:2 * n, k] += col * dq
            J[n:2 * n, n + k] += col * dv
        return J

    names = asm.dof_names
    i_phi, i_delta = names.index("phi"), names.index("delta")
    i_v, i_r = n + names.index("y"), n + names.index("psi")

    def outputs(xs: np.ndarray) -> dict[str, np.ndarray]:
        xs = np.asarray(xs)
        return {"steer_angle": xs[i_delta], "roll_angle": xs[i_phi], "tilt_lever_angle": ratio * xs[i_phi],
                "yaw_rate": xs[i_r], "lateral_velocity": xs[i_v]}

    state_names = names + tuple(f"{d}_dot" for d in names) + tuple(model.lag_state_names[i] for i in lagged)
    units = asm.dof_units + tuple(f"{u}/s" for u in asm.dof_units) + ("rad",) * nl
    return NonlinearSystem(V, state_names, units, model.input_names, rhs, outputs, jacobian=jacobian,
                           initial_state=np.zeros(len(state_names)))
