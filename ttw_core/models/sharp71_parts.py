"""Speed-independent building blocks of the equivalent motorcycle (Amati 2011 Appendix 2).

Every entry of Eq. A12-A14 rebuilt by Newton-Euler about the total centre of mass G
(:func:`build_parts`), and the quasi-static tyre-lag form of Appendix 2
(:func:`quasi_static_coefficients`). Coordinates, signs and tyre conventions are those
of :mod:`ttw_core.models.sharp71`; the README ("Equivalent model: where we differ from
the printed Appendix 2") lists every reading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..params.ttw import EquivalentMotorcycleParameters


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
    # Whole-vehicle inertia about O (ground point below G), z up, tensor entries:
    # roll about the ground line Jx (Table 4 as printed), yaw Jz, yaw-roll entry
    # -integral(x z dm) = -Jxz_kgm2 (= +19.62 for Table 4).
    I_O = p.inertia_about_ground_kgm2
    Jx_ground, Jz, Ixz = I_O[0, 0], I_O[2, 2], I_O[0, 2]
    J1z, J1xz = p.front_Jz_kgm2, p.front_Jxz_kgm2
    a, b, c1, e, h, h1 = p.a_m, p.b_m, p.c1_m, p.e_m, p.h_m, p.h1_m
    e1 = p.e1_m  # trail normal to the steering axis ('CT, x1 direction')
    eta = p.castor_angle_rad
    se, ce = math.sin(eta), math.cos(eta)
    g = p.gravity_mps2
    Fz1, Fz2 = p.Fz1_N, p.Fz2_N
    rt = p.crown_radius_m

    # -- inertia (Eq. A12 without the tyre-lag terms) ---------------------------
    # Front-body angular momentum per unit steer rate, about G1, resolved in
    # vehicle axes: steering axis s = (-sin eta, 0, cos eta), x1 = (cos eta, 0, sin eta):
    #   H = J1xz dd x1 + J1z dd s  ->  yaw: J1z cos eta + J1xz sin eta,
    #                                  roll: -J1z sin eta + J1xz cos eta.
    # (J1xz enters as a tensor entry of body 1; Table 4 gives 0, so its sign convention moves no number.)
    yaw_steer = m1 * e * c1 + J1z * ce + J1xz * se
    roll_steer = -m1 * e * h1 - J1z * se + J1xz * ce
    M = np.array([
        # y: m(v' + V r) - m h phi'' + m1 e delta'' (G is the total centre of mass, so no psi'' term)
        [m, 0.0, -m * h, m1 * e],
        # psi: about the vertical through G; yaw-roll coupling by the tensor entry.
        [0.0, Jz, Ixz, yaw_steer],
        # phi: about the ground line: the printed M33 = Jx, with Table 4's Jx read about
        # that line (its central value Jx - m h^2 = 25.3 kg m^2 is a 0.29 m radius of
        # gyration; read as central, 0.655 m would exceed G's height). M13 = -m h.
        [-m * h, Ixz, Jx_ground, roll_steer],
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


# -- assembly of effect contributions ----------------------------------------------------


def quasi_static_coefficients(P: Sharp71Parts, sigma: np.ndarray) -> dict[str, np.ndarray]:
    """``M0, M2, C0, C1, Cm1, K, F`` of the quasi-static tyre-lag form for parts ``P`` (any size).

    ``M = M0 + M2/V^2``, ``C = C0 + V C1 + Cm1/V``; ``sigma`` (2,) are the
    relaxation lengths used in the expansion ``alphabar ~ alpha - (sigma/V) alpha'``.
    """
    n = P.M_mech.shape[0]
    # Tyre generalised force per unit lagged slip: k_i = wF_i C_ialpha - wM_i C_iMz.
    k = P.wF * P.C_alpha[:, None] - P.wM * P.C_Mz[:, None]
    kcam = P.wF * P.C_gamma[:, None]
    M2 = np.zeros((n, n)); Cm1 = np.zeros((n, n)); Kt = np.zeros((n, n))
    for i in range(2):
        # -Q_i with alphabar = sq q + sqd q'/V - (sigma/V)(sq q' + sqd q''/V):
        M2 += sigma[i] * np.outer(k[i], P.sqd[i])          # sigma/V^2 inertia-like terms
        Cm1 -= np.outer(k[i], P.sqd[i])                    # 1/V: slip-velocity damping
        Cm1 += sigma[i] * np.outer(k[i], P.sq[i])          # (sigma/V) * steer-slip rate
        Kt -= np.outer(k[i], P.sq[i])                      # steer slip stiffness
        Kt += np.outer(kcam[i], P.gq[i])                   # camber thrust
    return {"M0": P.M_mech, "M2": M2, "C0": P.C_mech0, "C1": P.C_mech1, "Cm1": Cm1, "K": P.K_mech + Kt,
            "F": P.F}


def quasi_static_matrices(c: dict[str, np.ndarray], speeds_mps: np.ndarray):
    """Batched ``M, C, K`` (s, n, n) and ``F`` (s, n, m) from the coefficients of :func:`quasi_static_coefficients`."""
    v = np.asarray(speeds_mps, dtype=float)[:, None, None]
    n = c["M0"].shape[0]
    M = c["M0"] + c["M2"] / v**2
    C = c["C0"] + v * c["C1"] + c["Cm1"] / v
    K = np.broadcast_to(c["K"], M.shape).copy()
    F = np.broadcast_to(c["F"], (M.shape[0], n, c["F"].shape[1])).copy()
    return M, C, K, F
