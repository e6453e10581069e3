"""The vocabulary in which effects declare what they add to a model.

An effect returns a tuple of these frozen records from ``contributions()``; the
model assembles them (STYLE: "the model assembles contributions; an effect
never reaches into the model"). Each record states which path it acts in
(``path``: ``"both"``, ``"linear"`` only, or ``"nonlinear"`` only).

* :class:`StructuralDof` - switch on one optional coordinate of the generated
  multibody model (``ttw_core.models._sharp71_generated``, derived by Kane's
  method in ``tools/derive_sharp71.py``), with the values of its symbols. The
  coupled inertia, gyroscopic, gravity, normal-load and tyre terms all come from
  the derivation; nothing is added by hand.
* :class:`SteerImpedance` - a relative spring, damper (constant and per unit
  speed) and inertia about the steering axis between the steered body and the
  rear frame. Because the steer angle *is* the relative rotation, spring and
  damper act on the steer row/column only; the inertia is moved from the rear
  frame to the steered body (totals unchanged), which the model assembles in
  the coupled form (yaw and roll couplings ``J cos(eta)``, ``-J sin(eta)``).
* :class:`TyreLag` - first-order lag states for the tyre side slips, replacing
  the quasi-static ``sigma / V`` form of Appendix 2.
* :class:`GeneralizedForce` - a nonlinear generalised force on one coordinate
  as a function of that coordinate and its rate (nonlinear path).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

PATHS = ("both", "linear", "nonlinear")


@dataclass(frozen=True)
class StructuralDof:
    """An optional coordinate of the generated multibody model.

    Attributes
    ----------
    key : the generator's name of the coordinate (``frame_twist``,
        ``front_lateral_flex``, ``rider_lean``); also its dof name in the model.
    unit : unit of the coordinate (``rad`` or ``m``).
    values : (symbol, value) pairs for the generator symbols belonging to this
        coordinate (stiffness, damping, geometry, inertia; see the generated module).
    """

    key: str
    unit: str
    values: tuple[tuple[str, float], ...]
    path: str = "both"


@dataclass(frozen=True)
class SteerImpedance:
    """Relative steer spring / damper / inertia (steered body against the rear frame).

    ``T = -(stiffness * delta + (damping + damping_per_speed * V) * delta_dot)``
    on the steered body (and the reaction on the rear frame). ``damping_override``
    replaces the parameter set's steer damping ``c_delta`` (None: keep it).
    ``inertia`` [kg m^2] about the steering axis moves from the rear frame to the
    steered body (totals unchanged).
    """

    stiffness_Nm_per_rad: float = 0.0
    damping_Nms_per_rad: float = 0.0
    damping_per_speed_Nms_per_rad_per_mps: float = 0.0
    inertia_kgm2: float = 0.0
    damping_override_Nms_per_rad: float | None = None
    path: str = "both"


@dataclass(frozen=True)
class TyreLag:
    """First-order tyre lag states ``sigma_i(V) alphabar_i' = V (alpha_i - alphabar_i)``.

    Either relaxation lengths (None: from the parameter set) or, when
    ``compliance_m_per_N`` is given, the stretched-string relation
    ``sigma_i = C_ialpha * compliance_i * (1 + k1 V + k2 V^2)`` with
    ``speed_coefficients = (k1, k2)``. A tyre whose relaxation length is 0 has
    no lag (its slip is algebraic) and adds no state.
    """

    relaxation_length_m: tuple[float | None, float | None] = (None, None)
    compliance_m_per_N: tuple[float | None, float | None] | None = None
    speed_coefficients: tuple[float, float] = (0.0, 0.0)
    path: str = "both"

    def sigma(self, speeds_mps: np.ndarray, default_sigma: np.ndarray, C_alpha: np.ndarray) -> np.ndarray:
        """Relaxation lengths (s, 2) [m] at the given speeds."""
        v = np.asarray(speeds_mps, dtype=float)
        if self.compliance_m_per_N is None:
            sig = np.array([default_sigma[i] if s is None else s for i, s in enumerate(self.relaxation_length_m)])
            return np.broadcast_to(sig, (v.size, 2)).copy()
        comp = np.array([default_sigma[i] / C_alpha[i] if c is None else c
                         for i, c in enumerate(self.compliance_m_per_N)])
        k1, k2 = self.speed_coefficients
        shape = 1.0 + k1 * v + k2 * v * v
        return shape[:, None] * (C_alpha * comp)[None, :]


@dataclass(frozen=True)
class GeneralizedForce:
    """A generalised force ``Q = function(q_dof, q_dof_dot)`` on coordinate ``dof``.

    ``function`` takes floats or arrays and returns the same shape [N m for
    angles]. Used by the nonlinear path (``path="nonlinear"``).
    """

    dof: str
    function: Callable[[np.ndarray, np.ndarray], np.ndarray] = field(compare=False)
    description: str = ""
    path: str = "nonlinear"
