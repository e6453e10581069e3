"""``frame_torsional_compliance``: twist of the front assembly relative to the rear frame."""

from __future__ import annotations

from typing import ClassVar

from .base import register
from .base import Effect, Parameter
from .contributions import StructuralDof


@register
class FrameTorsionalCompliance(Effect):
    """Front assembly twisting about an axis normal to the steering axis (Sharp & Alstead 1980)."""

    name: ClassVar[str] = "frame_torsional_compliance"
    description: ClassVar[str] = (
        "Torsional compliance of the chassis lumped in the joint between front and rear bodies (Amati 2011 "
        "Sect. 3.1, assumption 5, Table 3; Sharp & Alstead 1980): the steering head, and with it the whole "
        "steered front body (m1, J1x, J1z, J1xz, the front wheel spin Jp1 and the front tyre), rotates by the "
        "coordinate frame_twist [rad] relative to the rear frame about an axis normal to the steering axis in "
        "the plane of symmetry (direction x1 = (cos eta, 0, sin eta), positive right-handed: the front "
        "wheel leans right), crossing the steering axis at height axis_height_m above the ground, restrained "
        "by a torsional spring and damper. Inertia, gyroscopic, gravity, normal-load (with crown-radius "
        "migration) and tyre terms of the coupling are derived by Kane's method (tools/derive_sharp71.py). "
        "Assumptions: only the steered body twists (the equivalent model lumps the non-steered front frame "
        "into the rear body); the default axis height 0.25 m (below the front hub, after the paper's Sect. 5 "
        "remark that the TTW's elastic axis is close to the ground) is an assumption - the paper does not "
        "give it. Stiffness and damping default to Table 3. Zero strength: a rigid joint (stiffness at its "
        "upper bound, 1e12 N m/rad), which reproduces the base eigenvalues to ~1e-8 (the twist mode then sits near 2e5 rad/s: stiff for time integration).")
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("stiffness_Nm_per_rad", "N m/rad", 1.98e5, 0.0, 1e12,
                  "Torsional stiffness of the front/rear joint", lower_inclusive=False,
                  source="Amati 2011 Table 3"),
        Parameter("damping_Nms_per_rad", "N m s/rad", 15.81, 0.0, 1e6,
                  "Torsional equivalent damping of the joint", source="Amati 2011 Table 3"),
        Parameter("axis_height_m", "m", 0.25, -1.0, 2.0,
                  "Height above the ground where the twist axis crosses the steering axis",
                  source="assumption (Amati 2011 Sect. 5: elastic axis close to the ground)"),
    )
    zero_strength_values: ClassVar[dict[str, float]] = {"stiffness_Nm_per_rad": 1e12, "damping_Nms_per_rad": 0.0}
    extra_dof_names: ClassVar[tuple[str, ...]] = ("frame_twist",)
    extra_dof_units: ClassVar[tuple[str, ...]] = ("rad",)

    def contributions(self) -> tuple[StructuralDof, ...]:
        return (StructuralDof("frame_twist", "rad", (("k_twist", self.stiffness_Nm_per_rad),
                                                     ("c_twist", self.damping_Nms_per_rad),
                                                     ("h_twist", self.axis_height_m))),)
