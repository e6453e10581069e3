"""Truth-side mechanisms of the synthetic studies, written apart from the candidates' code.

A study's truth should not share the equations of the candidate that is meant to
explain it (:mod:`.studies`); otherwise the loop only proves that a model can fit
itself. The mechanisms here are formulated independently of the effects
registry (:mod:`ttw_core.effects`) and act on the *base* model's nonlinear
right-hand side through its steering-torque input only.

:class:`AlgebraicSteerFriction`
    Dry steering friction smoothed by an algebraic sigmoid
    ``T = -T_c r / sqrt(r^2 + w^2)`` (the truth of the shipped friction study;
    the candidate uses ``tanh``, whose approach to ``T_c`` is exponential, not
    algebraic).

:class:`KarnoppSteerFriction`
    Dry friction in the steering line as a true stick-slip law (Karnopp 1985,
    J. Dyn. Sys. Meas. Control 107): outside a small steer-rate window
    ``|delta_dot| > stick_window_radps`` the torque is kinetic,
    ``T = -T_k sign(delta_dot)``; inside it the torque is whatever holds the
    steering, ``T_stick``, as long as ``|T_stick| <= T_s`` (stuck), and
    ``T_s sign(T_stick)`` otherwise (break-away). "Holds" means the steer
    acceleration ``-delta_dot / stick_time_s``: the residual rate inside the
    window dies out in a few milliseconds instead of letting a stuck steering
    creep at up to the window's rate (plain Karnopp holds the acceleration at 0). The static
    torque ``T_s`` exceeds the kinetic one. The candidate
    ``steering_coulomb_friction`` is a single tanh-regularised Coulomb torque:
    another law and another formulation.

    Why a steering-torque input can carry it: a torque between the steered
    body and the rear frame about the steering axis is a generalised force on
    the steer coordinate ``delta`` alone (``delta`` is the relative rotation),
    which is exactly how the hand torque of the test enters. ``T_stick`` is
    found from two evaluations of the right-hand side, which is affine in the
    input: ``a(T) = a0 + b T`` for the steer acceleration, so
    ``T_stick = (-delta_dot / stick_time_s - a0) / b``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..models.base import NonlinearSystem


@dataclass(frozen=True)
class KarnoppSteerFriction:
    """Stick-slip steering friction (see the module docstring).

    Attributes
    ----------
    kinetic_torque_Nm : T_k, sliding friction torque [N m].
    static_torque_Nm : T_s >= T_k, break-away torque [N m].
    stick_window_radps : half width of the steer-rate window in which the
        steering may stick [rad/s].
    stick_time_s : time constant with which a stuck steering's residual rate dies out [s].
    """

    kinetic_torque_Nm: float
    static_torque_Nm: float
    stick_window_radps: float = 2e-3
    stick_time_s: float = 2e-3

    def __post_init__(self) -> None:
        for name in ("kinetic_torque_Nm", "static_torque_Nm", "stick_window_radps", "stick_time_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"KarnoppSteerFriction.{name} must be finite and >= 0, got {v!r}")
        if self.static_torque_Nm < self.kinetic_torque_Nm:
            raise ValueError("KarnoppSteerFriction.static_torque_Nm must be >= kinetic_torque_Nm "
                             f"({self.static_torque_Nm} < {self.kinetic_torque_Nm})")
        if self.stick_window_radps <= 0 or self.stick_time_s <= 0:
            raise ValueError("KarnoppSteerFriction.stick_window_radps and stick_time_s must be > 0")

    def torque(self, steer_rate_radps: float, stick_torque_Nm: float) -> float:
        """Friction torque [N m] at a steer rate, given the torque that would hold the steering."""
        if abs(steer_rate_radps) > self.stick_window_radps:
            return -self.kinetic_torque_Nm * math.copysign(1.0, steer_rate_radps)
        return float(np.clip(stick_torque_Nm, -self.static_torque_Nm, self.static_torque_Nm))

    def to_dict(self) -> dict[str, float | str]:
        return {"law": "karnopp_stick_slip", "kinetic_torque_Nm": self.kinetic_torque_Nm,
                "static_torque_Nm": self.static_torque_Nm, "stick_window_radps": self.stick_window_radps,
                "stick_time_s": self.stick_time_s}

    def wrap(self, system: NonlinearSystem,
             hand_torque: Callable[[float], float]) -> Callable[[float, np.ndarray], np.ndarray]:
        """Right-hand side ``f(t, x)`` of the base system driven by the hand torque plus this friction."""
        names = system.state_names
        i_rate = names.index("delta_dot")
        rhs = system.rhs

        def f(t: float, x: np.ndarray) -> np.ndarray:
            u = hand_torque(t)
            x_dot0 = rhs(t, x, np.array([u]))
            if abs(x[i_rate]) > self.stick_window_radps:
                return rhs(t, x, np.array([u + self.torque(x[i_rate], 0.0)]))
            x_dot1 = rhs(t, x, np.array([u + 1.0]))
            b = x_dot1[i_rate] - x_dot0[i_rate]           # steer acceleration per N m
            target = -x[i_rate] / self.stick_time_s
            t_stick = (target - x_dot0[i_rate]) / b if b != 0 else 0.0
            return rhs(t, x, np.array([u + self.torque(x[i_rate], t_stick)]))

        return f


@dataclass(frozen=True)
class AlgebraicSteerFriction:
    """Dry steering friction smoothed by an algebraic sigmoid (another regularisation than the candidate's).

    ``T = -T_c delta_dot / sqrt(delta_dot^2 + w^2)``: it reaches 0.71 T_c at ``delta_dot = w``
    and approaches T_c like ``1 - w^2 / (2 delta_dot^2)``, far more slowly than the candidate's
    ``tanh`` (exponentially); below ``w`` it acts like a viscous damper ``T_c / w``.

    Attributes
    ----------
    friction_torque_Nm : T_c [N m].
    width_radps : w [rad/s].
    """

    friction_torque_Nm: float
    width_radps: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.friction_torque_Nm) and self.friction_torque_Nm >= 0):
            raise ValueError(f"AlgebraicSteerFriction.friction_torque_Nm must be finite and >= 0, "
                             f"got {self.friction_torque_Nm!r}")
        if not (math.isfinite(self.width_radps) and self.width_radps > 0):
            raise ValueError(f"AlgebraicSteerFriction.width_radps must be finite and > 0, got {self.width_radps!r}")

    def torque(self, steer_rate_radps: float) -> float:
        """Friction torque [N m] at a steer rate [rad/s]."""
        r = float(steer_rate_radps)
        return -self.friction_torque_Nm * r / math.sqrt(r * r + self.width_radps ** 2)

    def to_dict(self) -> dict[str, float | str]:
        return {"law": "algebraic_sigmoid", "friction_torque_Nm": self.friction_torque_Nm,
                "width_radps": self.width_radps}

    def wrap(self, system: NonlinearSystem,
             hand_torque: Callable[[float], float]) -> Callable[[float, np.ndarray], np.ndarray]:
        """Right-hand side ``f(t, x)`` of the base system driven by the hand torque plus this friction."""
        i_rate = system.state_names.index("delta_dot")
        rhs = system.rhs

        def f(t: float, x: np.ndarray) -> np.ndarray:
            return rhs(t, x, np.array([hand_torque(t) + self.torque(x[i_rate])]))

        return f
