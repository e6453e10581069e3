"""The four-DOF equivalent motorcycle model (Amati 2011 Sect. 3.4, Appendix 2).

After Sharp (1971) *The stability and control of motorcycles*, J. Mech. Eng. Sci.
13, as used by Amati et al. (2011) with the TTW's equivalent parameters (Table 4).
Two rigid bodies (rear frame with rider; front body steering about an inclined
axis), linear tyres with side-slip, camber and aligning coefficients scaled by
the axle loads (Eq. 8), first-order tyre relaxation (Eq. A10) written in its
quasi-static form, contact-point migration through the crown radius (Eq. 4),
wheel-spin gyroscopics and viscous steering damping.

The extraction of Eq. A12-A14 is scrambled and some printed entries cannot all
hold under one sign convention; every entry below is rebuilt from the physics
(Newton-Euler about the total centre of mass G, linearised for straight running)
and the printed equations were used only as a cross-check. Where our entry
differs from the printed one, the comment says so (README: "Equivalent model:
where we differ from Appendix 2").

Coordinates and signs (ISO, x forward, y left, z up):

* ``y``     lateral displacement of the ground point below G, in the yawing
            frame (``y_dot`` is the lateral velocity v) [m]
* ``psi``   yaw angle, positive turning left [rad]
* ``phi``   roll angle about the ground line, positive leaning right [rad]
* ``delta`` steer angle about the steering axis, positive steering left [rad]

Tyres (front i=1, rear i=2): slip ``alpha_i`` positive when the wheel heads to
the left of its velocity, side force ``Fy_i = C_ialpha * alphabar_i - C_igamma *
gamma_i`` (positive to the left; camber ``gamma_i`` positive leaning right),
aligning moment ``Mz_i = -C_iMz * alphabar_i`` (about z, restoring). This is Eq. 8
with the paper's signs absorbed into the definition of the angles.

Tyre lag (Eq. A10): ``alphabar = alpha / (1 + (sigma/V) s)``. Appendix 2 writes it
quasi-statically, ``alphabar ~ alpha - (sigma/V) alpha_dot``; that is what the
M, C, K of this model contain (hence the sigma/V^2 terms in M). The expansion
needs ``|lambda| sigma / V << 1`` for every mode ``lambda``; :meth:`lag_parameter`
gives that number and :func:`ttw_core.stability.eigen_sweep` flags speeds where
it exceeds 0.5. Below :meth:`min_speed_mps` the quasi-static mass matrix is
singular and the model refuses to answer (``SpeedError``). The exact lag-state
form is :meth:`Sharp71Equivalent.lag_state_descriptor` (used by the
``tyre_relaxation_lag`` effect and by the nonlinear path).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import ClassVar

import numpy as np
import scipy.linalg

from ..params.ttw import EquivalentMotorcycleParameters
from . import register
from .base import Model, NonlinearSystem

#: A lag parameter |lambda| sigma / V above this flags the quasi-static expansion as untrustworthy.
QUASI_STATIC_LAG_LIMIT = 0.5


@dataclass(frozen=True)
class Sharp71Parts:
    """Speed-independent building blocks of the equivalent model.

    ``M_mech q'' + (C_mech0 + V C_mech1) q' + K_mech q = sum_i Q_i + F u`` with the
    tyre generalised forces ``Q_i = wF_i Fy_i + wM_i Mz_i``. Tyre kinematics:
    ``alpha_i = sq_i . q + (sqd_i . q') / V``, camber ``gamma_i = gq_i . q``.

    Arrays: M_mech, C_mech0, C_mech1, K_mech (4, 4); F (4, 1); wF, wM, sq, sqd,
    gq (2, 4) (rows: front, rear); C_alpha, C_gamma, C_Mz, sigma, Fz (2,).
    """

    M_mech: np.ndarray
    C_mech0: np.ndarray
    C_mech1: np.ndarray
    K_mech: np.ndarray
    F: np.ndarray
    wF: np.ndarray
    wM: np.ndarray
    sq: np.ndarray
    sqd: np.ndarray
    gq: np.ndarray
    C_alpha: np.ndarray
    C_gamma: np.ndarray
    C_Mz: np.ndarray
    sigma: np.ndarray
    Fz: np.ndarray


def build_parts(p: EquivalentMotorcycleParameters) -> Sharp71Parts:
    """Assemble :class:`Sharp71Parts` from Table 4 parameters (SI).

    Every entry is derived by Newton-Euler about G for small motions in straight
    running; comments give the origin of each term and the printed Eq. A12-A14
    entry it corresponds to (rows/columns ordered y, psi, phi, delta).
    """
    m, m1 = p.total_mass_kg, p.front_mass_kg
    Jx, Jz, Jxz = p.Jx_kgm2, p.Jz_kgm2, p.Jxz_kgm2
    J1z, J1xz = p.front_Jz_kgm2, p.front_Jxz_kgm2
    a, b, c1, e, h, h1 = p.a_m, p.b_m, p.c1_m, p.e_m, p.h_m, p.h1_m
    e1 = p.e1_m  # trail normal to the steering axis ('CT, x1 direction')
    eta = p.caster_angle_rad
    se, ce = math.sin(eta), math.cos(eta)
    g = p.gravity_mps2
    Fz1, Fz2 = p.Fz1_N, p.Fz2_N
    rt = p.crown_radius_m

    # -- inertia (Eq. A12 without the tyre-lag terms) ---------------------------
    # Front-body angular momentum per unit steer rate, about G1, resolved in
    # vehicle axes: steering axis s = (-sin eta, 0, cos eta), x1 = (cos eta, 0, sin eta):
    #   H = J1xz dd x1 + J1z dd s  ->  yaw: J1z cos eta + J1xz sin eta,
    #                                  roll: -J1z sin eta + J1xz cos eta.
    # (These two printed entries fix the convention: J1xz, and so Jxz, are tensor entries.)
    yaw_steer = m1 * e * c1 + J1z * ce + J1xz * se
    roll_steer = -m1 * e * h1 - J1z * se + J1xz * ce
    M = np.array([
        # y: m(v' + V r) - m h phi'' + m1 e delta'' (G is the total centre of mass, so no psi'' term)
        [m, 0.0, -m * h, m1 * e],
        # psi: about the vertical through G.
        [0.0, Jz, Jxz, yaw_steer],
        # phi: about the ground line. Jx is central (Jx + Jz >= Jy only holds for the
        # central value: 128.98 + 104.86 >= 222.65), so the parallel-axis term m h^2 is
        # added here; the printed M33 = Jx omits it.
        [-m * h, Jxz, Jx + m * h * h, roll_steer],
        # delta: front body about the steering axis: J1z (central, z1 parallel to the
        # axis) + m1 e^2. The printed M44 = J1x is the roll inertia of body 1, which
        # enters no consistent equation (Jx already holds the whole vehicle).
        [m1 * e, yaw_steer, roll_steer, J1z + m1 * e * e],
    ])

    # -- velocity-proportional mechanical terms (Eq. A13 without tyres) ---------
    hs1 = p.Jp1_kgm2 / p.R01_m           # front spin momentum per unit speed [kg m]
    hs = hs1 + p.Jp2_kgm2 / p.R02_m      # total spin momentum per unit speed [kg m]
    # Spin angular momentum points along +y (left) for forward rolling; omega x H gives
    # the gyroscopic couples. Matches printed C23, C32, C34, C42, C43, C24 (gyro part).
    C1 = np.array([
        [0.0, m, 0.0, 0.0],                              # m V r (centripetal)
        [0.0, 0.0, hs, -hs1 * se],                       # yaw: +hs phi', front spin x steer
        [0.0, -(m * h + hs), 0.0, -hs1 * ce],            # roll: -m h V r - spin x yaw
        [0.0, m1 * e + hs1 * se, hs1 * ce, 0.0],         # steer: m1 e V r + spin couples
    ])
    C0 = np.zeros((4, 4))
    C0[3, 3] = p.steer_damping_Nms_per_rad               # c_delta

    # -- gravity, normal loads and crown radius (Eq. A14 without tyre forces) ---
    # Roll: weight at G moves -h phi (destabilising); each vertical load acts at the
    # contact point displaced by -rt*gamma (migration, Eq. 4), counted ONCE (the
    # printed -mg(h - rt) + Fz1 rt + Fz2 rt counts it twice).
    # Steer-roll coupling: weight of body 1 (offset e ahead of the axis) and the front
    # normal load (trail e1 behind it); symmetric conservative part, as in Meijaard
    # 2007's K0 (S_A g = m1 g e + Fz1 e1).
    SA = m1 * g * e + Fz1 * e1
    K = np.zeros((4, 4))
    K[2, 2] = -m * g * h + (Fz1 + Fz2) * rt
    K[2, 3] = SA - Fz1 * rt * se
    K[3, 2] = SA - Fz1 * rt * se
    K[3, 3] = -SA * se + Fz1 * rt * se * se

    F = np.array([[0.0], [0.0], [0.0], [1.0]])  # steering torque on the steer equation

    # -- tyres ---------------------------------------------------------------
    # Side force at the contact point: lateral 1, yaw +a / -b, steer -e1 (a leftward
    # force behind the axis turns the wheel right). Aligning moment about z: yaw 1,
    # steer cos eta (projection of z on the steering axis).
    wF = np.array([[1.0, a, 0.0, -e1], [1.0, -b, 0.0, 0.0]])
    wM = np.array([[0.0, 1.0, 0.0, ce], [0.0, 1.0, 0.0, 0.0]])
    # Slip: front wheel heads delta cos eta; contact-point lateral velocity
    # v + a r - e1 delta' (Sharp 1971: alpha_f = delta cos eps - (v + a r - t delta')/u).
    sq = np.array([[0.0, 0.0, 0.0, ce], [0.0, 0.0, 0.0, 0.0]])
    sqd = np.array([[-1.0, -a, 0.0, e1], [-1.0, b, 0.0, 0.0]])
    # Camber: front wheel leans phi - delta sin eta (steering left tips it left).
    gq = np.array([[0.0, 0.0, 1.0, -se], [0.0, 0.0, 1.0, 0.0]])
    Fz = np.array([Fz1, Fz2])
    C_alpha = np.array([p.C1alpha_per_load, p.C2alpha_per_load]) * Fz
    C_gamma = np.array([p.C1gamma_per_load, p.C2gamma_per_load]) * Fz
    C_Mz = np.array([p.C1Mz_per_load_m, p.C2Mz_per_load_m]) * Fz
    sigma = np.array([p.front_relaxation_length_m, p.rear_relaxation_length_m])
    return Sharp71Parts(M, C0, C1, K, F, wF, wM, sq, sqd, gq, C_alpha, C_gamma, C_Mz, sigma, Fz)


@register
class Sharp71Equivalent(Model):
    """Four-DOF equivalent motorcycle of the TTW (Amati 2011 Sect. 3.4, App. 2).

    ``M(V) q'' + C(V) q' + K q = F T`` with q = (y, psi, phi, delta) and T the
    steering torque [N m]; ``M = M0 + M2 / V^2``, ``C = C0 + V C1 + Cm1 / V``.

    Examples
    --------
    >>> from ttw_core.params.presets import get_preset
    >>> model = Sharp71Equivalent(get_preset("ttw_ct29").params)
    >>> sys = model.linearize(65 / 3.6)
    >>> sys.A.shape, sys.state_names[:4]
    ((8, 8), ('y', 'psi', 'phi', 'delta'))
    """

    name: ClassVar[str] = "sharp71_equivalent"
    description: ClassVar[str] = (
        "Four-DOF equivalent motorcycle (Sharp 1971 family) with the TTW's equivalent parameters "
        "(Amati et al. 2011, Sect. 3.4, Appendix 2, Table 4): lateral displacement, yaw, roll and steer; "
        "linear tyres with side-slip, camber and aligning coefficients scaled by axle load, quasi-static "
        "tyre relaxation (Eq. A10), contact-point migration (crown radius), wheel-spin gyroscopics, "
        "viscous steering damping.")
    parameter_class: ClassVar[type] = EquivalentMotorcycleParameters
    dof_names: ClassVar[tuple[str, ...]] = ("y", "psi", "phi", "delta")
    dof_units: ClassVar[tuple[str, ...]] = ("m", "rad", "rad", "rad")
    lag_state_names: ClassVar[tuple[str, ...]] = ("front_slip_lagged", "rear_slip_lagged")

    @cached_property
    def parts(self) -> Sharp71Parts:
        return build_parts(self.params)

    # -- matrices ----------------------------------------------------------------
    def speed_coefficients(self) -> dict[str, np.ndarray]:
        """Speed-independent coefficient matrices of the quasi-static model.

        Returns ``M0, M2, C0, C1, Cm1, K`` with ``M = M0 + M2/V^2``,
        ``C = C0 + V C1 + Cm1/V`` (each (4, 4)) and ``F`` (4, 1).
        """
        P = self.parts
        # Tyre generalised force per unit lagged slip: k_i = wF_i C_ialpha - wM_i C_iMz.
        k = P.wF * P.C_alpha[:, None] - P.wM * P.C_Mz[:, None]
        kcam = P.wF * P.C_gamma[:, None]
        M2 = np.zeros((4, 4)); Cm1 = np.zeros((4, 4)); C0t = np.zeros((4, 4)); Kt = np.zeros((4, 4))
        for i in range(2):
            # -Q_i with alphabar = sq q + sqd q'/V - (sigma/V)(sq q' + sqd q''/V):
            M2 += P.sigma[i] * np.outer(k[i], P.sqd[i])          # sigma/V^2 inertia-like terms
            Cm1 -= np.outer(k[i], P.sqd[i])                      # 1/V: slip-velocity damping
            C0t += P.sigma[i] * np.outer(k[i], P.sq[i])          # sigma/V * V: lag of the steer slip
            Kt -= np.outer(k[i], P.sq[i])                        # steer slip stiffness
            Kt += np.outer(kcam[i], P.gq[i])                     # camber thrust
        # C0t enters as +(sigma/V) * k sq * ... -> divide: sigma * sq q'/V -> coefficient 1/V
        return {"M0": P.M_mech, "M2": M2, "C0": P.C_mech0, "C1": P.C_mech1,
                "Cm1": Cm1 + C0t, "K": P.K_mech + Kt, "F": P.F}

    def second_order(self, speeds_mps: np.ndarray):
        c = self._coeffs
        v = np.asarray(speeds_mps, dtype=float)[:, None, None]
        M = c["M0"] + c["M2"] / v**2
        C = c["C0"] + v * c["C1"] + c["Cm1"] / v
        K = np.broadcast_to(c["K"], M.shape).copy()
        F = np.broadcast_to(c["F"], (M.shape[0], 4, 1)).copy()
        return M, C, K, F

    @cached_property
    def _coeffs(self) -> dict[str, np.ndarray]:
        return self.speed_coefficients()

    # -- speed range ---------------------------------------------------------------
    def min_speed_mps(self) -> float:
        """Speed below which the quasi-static mass matrix ``M0 + M2/V^2`` is singular [m/s].

        Found as the largest real V with ``det(M0 + M2 / V^2) = 0`` (generalised
        eigenvalues of (M0, -M2)); 0 when the tyres have no relaxation length.
        """
        return self._min_speed

    @cached_property
    def _min_speed(self) -> float:
        c = self._coeffs
        if not np.any(c["M2"]):
            return 0.0
        # det(M0 + w M2) = 0  <=>  M0 x = -w M2 x  <=>  eig(M0, -M2) = w = 1/V^2
        w = scipy.linalg.eigvals(c["M0"], -c["M2"])
        w = w[np.isfinite(w)]
        real = w[(np.abs(w.imag) < 1e-9 * np.maximum(1.0, np.abs(w.real))) & (w.real > 0)].real
        if real.size == 0:
            return 0.0
        return float(1.0 / math.sqrt(real.min()))

    def _speed_hint(self) -> str:
        return ("; below it the quasi-static tyre-lag expansion of Appendix 2 makes the mass matrix "
                "singular - use the tyre_relaxation_lag effect for exact lag states")

    def lag_parameter(self, speed_mps: float, eigenvalue: complex) -> float:
        """``|lambda| sigma_max / V``: validity of the quasi-static sigma/V expansion (<< 1 needed)."""
        return float(abs(eigenvalue) * float(np.max(self.parts.sigma)) / speed_mps)

    # -- exact lag states ----------------------------------------------------------
    def lag_state_descriptor(self, speeds_mps: np.ndarray, sigma_m: tuple[float, float] | None = None):
        """Descriptor form with the lagged slips as first-order states (exact Eq. A10).

        x = (q, q', alphabar_1, alphabar_2); the lag rows are multiplied by V:
        ``sigma_i alphabar_i' = V sq_i q + sqd_i q' - V alphabar_i``. Requires
        sigma_i > 0. Returns batched (E, A, B) of shapes (s, 10, 10), (s, 10, 10), (s, 10, 1).
        """
        P = self.parts
        sig = P.sigma if sigma_m is None else np.asarray(sigma_m, dtype=float)
        if np.any(sig <= 0):
            raise ValueError(f"sigma_m: relaxation lengths must be > 0 for lag states, got {sig.tolist()}")
        v = np.asarray(speeds_mps, dtype=float)
        s = v.size
        k = P.wF * P.C_alpha[:, None] - P.wM * P.C_Mz[:, None]
        kcam = P.wF * P.C_gamma[:, None]
        n = 10
        E = np.zeros((s, n, n)); A = np.zeros((s, n, n)); B = np.zeros((s, n, 1))
        E[:, :4, :4] = np.eye(4)
        E[:, 4:8, 4:8] = P.M_mech
        A[:, :4, 4:8] = np.eye(4)
        Kq = P.K_mech + sum(np.outer(kcam[i], P.gq[i]) for i in range(2))
        A[:, 4:8, :4] = -Kq
        A[:, 4:8, 4:8] = -(P.C_mech0 + v[:, None, None] * P.C_mech1)
        A[:, 4:8, 8:10] = k.T
        B[:, 4:8, :] = P.F
        for i in range(2):
            E[:, 8 + i, 8 + i] = sig[i]
            A[:, 8 + i, :4] = v[:, None] * P.sq[i]
            A[:, 8 + i, 4:8] = P.sqd[i]
            A[:, 8 + i, 8 + i] = -v
        return E, A, B

    # -- outputs -------------------------------------------------------------------
    def _extra_outputs(self, speed_mps: float):
        names = self.state_names
        n = len(names)
        out = []
        row = np.zeros(n); row[names.index("phi")] = self.params.tilt_lever_ratio
        out.append(("tilt_lever_angle", "rad", row))
        row = np.zeros(n); row[names.index("psi_dot")] = 1.0
        out.append(("yaw_rate", "rad/s", row))
        row = np.zeros(n); row[names.index("y_dot")] = 1.0
        out.append(("lateral_velocity", "m/s", row))
        return out

    # -- nonlinear path ------------------------------------------------------------
    def nonlinear_system(self, speed_mps: float) -> NonlinearSystem:
        """Small-angle mechanics with saturating tyres and exact lag states.

        States: (q, q', front_slip_lagged, rear_slip_lagged). Tyre characteristics
        are Magic-Formula-type curves ``D sin(C atan(B x))`` (shapes of Fig. 7)
        whose slope at zero equals the linear coefficient of Table 4 (B C D = C),
        peaks from ``params.tyre_shape``:

        * side force ``Fy_alpha(alphabar)``, aligning torque ``Mz(alphabar)`` (sign
          reverses beyond its peak when the shape factor exceeds 1),
        * camber thrust ``Fy_gamma(gamma)``; combined side force is their sum
          (the paper neglects slip-camber interaction, Sect. 3 assumption 6).

        Vertical loads stay at their static values (no lateral load transfer:
        a single-track equivalent). Linearising this system about x = 0 gives
        exactly :meth:`lag_state_descriptor`.
        """
        V = float(self.check_speeds([speed_mps], name="speed_mps")[0])
        P = self.parts
        if np.any(P.sigma <= 0):
            raise ValueError("nonlinear path needs relaxation lengths > 0 (front_relaxation_length_m, "
                             "rear_relaxation_length_m)")
        ts = self.params.tyre_shape
        Dy = ts.side_force_peak_per_load * P.Fz
        Cy = ts.side_force_shape
        By = P.C_alpha / (Cy * Dy)
        Dm = ts.aligning_peak_per_load_m * P.Fz
        Cm = ts.aligning_shape
        Bm = np.where(P.C_Mz > 0, P.C_Mz / (Cm * Dm), 0.0)
        Dg = ts.camber_force_peak_per_load * P.Fz
        Cg = ts.camber_force_shape
        Bg = np.where(P.C_gamma > 0, P.C_gamma / (Cg * Dg), 0.0)
        lu = scipy.linalg.lu_factor(P.M_mech)
        Cmech = P.C_mech0 + V * P.C_mech1
        Kmech = P.K_mech
        wF, wM, sq, sqd, gq, sig, F = P.wF, P.wM, P.sq, P.sqd, P.gq, P.sigma, P.F[:, 0]
        ratio = self.params.tilt_lever_ratio

        def tyre_forces(abar: np.ndarray, gamma: np.ndarray):
            fy = Dy * np.sin(Cy * np.arctan(By * abar)) - Dg * np.sin(Cg * np.arctan(Bg * gamma))
            mz = -Dm * np.sin(Cm * np.arctan(Bm * abar))
            return fy, mz

        def rhs(t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
            q, qd, abar = x[:4], x[4:8], x[8:10]
            gamma = gq @ q
            fy, mz = tyre_forces(abar, gamma)
            rhs_q = -Cmech @ qd - Kmech @ q + wF.T @ fy + wM.T @ mz + F * float(u[0])
            qdd = scipy.linalg.lu_solve(lu, rhs_q)
            alpha = sq @ q + (sqd @ qd) / V
            dabar = (V / sig) * (alpha - abar)
            return np.concatenate([qd, qdd, dabar])

        def outputs(xs: np.ndarray) -> dict[str, np.ndarray]:
            xs = np.asarray(xs)
            return {"steer_angle": xs[3], "roll_angle": xs[2], "tilt_lever_angle": ratio * xs[2],
                    "yaw_rate": xs[5], "lateral_velocity": xs[4]}

        names = self.dof_names + tuple(f"{d}_dot" for d in self.dof_names) + self.lag_state_names
        units = self.dof_units + tuple(f"{u}/s" for u in self.dof_units) + ("rad", "rad")
        return NonlinearSystem(V, names, units, self.input_names, rhs, outputs,
                               initial_state=np.zeros(len(names)))
