"""TTW parameter sets: the equivalent motorcycle (Table 4), the tricycle data
(Table 1) and the chassis compliance (Table 3) of Amati et al. (2011).

Conventions (used by every model in :mod:`ttw_core.models`): ISO axes, x forward,
y left, z up; roll ``phi`` positive leaning right, yaw ``psi`` positive turning
left, steer ``delta`` positive steering left (right-handed about the steering
axis pointing up).

Reference points of the inertias (Table 4 / Appendix 2 reading, see README "Equivalent
model"): the whole vehicle's ``Jx_kgm2`` and ``Jy_kgm2`` are about the roll and pitch
axes **on the ground, through the point O below G** (the equivalent model's roll axis
is the ground line: the printed M33 = Jx beside M13 = -m h); ``Jz_kgm2`` is about the
vertical through G (the same through O); ``Jxz_kgm2`` is the **product of inertia**
``integral(x z dm)`` in these z-up axes (equal to the z-down tensor entry of the usual
motorcycle convention, and the same about G and O). Body 1's ``front_J*`` are central
(about G1). :attr:`EquivalentMotorcycleParameters.central_inertia_kgm2` converts once,
and realisability is checked on that tensor (every moment about G).
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import model_validator

from .base import ParameterSet, PlausibilityWarning, VehicleParameters, check_inertia_tensor, param

T4 = "Amati 2011 Table 4"
T1 = "Amati 2011 Table 1"
T3 = "Amati 2011 Table 3"


class TTWVehicleData(ParameterSet):
    """Data of the real tricycle (Table 1), kept for the multibody-level models."""

    wheelbase_m: float = param(1.74, unit="m", symbol="l", source=T1, description="Wheelbase", gt=0, le=10.0)
    front_track_m: float = param(1.16, unit="m", symbol="t1", source=T1, description="Front track", gt=0, le=10.0)
    mass_kg: float = param(301.0, unit="kg", symbol="m", source=T1, description="Vehicle mass + driver", gt=0, le=1e4)
    Jx_kgm2: float = param(129.0, unit="kg m^2", symbol="Jx", source=T1, description="Vehicle + driver moment of inertia about the roll axis (on the ground, below G; as Table 4's Jx)", gt=0, le=1e5)
    Jy_kgm2: float = param(222.0, unit="kg m^2", symbol="Jy", source=T1, description="Vehicle + driver moment of inertia about the pitch axis (at ground level, below G; as Table 4's Jy)", gt=0, le=1e5)
    Jz_kgm2: float = param(105.0, unit="kg m^2", symbol="Jz", source=T1, description="Vehicle + driver moment of inertia about the yaw axis (vertical through G)", gt=0, le=1e5)
    steering_inertia_kgm2: float = param(0.5594, unit="kg m^2", source=T1, description="Steering line moment of inertia", gt=0, le=1e5)
    front_tyre_radial_stiffness_N_per_m: float | None = param(None, unit="N/m", symbol="ktf", source=T1 + " (value not legible in the text extraction: left unset rather than guessed)", description="Front tyre radial stiffness", gt=0, le=1e9)
    front_tyre_radial_damping_Ns_per_m: float | None = param(None, unit="N s/m", symbol="ctf", source=T1 + " (not legible: unset)", description="Front tyre radial damping", ge=0, le=1e7)
    rear_tyre_radial_stiffness_N_per_m: float | None = param(None, unit="N/m", symbol="ktr", source=T1 + " (not legible: unset)", description="Rear tyre radial stiffness", gt=0, le=1e9)
    rear_tyre_radial_damping_Ns_per_m: float | None = param(None, unit="N s/m", symbol="ctr", source=T1 + " (not legible: unset)", description="Rear tyre radial damping", ge=0, le=1e7)
    front_wheel_mass_kg: float = param(12.5, unit="kg", source=T1, description="Mass of each front wheel", gt=0, le=1e4)
    front_wheel_polar_inertia_kgm2: float = param(0.47, unit="kg m^2", source=T1, description="Polar moment of inertia of each front wheel", gt=0, le=1e5)
    rear_wheel_mass_kg: float = param(13.0, unit="kg", source=T1, description="Mass of the rear wheel", gt=0, le=1e4)
    rear_wheel_polar_inertia_kgm2: float = param(0.475, unit="kg m^2", source=T1, description="Polar moment of inertia of the rear wheel", gt=0, le=1e5)
    front_axle_to_cg_m: float = param(0.75, unit="m", symbol="a", source=T1, description="Front axle - centre of gravity distance (vehicle + driver); Table 4 uses a = 0.713 m", gt=0, le=10.0)
    cg_height_m: float = param(0.587, unit="m", symbol="h", source=T1, description="Height of the centre of gravity (vehicle + driver)", gt=0, le=10.0)
    rear_suspension_damping_Ns_per_m: float = param(1.85e4, unit="N s/m", source=T1, description="Rear suspension damper", ge=0, le=1e7)
    rear_suspension_stiffness_N_per_m: float = param(9e4, unit="N/m", source=T1, description="Rear suspension spring", gt=0, le=1e9)
    front_suspension_damping_Ns_per_m: float = param(2 * 1.85e4, unit="N s/m", source=T1 + " (2 x 1.85e4)", description="Front suspension damper (both sides)", ge=0, le=1e7)
    front_suspension_stiffness_N_per_m: float = param(2 * 9e4, unit="N/m", source=T1 + " (2 x 9e4)", description="Front suspension spring (both sides)", gt=0, le=1e9)
    kingpin_angle_rad: float = param(math.radians(22.3), unit="rad", source="Amati 2011 Sect. 2 (22.3 deg)", description="King pin (lateral steering-axis) inclination", ge=0, lt=math.pi / 2)
    kingpin_offset_m: float = param(0.0221, unit="m", source="Amati 2011 Sect. 2 (22.1 mm)", description="King pin offset inside the wheel track", ge=0, le=10.0)
    castor_angle_text_rad: float = param(math.radians(22.0), unit="rad", source="Amati 2011 Sect. 2 (about 22 deg)", description="Castor angle stated in the text (Table 4 uses 0.1442 rad; see README)", ge=0, lt=math.pi / 2)


class ChassisCompliance(ParameterSet):
    """Frame compliance lumped in the front/rear bolted joint (Table 3, Sect. 3.1)."""

    lateral_stiffness_N_per_m: float = param(5.64e5, unit="N/m", source=T3, description="Lateral stiffness of the front body relative to the rear", gt=0, le=1e9)
    lateral_damping_Ns_per_m: float = param(97.67, unit="N s/m", source=T3, description="Lateral equivalent damping", ge=0, le=1e7)
    torsional_stiffness_Nm_per_rad: float = param(1.98e5, unit="N m/rad", source=T3, description="Torsional stiffness about the longitudinal elastic axis", gt=0, le=1e9)
    torsional_damping_Nms_per_rad: float = param(15.81, unit="N m s/rad", source=T3, description="Torsional equivalent damping", ge=0, le=1e5)


class TyreShape(ParameterSet):
    """Saturation of the tyre characteristics for the nonlinear path (shapes of Fig. 7).

    Magic-Formula-type curves ``F = D sin(C atan(B x))`` whose slope at zero is the
    linear coefficient of Table 4 (``B C D = C_alpha``). The peaks are expressed
    per unit vertical load. Defaults are typical of motorcycle tyres (Pacejka 2002,
    Ch. 11) and sit at the scale of Fig. 7; they are *not* read off the figure.
    """

    side_force_peak_per_load: float = param(1.1, unit="1", description="Peak side force / vertical load (Fig. 7a)", gt=0, le=100.0)
    side_force_shape: float = param(1.3, unit="1", description="Magic-Formula shape factor C of the side force", gt=0, lt=2)
    aligning_peak_per_load_m: float = param(0.012, unit="m", description="Peak aligning torque / vertical load (Fig. 7b)", gt=0, le=10.0)
    aligning_shape: float = param(2.2, unit="1", description="Shape factor C of the aligning torque (>1: rises then falls)", gt=0, lt=3)
    camber_force_peak_per_load: float = param(0.75, unit="1", description="Peak camber thrust / vertical load (Fig. 7c)", gt=0, le=100.0)
    camber_force_shape: float = param(0.8, unit="1", description="Shape factor C of the camber thrust", gt=0, lt=1.0 + 1e-12)


class EquivalentMotorcycleParameters(VehicleParameters):
    """The four-DOF equivalent motorcycle of Sect. 3.4 / Appendix 2 (Table 4).

    ``castor_trail_m`` is the **ground** trail of Table 1 (15, 29, 46 mm); the
    equations use the trail normal to the steering axis,
    ``e1 = castor_trail_m * cos(castor_angle_rad)``, which reproduces Table 4's
    e1 = 0.0287 m from 29 mm and eta = 0.1442 rad (see :attr:`e1_m`).
    Tyre coefficients are given per unit vertical load, as in Table 4, and are
    scaled by the axle loads ``Fz1_N`` / ``Fz2_N``.
    """

    total_mass_kg: float = param(301.0, unit="kg", symbol="m", source=T4, description="Total mass (vehicle + 75 kg driver)", gt=0, le=1e4)
    front_mass_kg: float = param(48.5, unit="kg", symbol="m1", source=T4, description="Mass of the front body (body 1)", gt=0, le=1e4)
    front_Jx_kgm2: float = param(11.02, unit="kg m^2", symbol="J1x", source=T4, description="Moment of inertia of body 1 about x1 through G1 (an equivalent body, not rigid: the base equations do not use it; the frame_torsional_compliance effect does)", gt=0, le=1e5)
    front_Jy_kgm2: float = param(3.19, unit="kg m^2", symbol="J1y", source=T4, description="Moment of inertia of body 1 about y1 through G1", gt=0, le=1e5)
    front_Jz_kgm2: float = param(0.5594, unit="kg m^2", symbol="J1z", source=T4, description="Moment of inertia of body 1 about z1 (parallel to the steering axis, through G1)", gt=0, le=1e5)
    front_Jxz_kgm2: float = param(0.0, unit="kg m^2", symbol="J1xz", source=T4, description="x1z1 inertia-tensor entry of body 1 about G1 (-integral x1 z1 dm, z1 along the steering axis; zero in Table 4, so its sign convention moves no number)", ge=-1e5, le=1e5)
    Jx_kgm2: float = param(128.984, unit="kg m^2", symbol="Jx", source=T4,
                           description="Roll moment of inertia of the whole vehicle about the roll axis on the ground "
                                       "(the ground line below G), as the printed M33 = Jx uses it; central value "
                                       "Jx - m h^2 (25.3 kg m^2 for Table 4)", gt=0, le=1e5)
    Jy_kgm2: float = param(222.65, unit="kg m^2", symbol="Jy", source=T4,
                           description="Pitch moment of inertia of the whole vehicle about the pitch axis at ground level "
                                       "below G (Table 4 describes Jx and Jy alike); central value Jy - m h^2", gt=0, le=1e5)
    Jz_kgm2: float = param(104.86, unit="kg m^2", symbol="Jz", source=T4,
                           description="Yaw moment of inertia of the whole vehicle about the vertical through G", gt=0, le=1e5)
    Jxz_kgm2: float = param(-19.62, unit="kg m^2", symbol="Jxz", source=T4,
                            description="Product of inertia integral(x z dm) of the whole vehicle, ISO axes z up (the same about "
                                        "G and about the ground point below it; equal to the z-down tensor entry). Read so because "
                                        "the layout (front body ahead of and below G, rear body behind and above it) gives "
                                        "integral(x z dm) of about -8 kg m^2 from the two body centres alone: the same sign as "
                                        "Table 4's -19.62. The z-up tensor entry, in the yaw-roll inertia coupling, is -Jxz",
                            ge=-1e5, le=1e5)
    a_m: float = param(0.713, unit="m", symbol="a", source=T4, description="Distance G - front axle in x", gt=0, le=10.0)
    b_m: float = param(1.03, unit="m", symbol="b", source=T4, description="Distance G - rear axle in x", gt=0, le=10.0)
    c1_m: float = param(0.693, unit="m", symbol="c1", source=T4, description="Distance G - G1 (front body centre of mass) in x", ge=0, le=10.0)
    c2_m: float = param(0.133, unit="m", symbol="c2", source=T4, description="Distance G - G2 (rear body centre of mass) in x", ge=0, le=10.0)
    e_m: float = param(0.0115, unit="m", symbol="e", source=T4, description="Distance of G1 ahead of the steering axis (normal to it)", le=10.0)
    castor_trail_m: float = param(0.029, unit="m", symbol="CT", source=T1 + " (15, 29, 46 mm)", description="Castor (ground) trail", gt=-0.2, lt=0.5)
    castor_angle_rad: float = param(0.1442, unit="rad", symbol="eta", source=T4, description="Castor angle of the equivalent steering axis from the vertical (the text of Sect. 2 says about 22 deg; Table 4 gives 0.1442 rad = 8.26 deg)", ge=0, lt=math.pi / 2)
    h_m: float = param(0.587, unit="m", symbol="h", source=T4, description="Height of G", gt=0, le=10.0)
    h1_m: float = param(0.378, unit="m", symbol="h1", source=T4, description="Height of G1", gt=0, le=10.0)
    steer_damping_Nms_per_rad: float = param(17.0, unit="N m s/rad", symbol="c_delta", source=T4 + " (identified on track, Sect. 4)", description="Damping coefficient of the steering line", ge=0, le=1e5)
    R01_m: float = param(0.308, unit="m", symbol="R01", source=T4, description="Rolling radius of the front tyre", gt=0, le=10.0)
    R02_m: float = param(0.319, unit="m", symbol="R02", source=T4, description="Rolling radius of the rear tyre", gt=0, le=10.0)
    Jp1_kgm2: float = param(2 * 0.475, unit="kg m^2", symbol="Jp1", source=T4 + " (2 x 0.475)", description="Polar moment of inertia of the (two) front wheel(s)", gt=0, le=1e5)
    Jp2_kgm2: float = param(0.475, unit="kg m^2", symbol="Jp2", source=T4, description="Polar moment of inertia of the rear wheel", gt=0, le=1e5)
    C1alpha_per_load: float = param(7.579, unit="1/rad", symbol="C1alpha/Fz", source=T4, description="Front tyre side-slip stiffness per unit load (bound high enough for the stiff-tyre limit of the tests)", gt=0, le=1e7)
    C2alpha_per_load: float = param(7.579, unit="1/rad", symbol="C2alpha/Fz", source=T4, description="Rear tyre side-slip stiffness per unit load (bound high enough for the stiff-tyre limit of the tests)", gt=0, le=1e7)
    C1gamma_per_load: float = param(1.02, unit="1/rad", symbol="C1gamma/Fz", source=T4, description="Front camber thrust coefficient per unit load", ge=0, le=1e3)
    C2gamma_per_load: float = param(1.02, unit="1/rad", symbol="C2gamma/Fz", source=T4, description="Rear camber thrust coefficient per unit load", ge=0, le=1e3)
    C1Mz_per_load_m: float = param(0.206, unit="m/rad", symbol="C1Mz/Fz", source=T4, description="Front self-aligning torque coefficient per unit load", ge=0, le=10.0)
    C2Mz_per_load_m: float = param(0.206, unit="m/rad", symbol="C2Mz/Fz", source=T4, description="Rear self-aligning torque coefficient per unit load", ge=0, le=10.0)
    front_relaxation_length_m: float = param(0.0259, unit="m", symbol="sigma1", source=T4 + " (a length, by the dimensions of Eq. A12)", description="Front tyre relaxation length", ge=0, le=10.0)
    rear_relaxation_length_m: float = param(0.0259, unit="m", symbol="sigma2", source=T4, description="Rear tyre relaxation length", ge=0, le=10.0)
    crown_radius_m: float = param(0.084, unit="m", symbol="rt", source=T4, description="Radius of the tyre sidewall (crown radius, contact-point migration, Eq. 4)", ge=0, le=10.0)
    Fz1_N: float = param(1744.2, unit="N", symbol="Fz1", source=T4, description="Front axle vertical load", gt=0, le=1e6)
    Fz2_N: float = param(1210.2, unit="N", symbol="Fz2", source=T4, description="Rear axle vertical load", gt=0, le=1e6)
    gravity_mps2: float = param(9.81, unit="m/s^2", symbol="g", description="Gravitational acceleration", gt=0, le=100.0)
    tilt_lever_ratio: float = param(5.0 / 6.0, unit="1", source="Amati 2011 Sect. 4 (fixed ratio 5/6)", description="Tilting-lever angle / roll angle, phi_l = ratio * phi (free tilting, rigid shock absorbers)", gt=0, le=100.0)
    tyre_shape: TyreShape = TyreShape()
    vehicle: TTWVehicleData = TTWVehicleData()
    chassis: ChassisCompliance = ChassisCompliance()

    @property
    def inertia_about_ground_kgm2(self) -> np.ndarray:
        """(3, 3) inertia tensor of the whole vehicle about O, the ground point below G [kg m^2].

        ISO z-up axes; tensor entries (off-diagonal ``-integral(x z dm) = -Jxz_kgm2``).
        """
        ixz = -self.Jxz_kgm2
        return np.array([[self.Jx_kgm2, 0.0, ixz], [0.0, self.Jy_kgm2, 0.0], [ixz, 0.0, self.Jz_kgm2]])

    @property
    def central_inertia_kgm2(self) -> np.ndarray:
        """(3, 3) central inertia tensor of the whole vehicle (about G, z up) [kg m^2].

        Parallel-axis theorem from :attr:`inertia_about_ground_kgm2` (G is a height
        ``h_m`` above O): ``Jx - m h^2``, ``Jy - m h^2``; Jz and the xz entry are unchanged.
        """
        mh2 = self.total_mass_kg * self.h_m ** 2
        return self.inertia_about_ground_kgm2 - np.diag([mh2, mh2, 0.0])

    def plausibility(self) -> tuple[PlausibilityWarning, ...]:
        """Physically possible but unusual values (see :func:`equivalent_plausibility`)."""
        return equivalent_plausibility(self)

    @property
    def e1_m(self) -> float:
        """Trail normal to the steering axis (Table 4's e1, 'CT, x1 direction') [m]."""
        return self.castor_trail_m * math.cos(self.castor_angle_rad)

    @model_validator(mode="after")
    def _physical(self):
        m, m1 = self.total_mass_kg, self.front_mass_kg
        if m1 >= m:
            raise ValueError(f"front_mass_kg ({m1}) must be smaller than total_mass_kg ({m})")
        if self.h1_m >= 3 * self.h_m + 1.0:
            raise ValueError(f"h1_m ({self.h1_m}) is implausibly high for h_m {self.h_m}")
        # Realisability with every moment about one point (G): Jx, Jy are given about the
        # ground point below G, so they are converted once before the check.
        Ic = self.central_inertia_kgm2
        check_inertia_tensor("Jx_kgm2/Jy_kgm2/Jz_kgm2/Jxz_kgm2 (central values: Jx and Jy about the ground less m h^2)",
                             Ic[0, 0], Ic[1, 1], Ic[2, 2], Ic[0, 2])
        # Loads: the static axle loads must carry the weight and sit where G is.
        weight = m * self.gravity_mps2
        total = self.Fz1_N + self.Fz2_N
        if abs(total - weight) > 0.01 * weight:
            raise ValueError(f"Fz1_N + Fz2_N = {total:.1f} N does not match total_mass_kg * gravity_mps2 = {weight:.1f} N (1 % tolerance)")
        front_expected = weight * self.b_m / (self.a_m + self.b_m)
        if abs(self.Fz1_N - front_expected) > 0.01 * weight:
            raise ValueError(f"Fz1_N = {self.Fz1_N:.1f} N does not match the static front load m g b/(a+b) = {front_expected:.1f} N (1 % of weight)")
        # Body centres of mass: m1 c1 = (m - m1) c2 (G is the total centre of mass).
        lhs, rhs = m1 * self.c1_m, (m - m1) * self.c2_m
        if abs(lhs - rhs) > 0.02 * max(lhs, rhs, 1e-9) + 1e-6:
            raise ValueError(f"c1_m/c2_m: front_mass_kg*c1_m = {lhs:.4g} and (total-front)*c2_m = {rhs:.4g} must balance about G (2 %)")
        if self.c1_m > self.a_m + 0.5:
            raise ValueError(f"c1_m ({self.c1_m}) puts G1 more than 0.5 m ahead of the front axle (a_m = {self.a_m})")
        return self


def layout_product_of_inertia_kgm2(p: EquivalentMotorcycleParameters) -> float:
    """integral(x z dm) of the two body centres alone (point masses at G1 and G2, z up) [kg m^2].

    G1 is ``c1_m`` ahead of G at height ``h1_m``; G2 is ``c2_m`` behind G at the height
    that puts the total centre of mass at ``h_m``. Table 4: about -8 kg m^2.
    """
    m, m1 = p.total_mass_kg, p.front_mass_kg
    m2 = m - m1
    h2 = (m * p.h_m - m1 * p.h1_m) / m2
    return m1 * p.c1_m * (p.h1_m - p.h_m) + m2 * (-p.c2_m) * (h2 - p.h_m)


def equivalent_plausibility(p: EquivalentMotorcycleParameters) -> tuple[PlausibilityWarning, ...]:
    """Warnings for an equivalent-motorcycle set that is possible but unusual.

    Rules (each a physical bound or a proportion of road vehicles, not a fit):

    * central roll radius of gyration ``k_x = sqrt((Jx - m h^2)/m)`` above G's height
      ``h``: with all mass above the ground, the vertical spread of mass obeys
      ``var(z) <= h (H - h)`` (Bhatia-Davis) for a vehicle of height H, so ``k_x > h``
      needs a vehicle taller than ``2 h`` and wider than its track; usually a sign that
      Jx was entered as a central value while this model reads it about the ground;
    * central roll inertia above the yaw inertia for a vehicle whose wheelbase exceeds
      twice G's height (a long vehicle has more mass spread along x than along z);
    * a product of inertia of opposite sign to the point-mass layout of the two bodies
      and larger than it (:func:`layout_product_of_inertia_kgm2`): usually the sign
      convention (product vs tensor entry) read the other way;
    * a front (steered) body heavier than half the vehicle, or its steering-axis radius
      of gyration ``sqrt(J1z/m1)`` above 0.5 m.
    """
    out: list[PlausibilityWarning] = []
    m, h = p.total_mass_kg, p.h_m
    Ic = p.central_inertia_kgm2
    kx = math.sqrt(max(Ic[0, 0], 0.0) / m)
    if kx > h:
        out.append(PlausibilityWarning(("Jx_kgm2", "h_m"), (
            f"central roll radius of gyration sqrt((Jx - m h^2)/m) = {kx:.3f} m exceeds the height of G "
            f"({h:.3f} m); Jx_kgm2 is about the ground line, not about G (a central value would be "
            f"{Ic[0, 0]:.1f} kg m^2 here)")))
    wheelbase = p.a_m + p.b_m
    if Ic[0, 0] > Ic[2, 2] and wheelbase > 2 * h:
        out.append(PlausibilityWarning(("Jx_kgm2", "Jz_kgm2"), (
            f"central roll inertia {Ic[0, 0]:.1f} kg m^2 exceeds the yaw inertia {Ic[2, 2]:.1f} kg m^2 of a vehicle "
            f"with a {wheelbase:.2f} m wheelbase and G at {h:.3f} m")))
    layout = layout_product_of_inertia_kgm2(p)
    if p.Jxz_kgm2 * layout < 0 and abs(p.Jxz_kgm2) > abs(layout):
        out.append(PlausibilityWarning(("Jxz_kgm2",), (
            f"Jxz_kgm2 = {p.Jxz_kgm2:.2f} kg m^2 has the opposite sign of the product of inertia of the two body "
            f"centres alone ({layout:.2f} kg m^2); Jxz_kgm2 is the product integral(x z dm), z up, not the tensor entry")))
    if p.front_mass_kg > 0.5 * m:
        out.append(PlausibilityWarning(("front_mass_kg",), (
            f"the steered front body ({p.front_mass_kg:.1f} kg) is more than half the vehicle ({m:.1f} kg)")))
    k1 = math.sqrt(p.front_Jz_kgm2 / p.front_mass_kg)
    if k1 > 0.5:
        out.append(PlausibilityWarning(("front_Jz_kgm2", "front_mass_kg"), (
            f"the front body's radius of gyration about the steering axis is {k1:.2f} m (> 0.5 m)")))
    return tuple(out)
