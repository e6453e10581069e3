"""The Whipple bicycle benchmark (Meijaard, Papadopoulos, Ruina & Schwab 2007).

Meijaard J.P., Papadopoulos J.M., Ruina A. & Schwab A.L. (2007), *Linearized
dynamics equations for the balance and steer of a bicycle: a benchmark and
review*, Proc. R. Soc. A 463, 1955-1982, doi:10.1098/rspa.2007.1857.

The linearised equations of the upright, straight, constant-speed motion, in
the paper's canonical form::

    M q'' + v C1 q' + (g K0 + v^2 K2) q = f,    q = (phi, delta),  f = (T_phi, T_delta)

with M, C1, K0, K2 computed from the 26 design parameters of Table 1 by
eqs. (A1)-(A27). Only the steer torque T_delta is an input here (the hands-free
benchmark has no roll torque), so ``F = [[0], [1]]``.

Signs: **Meijaard's own** axes and coordinates, *not* the ISO axes used by the
other ttw models. x forward, y right, z down; lean ``phi`` positive leaning to
the right (the same physical sense as the ttw convention), steer ``delta``
positive steering to the right (rotation about the steer axis pointing down;
the *opposite* of ttw's steer-left-positive), yaw ``psi`` positive turning to
the right (opposite of ttw's). Every output of this model (steer angle, yaw
rate, lateral velocity, the steer torque input) is in these signs.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from ..params.whipple import Meijaard2007Parameters
from .base import Model


def canonical_matrices(params: Meijaard2007Parameters) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The benchmark's canonical matrices M, C1, K0, K2 (Meijaard 2007 Appendix A).

    Straight transcription of eqs. (A1)-(A27): total mass and mass centre of the
    whole bicycle (A1-A3), its inertia about the rear contact point (A4-A7), mass,
    mass centre and inertia of the front assembly A = H + F (A8-A12), the
    perpendicular distance ``uA`` of A's mass centre from the steer axis (A13),
    A's inertia about the steer axis and its products with x and z (A14-A16),
    the trail ratio ``mu = c cos(lambda) / w`` (A17), the gyrostatic
    coefficients ``SR, SF, ST`` (A18), the static moment ``SA`` (A19), then
    M (A20, A21), K0 (A22, A23), K2 (A24, A25) and C1 (A26, A27).

    Parameters
    ----------
    params : the Table 1 design parameters (SI, Meijaard's axes: z down).

    Returns
    -------
    M : (2, 2) mass matrix [kg m^2 (phi-phi, phi-delta, delta-delta)]; symmetric.
    C1 : (2, 2) damping-like matrix per unit speed [kg m^2 / m = kg m]; ``C = v C1``.
    K0 : (2, 2) gravity stiffness per unit g [kg m]; ``K = g K0 + v^2 K2``; symmetric.
    K2 : (2, 2) speed-squared stiffness [kg]; first column zero.

    Rows and columns are ordered (phi, delta), Meijaard's signs.

    Examples
    --------
    >>> from ttw_core.params.whipple import Meijaard2007Parameters
    >>> M, C1, K0, K2 = canonical_matrices(Meijaard2007Parameters())
    >>> M.round(8).tolist()
    [[80.81722, 2.31941332], [2.31941332, 0.29784188]]
    >>> K2.round(8).tolist()
    [[0.0, 76.5973459], [0.0, 2.65431524]]
    """
    p = params
    w, c, lam = p.wheelbase_m, p.trail_m, p.steer_axis_tilt_rad
    sl, cl = math.sin(lam), math.cos(lam)
    rR, mR, IRxx, IRyy = p.rear_wheel_radius_m, p.rear_wheel_mass_kg, p.rear_wheel_Ixx_kgm2, p.rear_wheel_Iyy_kgm2
    xB, zB, mB = p.rear_body_cm_x_m, p.rear_body_cm_z_m, p.rear_body_mass_kg
    IBxx, IBzz, IBxz = p.rear_body_Ixx_kgm2, p.rear_body_Izz_kgm2, p.rear_body_Ixz_kgm2
    xH, zH, mH = p.front_frame_cm_x_m, p.front_frame_cm_z_m, p.front_frame_mass_kg
    IHxx, IHzz, IHxz = p.front_frame_Ixx_kgm2, p.front_frame_Izz_kgm2, p.front_frame_Ixz_kgm2
    rF, mF, IFxx, IFyy = p.front_wheel_radius_m, p.front_wheel_mass_kg, p.front_wheel_Ixx_kgm2, p.front_wheel_Iyy_kgm2

    # Whole bicycle (A1-A7), about the rear contact point P.
    mT = mR + mB + mH + mF                                                      # (A1)
    xT = (xB * mB + xH * mH + w * mF) / mT                                      # (A2)
    zT = (-rR * mR + zB * mB + zH * mH - rF * mF) / mT                          # (A3)
    ITxx = IRxx + IBxx + IHxx + IFxx + mR * rR**2 + mB * zB**2 + mH * zH**2 + mF * rF**2  # (A4)
    ITxz = IBxz + IHxz - mB * xB * zB - mH * xH * zH + mF * w * rF              # (A5)
    IRzz, IFzz = IRxx, IFxx                                                     # (A6)
    ITzz = IRzz + IBzz + IHzz + IFzz + mB * xB**2 + mH * xH**2 + mF * w**2      # (A7)

    # Front assembly A = H + F (A8-A16).
    mA = mH + mF                                                                # (A8)
    xA = (xH * mH + w * mF) / mA                                                # (A9)
    zA = (zH * mH - rF * mF) / mA                                               # (A9)
    IAxx = IHxx + IFxx + mH * (zH - zA)**2 + mF * (rF + zA)**2                  # (A10)
    IAxz = IHxz - mH * (xH - xA) * (zH - zA) + mF * (w - xA) * (rF + zA)        # (A11)
    IAzz = IHzz + IFzz + mH * (xH - xA)**2 + mF * (w - xA)**2                   # (A12)
    uA = (xA - w - c) * cl - zA * sl                                            # (A13)
    IAll = mA * uA**2 + IAxx * sl**2 + 2.0 * IAxz * sl * cl + IAzz * cl**2      # (A14)
    IAlx = -mA * uA * zA + IAxx * sl + IAxz * cl                                # (A15)
    IAlz = mA * uA * xA + IAxz * sl + IAzz * cl                                 # (A16)

    mu = c / w * cl                                                             # (A17)
    SR = IRyy / rR                                                              # (A18)
    SF = IFyy / rF
    ST = SR + SF
    SA = mA * uA + mu * mT * xT                                                 # (A19)

    M = np.array([[ITxx, IAlx + mu * ITxz],                                     # (A20, A21)
                  [IAlx + mu * ITxz, IAll + 2.0 * mu * IAlz + mu**2 * ITzz]])
    K0 = np.array([[mT * zT, -SA],                                              # (A22, A23)
                   [-SA, -SA * sl]])
    K2 = np.array([[0.0, (ST - mT * zT) / w * cl],                              # (A24, A25)
                   [0.0, (SA + SF * sl) / w * cl]])
    C1 = np.array([[0.0, mu * ST + SF * cl + ITxz / w * cl - mu * mT * zT],     # (A26, A27)
                   [-(mu * ST + SF * cl), IAlz / w * cl + mu * (SA + ITzz / w * cl)]])
    return M, C1, K0, K2


