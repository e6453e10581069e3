"""``rider_arms``: the rider's arms on the handlebar as a relative steer impedance."""

from __future__ import annotations

from typing import ClassVar

from .base import register
from .base import Effect, Parameter
from .contributions import SteerImpedance

_SRC = ("Sharp 1994 motorcycle model as published in the MathWorks 'Sharp 1994 bike' demo "
        "(hands on: k_steer 50 N m/rad, D_steer 6 N m s/rad, front inertia 0.71 -> 0.91 kg m^2)")


@register
class RiderArms(Effect):
    """Hands on the handlebar: steer stiffness, damping and inertia from the rider's arms."""

    name: ClassVar[str] = "rider_arms"
    description: ClassVar[str] = (
        "The rider's hands on the handlebar (passive arms): the arms add a torsional spring, a damper and an "
        "inertia about the steering axis. The arms are grounded to the rear frame through the rider's body, so "
        "spring and damper act on the relative steer angle delta only (steer row and column - for a relative "
        "coordinate that is the coupled form). The arm inertia turns with the handlebar; it is moved from the "
        "rear body (where the rider's mass already is) to the steered body, so the totals m, Jx, Jz, Jxz are "
        "unchanged and the inertia couples steer with yaw (J cos eta) and roll (-J sin eta) exactly as J1z "
        "does. Defaults are Sharp's (1994) hands-on values for a large motorcycle (assumption for the TTW); "
        "the paper's track tests were hands-off after the hit, so this effect describes a rider holding the "
        "bar. With rider_lean the arms still react on the rear frame (arm-torso coupling is not modelled). "
        "Zero strength: all three 0 (the base model exactly).")
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("stiffness_Nm_per_rad", "N m/rad", 50.0, 0.0, 1e5,
                  "Steer stiffness of the arms (relative to the rear frame)", source=_SRC),
        Parameter("damping_Nms_per_rad", "N m s/rad", 6.0, 0.0, 1e4,
                  "Steer damping of the arms (added to c_delta)", source=_SRC),
        Parameter("inertia_kgm2", "kg m^2", 0.2, 0.0, 10.0,
                  "Arm inertia about the steering axis (moved from the rear body to the steered body)", source=_SRC),
    )
    zero_strength_values: ClassVar[dict[str, float]] = {"stiffness_Nm_per_rad": 0.0, "damping_Nms_per_rad": 0.0,
                                                         "inertia_kgm2": 0.0}

    def contributions(self) -> tuple[SteerImpedance, ...]:
        return (SteerImpedance(stiffness_Nm_per_rad=self.stiffness_Nm_per_rad,
                               damping_Nms_per_rad=self.damping_Nms_per_rad, inertia_kgm2=self.inertia_kgm2),)
