"""``rider_lean``: a passive rider upper body leaning relative to the rear frame."""

from __future__ import annotations

from typing import ClassVar

from .base import register
from .base import Effect, Parameter
from .contributions import StructuralDof

_S94 = "Sharp 1994 (rider upper body 50 kg, Ixx 1.96, Izz 0.55 kg m^2; restraint 1e4 N m/rad, 156 N m s/rad)"


@register
class RiderLean(Effect):
    """Rider upper body hinged to the rear frame about a longitudinal axis."""

    name: ClassVar[str] = "rider_lean"
    description: ClassVar[str] = (
        "A passive rider: the upper body (trunk, head, arms) is a rigid body hinged to the rear frame about a "
        "longitudinal axis at hinge_height_m (the seat), leaning by the coordinate rider_lean [rad] relative to "
        "the frame (positive leaning right, like phi), restrained by a torsional spring and damper (muscles, "
        "and in the TTW the car seat's four-point belts, Amati 2011 Sect. 3 assumption 2). Its mass and "
        "inertia are taken out of the rigid rear body, so the totals m, h, Jx, Jz, Jxz of Table 4 are "
        "unchanged and a locked rider is the base model. All couplings (inertia, gravity, yaw) come from "
        "Kane's method (tools/derive_sharp71.py). Defaults (assumptions for the TTW's 75 kg driver, values "
        "of Sharp's 1994 motorcycle rider): 50 kg, roll inertia 1.96 and yaw inertia 0.55 kg m^2 about its own "
        "centre of mass (product 0), hinge 0.55 m and centre of mass 0.90 m above the ground, 0.10 m behind "
        "G, restraint 1e4 N m/rad and 156 N m s/rad. The steering torque stays a pure steer torque (its "
        "reaction is not fed to the torso). Zero strength: a rigid restraint (1e12 N m/rad).")
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("mass_kg", "kg", 50.0, 0.0, 200.0, "Mass of the upper body (taken out of the rear body)",
                  lower_inclusive=False, source=_S94),
        Parameter("roll_inertia_kgm2", "kg m^2", 1.96, 0.0, 50.0,
                  "Roll moment of inertia of the upper body about its centre of mass", source=_S94),
        Parameter("yaw_inertia_kgm2", "kg m^2", 0.55, 0.0, 50.0,
                  "Yaw moment of inertia of the upper body about its centre of mass", source=_S94),
        Parameter("product_xz_kgm2", "kg m^2", 0.0, -50.0, 50.0,
                  "xz inertia-tensor entry of the upper body about its centre of mass (ISO z up)",
                  source="assumption"),
        Parameter("hinge_height_m", "m", 0.55, 0.0, 2.0, "Height of the lean hinge axis above the ground",
                  source="assumption"),
        Parameter("cg_height_m", "m", 0.90, 0.0, 3.0, "Height of the upper body's centre of mass",
                  source="assumption"),
        Parameter("cg_ahead_of_g_m", "m", -0.10, -2.0, 2.0,
                  "Longitudinal position of the upper body's centre of mass ahead of G", source="assumption"),
        Parameter("stiffness_Nm_per_rad", "N m/rad", 1e4, 0.0, 1e12, "Lean restraint stiffness",
                  source=_S94),
        Parameter("damping_Nms_per_rad", "N m s/rad", 156.0, 0.0, 1e6, "Lean restraint damping", source=_S94),
    )
    zero_strength_values: ClassVar[dict[str, float]] = {"stiffness_Nm_per_rad": 1e12, "damping_Nms_per_rad": 0.0}
    extra_dof_names: ClassVar[tuple[str, ...]] = ("rider_lean",)
    extra_dof_units: ClassVar[tuple[str, ...]] = ("rad",)

    def contributions(self) -> tuple[StructuralDof, ...]:
        v = self
        return (StructuralDof("rider_lean", "rad", (
            ("m_r", v.mass_kg), ("Jr_x", v.roll_inertia_kgm2), ("Jr_z", v.yaw_inertia_kgm2),
            ("Jr_xz", v.product_xz_kgm2), ("h_hinge", v.hinge_height_m), ("h_r", v.cg_height_m),
            ("x_r", v.cg_ahead_of_g_m), ("k_r", v.stiffness_Nm_per_rad), ("c_r", v.damping_Nms_per_rad))),)