class WhippleBenchmark(Model):
    """The Whipple bicycle model linearised about upright straight running (Meijaard 2007).

    Two degrees of freedom, ``q = (phi, delta)``: rear-frame lean and steer
    angle, in **Meijaard's signs** (x forward, y right, z down; lean right
    positive, steer right positive, yaw right positive). The rest of ttw uses
    ISO axes with steer-left positive: compare steer angles, yaw rates,
    lateral velocities and steer torques of this model with the others only
    after flipping their signs. Input: the steer torque T_delta [N m]
    (positive steering right).

    ``second_order(v)`` returns ``M``, ``C = v C1``, ``K = g K0 + v^2 K2`` and
    ``F = [[0], [1]]`` (the canonical form with the matrices of Appendix A, see
    :func:`canonical_matrices`). The model is defined at every speed v >= 0
    (v = 0 is the inverted-pendulum limit of Table 2); negative speeds are
    rejected (:class:`~ttw_core.models.base.SpeedError`).

    Outputs besides steer and roll angle (:meth:`output_matrix`), linearised
    kinematics of the knife-edge wheels:

    * ``yaw_rate`` [rad/s]: rear-frame yaw rate
      ``psi_dot = (v delta + c delta_dot) cos(lambda) / w`` (positive to the right).
    * ``lateral_velocity`` [m/s]: velocity, along the rear frame's lateral axis
      (positive to the right), of the ground-line point below the total mass
      centre, at ``xT`` (eq. A2) ahead of the rear contact point:
      ``xT psi_dot``. The rear contact point itself has no lateral velocity
      in these axes (no side slip). This is the Whipple counterpart of the
      ``y_dot`` of ``sharp71_equivalent`` (ground point below G, yawing
      frame), with the opposite sign convention.

    Examples
    --------
    >>> import numpy as np
    >>> model = WhippleBenchmark()
    >>> M, C, K, F = model.second_order([5.0])
    >>> C[0].round(6).tolist()
    [[0.0, 169.33207], [-4.251782, 8.42702]]
    >>> A, B = model.state_matrices([5.0])
    >>> ev = np.linalg.eigvals(A[0])
    >>> [complex(round(e.real, 6), round(e.imag, 6)) for e in ev[np.lexsort((ev.imag, ev.real))]]
    [(-14.07839+0j), (-0.775342-4.464868j), (-0.775342+4.464868j), (-0.322866+0j)]
    """

    name: ClassVar[str] = "whipple_benchmark"
    description: ClassVar[str] = ("Whipple bicycle benchmark (Meijaard et al. 2007): knife-edge wheels, "
                                  "hands-free rider rigid with the rear frame; Meijaard's signs (steer right positive)")
    parameter_class: ClassVar[type[Meijaard2007Parameters]] = Meijaard2007Parameters
    dof_names: ClassVar[tuple[str, ...]] = ("phi", "delta")
    dof_units: ClassVar[tuple[str, ...]] = ("rad", "rad")

    def __init__(self, params: Meijaard2007Parameters | None = None, effects=()):
        super().__init__(params, effects)
        M, C1, K0, K2 = canonical_matrices(self._params)
        for a in (M, C1, K0, K2):
            a.setflags(write=False)
        self._canonical = (M, C1, K0, K2)

    @property
    def canonical(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(M, C1, K0, K2) of this model's parameters (read-only arrays), see :func:`canonical_matrices`."""
        return self._canonical

    def second_order(self, speeds_mps) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Batched ``M`` (s, 2, 2), ``C = v C1`` (s, 2, 2), ``K = g K0 + v^2 K2`` (s, 2, 2), ``F`` (s, 2, 1).

        Parameters
        ----------
        speeds_mps : forward speeds v >= 0 [m/s], shape (s,).
        """
        v = self.check_speeds(speeds_mps)
        M0, C1, K0, K2 = self._canonical
        g = self._params.gravity_mps2
        s = v.size
        M = np.broadcast_to(M0, (s, 2, 2)).copy()
        C = v[:, None, None] * C1
        K = g * K0 + (v * v)[:, None, None] * K2
        F = np.zeros((s, 2, 1))
        F[:, 1, 0] = 1.0
        return M, C, K, F

    def _extra_outputs(self, speed_mps: float) -> list[tuple[str, str, np.ndarray]]:
        p = self._params
        names = self.state_names
        v = float(speed_mps)
        k = math.cos(p.steer_axis_tilt_rad) / p.wheelbase_m
        yaw = np.zeros(len(names))
        yaw[names.index("delta")] = v * k
        yaw[names.index("delta_dot")] = p.trail_m * k
        mT = p.rear_wheel_mass_kg + p.rear_body_mass_kg + p.front_frame_mass_kg + p.front_wheel_mass_kg
        xT = (p.rear_body_cm_x_m * p.rear_body_mass_kg + p.front_frame_cm_x_m * p.front_frame_mass_kg
              + p.wheelbase_m * p.front_wheel_mass_kg) / mT                        # (A2)
        return [("yaw_rate", "rad/s", yaw), ("lateral_velocity", "m/s", xT * yaw)]

    def _speed_hint(self) -> str:
        return " (the benchmark is linearised for forward motion, v >= 0)"


__all__ = ["WhippleBenchmark", "canonical_matrices"]
