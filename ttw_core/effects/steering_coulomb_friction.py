"""``steering_coulomb_friction``: dry friction on the steering axis (nonlinear)."""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from .base import register
from .base import Effect, Parameter
from .contributions import GeneralizedForce, SteerImpedance


@register
class SteeringCoulombFriction(Effect):
    """Dry (Coulomb) friction torque on the steer coordinate, smoothed by tanh."""

    name: ClassVar[str] = "steering_coulomb_friction"
    description: ClassVar[str] = (
        "Dry friction in the steering line (ball joints, bearings): a torque of constant magnitude opposing the "
        "steer rate, T = -T_c * tanh(delta_dot / w_reg), with the sign function regularised over a steer rate "
        "w_reg (tanh reaches 0.76 T_c at delta_dot = w_reg; a smaller w_reg is closer to ideal Coulomb "
        "friction and makes the ODE stiffer). w_reg is not only numerics: a real steering's behaviour at "
        "small rates (pre-sliding, stiction) is not a tanh, and the width that fits it best is a property of "
        "the steering, so it is a fittable parameter. NONLINEAR: it decays oscillations linearly in time (constant "
        "amplitude loss per cycle, 4 T_c / k_eff), unlike viscous damping whose decay is exponential - the paper "
        "(Sect. 5, Fig. 15) notes that its pure viscous c_delta cannot represent the real dissipation. It acts "
        "in the nonlinear path (model.nonlinear_system(V).rhs) only. By default it has NO linear contribution "
        "(its linearisation at delta_dot = 0, a damping T_c / w_reg, is an artefact of the regularisation); "
        "set equivalent_rate_amplitude_radps to add, in the linear path only, the describing-function "
        "equivalent viscous damping c_eq = 4 T_c / (pi * A) of a harmonic steer rate of amplitude A [rad/s]. "
        "The friction torque default 0.5 N m is an assumption (the paper gives no value). Zero strength: "
        "T_c = 0.")
    linear: ClassVar[bool] = False
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("friction_torque_Nm", "N m", 0.5, 0.0, 100.0,
                  "Coulomb friction torque T_c on the steering axis", source="assumption"),
        Parameter("regularisation_rate_radps", "rad/s", 0.01, 0.0, 10.0,
                  "Steer rate w_reg over which sign(delta_dot) is smoothed (tanh)", lower_inclusive=False,
                  source="assumption about the friction law near zero steer rate (pre-sliding, stiction); "
                         "the validation loop fits it with the torque"),
        Parameter("equivalent_rate_amplitude_radps", "rad/s", None, 0.0, 1e3,
                  "Steer-rate amplitude A of the describing-function viscous equivalent used in the linear path "
                  "(None: no linear contribution)", lower_inclusive=False, fittable=False),
    )
    zero_strength_values: ClassVar[dict[str, float]] = {"friction_torque_Nm": 0.0}
    applies_to: ClassVar[tuple[str, ...]] = ("sharp71_equivalent", "whipple_benchmark")

    @property
    def equivalent_damping_Nms_per_rad(self) -> float | None:
        """Describing-function damping ``4 T_c / (pi A)`` [N m s/rad], or None without an amplitude."""
        A = self.equivalent_rate_amplitude_radps
        return None if A is None else 4.0 * self.friction_torque_Nm / (math.pi * A)

    def torque(self, steer_rate_radps):
        """Friction torque [N m] at steer rate(s) [rad/s] (nonlinear path)."""
        return -self.friction_torque_Nm * np.tanh(np.asarray(steer_rate_radps) / self.regularisation_rate_radps)

    def contributions(self):
        Tc, w = self.friction_torque_Nm, self.regularisation_rate_radps

        def friction(delta, delta_dot, Tc=Tc, w=w):
            return -Tc * np.tanh(delta_dot / w)

        out = [GeneralizedForce("delta", friction, "Coulomb steering friction, tanh-regularised", path="nonlinear")]
        c_eq = self.equivalent_damping_Nms_per_rad
        if c_eq is not None:
            out.append(SteerImpedance(damping_Nms_per_rad=c_eq, path="linear"))
        return tuple(out)
