"""``frame_lateral_compliance``: lateral displacement of the front body relative to the rear."""

from __future__ import annotations

from typing import ClassVar

from .base import register
from .base import Effect, Parameter
from .contributions import StructuralDof


@register
class FrameLateralCompliance(Effect):
    """Front assembly translating sideways relative to the rear frame (Table 3)."""

    name: ClassVar[str] = "frame_lateral_compliance"
    description: ClassVar[str] = (
        "Lateral compliance of the chassis lumped in the joint between front and rear bodies (Amati 2011 "
        "Sect. 3.1, Table 3: the compliant joint allows the lateral displacement y_fr of the front body with "
        "respect to the rear): the steering head and the whole steered front body (m1, J1, Jp1, front tyre) "
        "translate by the coordinate front_lateral_flex [m] along the rear frame's lateral axis (positive "
        "left), restrained by a spring and damper. A translation has the same kinematics at every height, so "
        "there is no height parameter; the joint carries the moments. With frame_torsional_compliance the "
        "twist axis moves with the translation. The coupled inertia, gravity and normal-load terms (the spring "
        "carries (m1 g - Fz1) phi when the frame leans) and the tyre terms are derived by Kane's method "
        "(tools/derive_sharp71.py). Stiffness and damping default to Table 3. Zero strength: a rigid joint "
        "(stiffness 1e13 N/m, the upper bound), which reproduces the base eigenvalues to ~1e-9 (the flex mode then sits near 5e5 rad/s: stiff for time integration).")
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("stiffness_N_per_m", "N/m", 5.64e5, 0.0, 1e13,
                  "Lateral stiffness of the front body relative to the rear", lower_inclusive=False,
                  source="Amati 2011 Table 3"),
        Parameter("damping_Ns_per_m", "N s/m", 97.67, 0.0, 1e7,
                  "Lateral equivalent damping", source="Amati 2011 Table 3"),
    )
    zero_strength_values: ClassVar[dict[str, float]] = {"stiffness_N_per_m": 1e13, "damping_Ns_per_m": 0.0}
    extra_dof_names: ClassVar[tuple[str, ...]] = ("front_lateral_flex",)
    extra_dof_units: ClassVar[tuple[str, ...]] = ("m",)

    def contributions(self) -> tuple[StructuralDof, ...]:
        return (StructuralDof("front_lateral_flex", "m", (("k_flex", self.stiffness_N_per_m),
                                                          ("c_flex", self.damping_Ns_per_m))),)
