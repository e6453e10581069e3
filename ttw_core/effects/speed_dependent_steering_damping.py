"""``speed_dependent_steering_damping``: c_delta(V) = c_delta0 + c_delta1 V."""

from __future__ import annotations

from typing import Any, ClassVar

from .base import register
from .base import Effect, Parameter
from .contributions import SteerImpedance


@register
class SpeedDependentSteeringDamping(Effect):
    """Steering damping growing linearly with forward speed."""

    name: ClassVar[str] = "speed_dependent_steering_damping"
    description: ClassVar[str] = (
        "Viscous steering damping that varies with forward speed, c_delta(V) = c_delta0 + c_delta1 * V "
        "[N m s/rad], acting on the steer angle relative to the rear frame (a relative damper, so it enters "
        "the steer row and column only, in both paths). The paper identifies one constant c_delta = 17 N m s/rad "
        "at 65 km/h (Sect. 4) and notes that it lumps the losses of eight ball joints and three bearings; "
        "speed-dependent dissipation (e.g. tyre-contact and joint losses growing with wheel speed, or a "
        "speed-sensitive steering damper) shows up as a steer-damping trend across speeds. constant_Nms_per_rad "
        "defaults to the parameter set's steer_damping_Nms_per_rad (None) and replaces it; the slope default "
        "0.2 N m s/rad per m/s (+3.6 N m s/rad at 65 km/h) is an illustrative assumption, not a measured value. "
        "Zero strength: slope 0 and constant from the parameter set (the base model exactly).")
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("constant_Nms_per_rad", "N m s/rad", None, 0.0, 1e4,
                  "Damping at zero speed c_delta0 (None: the parameter set's steer_damping_Nms_per_rad)",
                  source="Amati 2011 Table 4 (17 N m s/rad)"),
        Parameter("slope_Nms_per_rad_per_mps", "N m s/rad per m/s", 0.2, 0.0, 1e3,
                  "Increase of the steering damping per unit forward speed c_delta1", source="assumption"),
    )
    zero_strength_values: ClassVar[dict[str, Any]] = {"constant_Nms_per_rad": None, "slope_Nms_per_rad_per_mps": 0.0}
    applies_to: ClassVar[tuple[str, ...]] = ("sharp71_equivalent", "whipple_benchmark")

    def _defaults_from(self, params: Any) -> dict[str, float]:
        c = getattr(params, "steer_damping_Nms_per_rad", 0.0)
        return {"constant_Nms_per_rad": float(c)}

    def contributions(self) -> tuple[SteerImpedance, ...]:
        return (SteerImpedance(damping_override_Nms_per_rad=self.constant_Nms_per_rad,
                               damping_per_speed_Nms_per_rad_per_mps=self.slope_Nms_per_rad_per_mps),)
