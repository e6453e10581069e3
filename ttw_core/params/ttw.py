"""TTW parameter sets: the equivalent motorcycle (Table 4), the tricycle data
(Table 1) and the chassis compliance (Table 3) of Amati et al. (2011).

Conventions (used by every model in :mod:`ttw_core.models`): ISO axes, x forward,
y left, z up; roll ``phi`` positive leaning right, yaw ``psi`` positive turning
left, steer ``delta`` positive steering left (right-handed about the steering
axis pointing up). Products of inertia are **inertia-tensor entries**
(``Jxz = -integral(x z dm)`` in these z-up axes); see ``Jxz_kgm2`` for why.
"""

from __future__ import annotations

import math

from pydantic import model_validator

from .base import ParameterSet, check_inertia_tensor, param

T4 = "Amati 2011 Table 4"
T1 = "Amati 2011 Table 1"
T3 = "Amati 2011 Table 3"


class TTWVehicleData(ParameterSet):
    """Data of the real tricycle (Table 1), kept for the multibody-level models."""

    wheelbase_m: float = param(1.74, unit="m", symbol="l", source=T1, description="Wheelbase", gt=0, le=10.0)
    front_track_m: float = param(1.16, unit="m", symbol="t1", source=T1, description="Front track", gt=0, le=10.0)
    mass_kg: float = param(301.0, unit="kg", symbol="m", source=T1, description="Vehicle mass + driver", gt=0, le=1e4)
    Jx_kgm2: float = param(129.0, unit="kg m^2", symbol="Jx", source=T1, description="Vehicle + driver moment of inertia about the roll axis", gt=0, le=1e5)
    Jy_kgm2: float = param(222.0, unit="kg m^2", symbol="Jy", source=T1, description="Vehicle + driver moment of inertia about the pitch axis", gt=0, le=1e5)
    Jz_kgm2: float = param(105.0, unit="kg m^2", symbol="Jz", source=T1, description="Vehicle + driver moment of inertia about the yaw axis", gt=0, le=1e5)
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


class EquivalentMotorcycleParameters(ParameterSet):
    """The four-DOF equivalent motorcycle of Sect. 3.4 / Appendix 2 (Table 4).

    ``castor_trail_m`` is the **ground** trail of Table 1 (15, 29, 46 mm); the
    equations use the trail normal to the steering axis,
    ``e1 = castor_trail_m * cos(caster_angle_rad)``, which reproduces Table 4's
    e1 = 0.0287 m from 29 mm and eta = 0.1442 rad (see :attr:`e1_m`).
    Tyre coefficients are given per unit vertical load, as in Table 4, and are
    scaled by the axle loads ``Fz1_N`` / ``Fz2_N``.
    """

    total_mass_kg: float = param(301.0, unit="kg", symbol="m", source=T4, description="Total mass (vehicle + 75 kg driver)", gt=0, le=1e4)
    front_mass_kg: float = param(48.5, unit="kg", symbol="m1", source=T4, description="Mass of the front body (body 1)", gt=0, le=1e4)
    front_Jx_kgm2: float = param(11.02, unit="kg m^2", symbol="J1x", source=T4, description="Moment of inertia of body 1 about x1 (an equivalent body, not rigid: the base equations do not use it; the frame_torsional_compliance effect does)", gt=0, le=1e5)
    front_Jy_kgm2: float = param(3.19, unit="kg m^2", symbol="J1y", source=T4, description="Moment of inertia of body 1 about y1", gt=0, le=1e5)
    front_Jz_kgm2: float = param(0.5594, unit="kg m^2", symbol="J1z", source=T4, description="Moment of inertia of body 1 about z1 (parallel to the steering axis, through G1)", gt=0, le=1e5)
    front_Jxz_kgm2: float = param(0.0, unit="kg m^2", symbol="J1xz", source=T4, description="x1z1 inertia-tensor entry of body 1 (-integral x1 z1 dm)", le=1e5)
    Jx_kgm2: float = param(128.984, unit="kg m^2", symbol="Jx", source=T4, description="Roll moment of inertia of the vehicle about the x axis through G", gt=0, le=1e5)
    Jy_kgm2: float = param(222.65, unit="kg m^2", symbol="Jy", source=T4, description="Pitch moment of inertia of the vehicle about G", gt=0, le=1e5)
    Jz_kgm2: float = param(104.86, unit="kg m^2", symbol="Jz", source=T4, description="Yaw moment of inertia of the vehicle about G", gt=0, le=1e5)
    Jxz_kgm2: float = param(-19.62, unit="kg m^2", symbol="Jxz", source=T4,
                            description="xz inertia-tensor entry of the vehicle about G (ISO z up). The paper's own M24 and M34 entries "
                                        "(J1z cos eta + J1xz sin eta, -J1z sin eta + J1xz cos eta) only follow from the angular momentum "
                                        "if J1xz is the tensor entry; we read Jxz the same way", le=1e5)
    a_m: float = param(0.713, unit="m", symbol="a", source=T4, description="Distance G - front axle in x", gt=0, le=10.0)
    b_m: float = param(1.03, unit="m", symbol="b", source=T4, description="Distance G - rear axle in x", gt=0, le=10.0)
    c1_m: float = param(0.693, unit="m", symbol="c1", source=T4, description="Distance G - G1 (front body centre of mass) in x", ge=0, le=10.0)
    c2_m: float = param(0.133, unit="m", symbol="c2", source=T4, description="Distance G - G2 (rear body centre of mass) in x", ge=0, le=10.0)
    e_m: float = param(0.0115, unit="m", symbol="e", source=T4, description="Distance of G1 ahead of the steering axis (normal to it)", le=10.0)
    castor_trail_m: float = param(0.029, unit="m", symbol="CT", source=T1 + " (15, 29, 46 mm)", description="Castor (ground) trail", gt=-0.2, lt=0.5)
    caster_angle_rad: float = param(0.1442, unit="rad", symbol="eta", source=T4, description="Caster angle of the equivalent steering axis from the vertical (the text of Sect. 2 says about 22 deg; Table 4 gives 0.1442 rad = 8.26 deg)", ge=0, lt=math.pi / 2)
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
    def e1_m(self) -> float:
        """Trail normal to the steering axis (Table 4's e1, 'CT, x1 direction') [m]."""
        return self.castor_trail_m * math.cos(self.caster_angle_rad)

    @model_validator(mode="after")
    def _physical(self):
        m, m1 = self.total_mass_kg, self.front_mass_kg
        if m1 >= m:
            raise ValueError(f"front_mass_kg ({m1}) must be smaller than total_mass_kg ({m})")
        if self.h1_m >= 3 * self.h_m + 1.0:
            raise ValueError(f"h1_m ({self.h1_m}) is implausibly high for h_m {self.h_m}")
        check_inertia_tensor("Jx_kgm2/Jy_kgm2/Jz_kgm2/Jxz_kgm2", self.Jx_kgm2, self.Jy_kgm2, self.Jz_kgm2, self.Jxz_kgm2)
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
