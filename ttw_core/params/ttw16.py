"""Parameters of the 16-DOF TTW multibody model (Amati et al. 2011, Sect. 2-3, Tables 1 and 3).

Conventions as in :mod:`ttw_core.params.ttw` (ISO axes, x forward, y left, z up), and Tables 1/4
are read **the same way as for the equivalent model**: ``Jx_kgm2`` and ``Jy_kgm2`` are about the
roll and pitch axes on the ground through the point O below G, ``Jz_kgm2`` about the vertical
through G, and ``Jxz_kgm2`` is the product of inertia ``integral(x z dm)`` (z up; Table 4's
-19.62: Table 1 prints no product).

The text extraction does not carry every value the multibody model needs (tyre radial
stiffness and damping, wishbone and lever geometry, the split of the mass into bodies, the
position of the elastic axis). Each missing value is an assumption whose reasoning is in the
field's ``source`` (they start with ``"assumption:"``); :data:`ASSUMPTIONS` lists them.
The rear body (frame, engine, driver) is not given directly: it is what remains of the totals
of Table 1 once the other bodies are taken out (:meth:`TTW16Parameters.layout`), so the whole
vehicle has exactly Table 1's mass, centre of mass (a, h) and inertias.

>>> p = TTW16Parameters()
>>> round(p.layout()["m_r"], 1)          # rear body incl. driver [kg]
208.0
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import model_validator

from .base import PlausibilityWarning, VehicleParameters, check_inertia_tensor, param
from .ttw import ChassisCompliance, TyreShape

T1 = "Amati 2011 Table 1"
T4 = "Amati 2011 Table 4"
S2 = "Amati 2011 Sect. 2"


def _assume(text: str) -> str:
    return "assumption: " + text


class TTW16Parameters(VehicleParameters):
    """The TTW tricycle as a multibody system (Sect. 3.1-3.2; Table 2's freedoms)."""

    # -- whole vehicle (Table 1) ---------------------------------------------------------------
    wheelbase_m: float = param(1.74, unit="m", symbol="l", source=T1, description="Wheelbase", gt=0.5, le=5.0)
    front_track_m: float = param(1.16, unit="m", symbol="t1", source=T1, description="Front track", gt=0.1, le=3.0)
    total_mass_kg: float = param(301.0, unit="kg", symbol="m", source=T1, description="Vehicle mass + driver", gt=50, le=3000)
    Jx_kgm2: float = param(129.0, unit="kg m^2", symbol="Jx", source=T1 + " (read about the ground line below G, as Table 4)", description="Roll inertia of vehicle + driver about the ground line below G", gt=0, le=1e4)
    Jy_kgm2: float = param(222.0, unit="kg m^2", symbol="Jy", source=T1 + " (about the pitch axis at ground level below G)", description="Pitch inertia of vehicle + driver about the ground-level axis below G", gt=0, le=1e4)
    Jz_kgm2: float = param(105.0, unit="kg m^2", symbol="Jz", source=T1, description="Yaw inertia of vehicle + driver about the vertical through G", gt=0, le=1e4)
    Jxz_kgm2: float = param(-19.62, unit="kg m^2", symbol="Jxz", source=T4 + " (Table 1 prints no product; the product integral(x z dm), z up, as the equivalent model reads it)", description="Product of inertia integral(x z dm) of vehicle + driver", ge=-1e3, le=1e3)
    front_axle_to_cg_m: float = param(0.75, unit="m", symbol="a", source=T1 + " (Table 4's equivalent set uses 0.713)", description="Front axle - centre of gravity distance", gt=0, le=5.0)
    cg_height_m: float = param(0.587, unit="m", symbol="h", source=T1, description="Height of the centre of gravity", gt=0, le=3.0)
    inertia_totals_include_wheels: bool = param(False, unit="-", source=_assume("Table 1 lists the three wheels' masses and inertias apart from the vehicle's Jx, Jy, Jz, as multibody data sheets do for bodies modelled separately. Read as including the wheels (with Jx about the ground line, as the equivalent model reads it), the rear body (frame, engine, 75 kg driver) would be left with a roll inertia that is not positive: the two front wheels alone take 10.9 kg m^2 of the 25.3 kg m^2 central roll inertia. So the inertias are read as those of everything but the wheels, the mass and centre of mass (a, h) as those of everything"), description="Whether Table 1's Jx, Jy, Jz, Jxz include the three wheels (the mass, a and h always do)")
    gravity_mps2: float = param(9.81, unit="m/s^2", symbol="g", description="Gravitational acceleration", gt=0, le=100)
    # -- wheels and tyres (Table 1, Table 4, Sect. 3.2) ---------------------------------------------
    front_wheel_mass_kg: float = param(12.5, unit="kg", source=T1, description="Mass of each front wheel", gt=0, le=100)
    front_wheel_polar_inertia_kgm2: float = param(0.47, unit="kg m^2", source=T1, description="Polar (spin) inertia of each front wheel", gt=0, le=10)
    front_wheel_transverse_inertia_kgm2: float = param(0.25, unit="kg m^2", source=_assume("about half the polar inertia, as for a rim and tyre (a thin ring has exactly half); Sect. 4 says the paper tuned the transverse inertias on track without printing them"), description="Transverse (diametral) inertia of each front wheel", gt=0, le=10)
    rear_wheel_mass_kg: float = param(13.0, unit="kg", source=T1, description="Mass of the rear wheel", gt=0, le=100)
    rear_wheel_polar_inertia_kgm2: float = param(0.475, unit="kg m^2", source=T1, description="Polar (spin) inertia of the rear wheel", gt=0, le=10)
    rear_wheel_transverse_inertia_kgm2: float = param(0.25, unit="kg m^2", source=_assume("half the polar inertia, as the front"), description="Transverse inertia of the rear wheel", gt=0, le=10)
    front_rolling_radius_m: float = param(0.308, unit="m", symbol="R01", source=T4, description="Loaded rolling radius of the front tyres (hub height at static load)", gt=0.1, le=1.0)
    rear_rolling_radius_m: float = param(0.319, unit="m", symbol="R02", source=T4, description="Loaded rolling radius of the rear tyre", gt=0.1, le=1.0)
    front_crown_radius_m: float = param(0.084, unit="m", symbol="rtf", source=T4 + " (Table 1's rtf is not legible; Table 4's rt used for both, as the equivalent model)", description="Radius of the front tyre sidewall (round profile, Eq. 4)", ge=0, le=0.3)
    rear_crown_radius_m: float = param(0.084, unit="m", symbol="rtr", source=T4 + " (as the front)", description="Radius of the rear tyre sidewall", ge=0, le=0.3)
    front_tyre_radial_stiffness_N_per_m: float = param(1.6e5, unit="N/m", symbol="ktf", source=_assume("Table 1's value is not legible; 1.6e5 N/m is typical of a 150/60 R17 motorcycle tyre at road pressure (measured radial stiffnesses of 120-180 section tyres lie at 1.4-2.0e5 N/m)"), description="Front tyre radial stiffness (Eq. 2)", gt=0, le=1e9)
    front_tyre_radial_damping_Ns_per_m: float = param(150.0, unit="N s/m", symbol="ctf", source=_assume("not legible; a few hundred N s/m or less is typical of tyre carcass damping (damping ratio about 0.05 on the unsprung mass)"), description="Front tyre radial damping (Eq. 2)", ge=0, le=1e6)
    rear_tyre_radial_stiffness_N_per_m: float = param(1.8e5, unit="N/m", symbol="ktr", source=_assume("not legible; 170/60 R17, a little stiffer than the front"), description="Rear tyre radial stiffness (Eq. 2)", gt=0, le=1e9)
    rear_tyre_radial_damping_Ns_per_m: float = param(150.0, unit="N s/m", symbol="ctr", source=_assume("as the front"), description="Rear tyre radial damping (Eq. 2)", ge=0, le=1e6)
    cornering_stiffness_per_load: float = param(7.579, unit="1/rad", symbol="C_alpha/Fz", source=T4 + " (the slope of Fig. 7a; the same for all three tyres, as Table 4)", description="Side-slip stiffness per unit vertical load", gt=0, le=1e7)
    camber_stiffness_per_load: float = param(1.02, unit="1/rad", symbol="C_gamma/Fz", source=T4, description="Camber thrust stiffness per unit vertical load", ge=0, le=1e3)
    aligning_stiffness_per_load_m: float = param(0.206, unit="m/rad", symbol="C_Mz/Fz", source=T4, description="Self-aligning torque coefficient per unit vertical load", ge=0, le=10)
    longitudinal_slip_stiffness_per_load: float = param(15.0, unit="1", source=_assume("not in the paper (it ignores longitudinal slip, assumption 6); 15 is typical of motorcycle tyres (Pacejka 2002 Ch. 11). It only ties the wheel spins to the ground: the spin-rate roots are fast and real"), description="Longitudinal slip stiffness per unit vertical load", gt=0, le=1e7)
    relaxation_length_m: float = param(0.0259, unit="m", symbol="sigma", source=T4 + " (a length, as the equivalent model reads it)", description="Tyre relaxation length of the first-order lag (Eq. A10)", ge=0, le=5)
    tyre_shape: TyreShape = TyreShape()
    # -- front suspension and steering (Sect. 2, Table 1) --------------------------------------------
    castor_trail_m: float = param(0.029, unit="m", symbol="CT", source=T1 + " (15, 29, 46 mm)", description="Castor (ground) trail of the front wheels", gt=-0.2, lt=0.3)
    castor_angle_rad: float = param(0.1442, unit="rad", symbol="eta", source=T4 + " (the same reading as the equivalent model; Sect. 2's text says about 22 deg, see README)", description="Castor angle of the king pins and steering column", ge=0, lt=0.8)
    kingpin_angle_rad: float = param(math.radians(22.3), unit="rad", source=S2 + " (22.3 deg)", description="King-pin (lateral) inclination", ge=0, lt=0.8)
    kingpin_offset_m: float = param(0.0221, unit="m", source=S2 + " (22.1 mm)", description="King-pin ground offset inside the contact point", ge=-0.2, le=0.2)
    steering_ratio: float = param(1.0, unit="1", source=S2 + " (lever 1_1 and beams 1_4 of about equal length: 'near to one')", description="Wheel steer angle per handlebar angle (linkage ratio, Ackermann neglected)", gt=0.2, le=5)
    steering_line_inertia_kgm2: float = param(0.5594, unit="kg m^2", source=T1 + " ('steering line': column, handlebar, lever 1_1 and rods about the column axis; the uprights and wheels are separate bodies)", description="Inertia of the steering column line about its axis", gt=0, le=10)
    steering_line_mass_kg: float = param(4.0, unit="kg", source=_assume("handlebar, column, lever and rods of steel tube"), description="Mass of the steering line (on its axis)", gt=0, le=100)
    steer_damping_Nms_per_rad: float = param(17.0, unit="N m s/rad", symbol="c_delta", source="Amati 2011 Sect. 4 (identified on track), lumped at the column (Sect. 3.3)", description="Steering damping at the column", ge=0, le=1e4)
    upright_mass_kg: float = param(6.0, unit="kg", source=_assume("upright, hub and brake of a scooter front corner plus half of the two wishbones"), description="Unsprung mass of each front upright (without the wheel)", gt=0, le=100)
    upright_inertia_kgm2: float = param(0.03, unit="kg m^2", source=_assume("a 6 kg compact part, radius of gyration 7 cm"), description="Central inertia of each upright (isotropic)", gt=0, le=10)
    front_suspension_stiffness_N_per_m: float = param(9e4, unit="N/m", source=T1 + " (2 x 9e4: each side, read at the wheel, motion ratio 1 assumed)", description="Front spring of each side (at the wheel)", gt=0, le=1e9)
    front_suspension_damping_Ns_per_m: float = param(1.85e4, unit="N s/m", source=T1 + " (2 x 1.85e4: each side, at the wheel)", description="Front damper of each side (at the wheel)", ge=0, le=1e8)
    tilt_lever_ratio: float = param(5.0 / 6.0, unit="1", source="Amati 2011 Sect. 4 (fixed ratio 5/6)", description="Lever angle (relative to the front body) per roll angle with undeformed shock absorbers; sets the wheel travel per lever radian, half_track / ratio", gt=0.05, le=20)
    tilt_lever_inertia_kgm2: float = param(0.02, unit="kg m^2", source=_assume("'negligibly small' (Sect. 2): a 1 kg, 0.25 m steel lever about its hinge"), description="Inertia of the tilting lever about its hinge", gt=0, le=10)
    tilt_lever_mode: Literal["free", "locked", "actuated"] = param("free", unit="-", source=S2, description="Tilting lever free (motorcycle-like roll), locked to the front body (roll through the shock absorbers only) or actuated (a position servo between front body and lever following the input tilt_lever_command)")
    tilt_actuator_stiffness_Nm_per_rad: float = param(2e4, unit="N m/rad", source=_assume("a servo of about 10 Hz bandwidth on the lever's load"), description="Position gain of the lever actuator (actuated mode)", ge=0, le=1e9)
    tilt_actuator_damping_Nms_per_rad: float = param(500.0, unit="N m s/rad", source=_assume("rate gain of the lever actuator"), description="Rate gain of the lever actuator (actuated mode)", ge=0, le=1e8)
    # -- rear suspension (Table 1) -----------------------------------------------------------------
    rear_suspension_stiffness_N_per_m: float = param(9e4, unit="N/m", source=T1 + " (at the wheel, motion ratio 1 assumed)", description="Rear spring", gt=0, le=1e9)
    rear_suspension_damping_Ns_per_m: float = param(1.85e4, unit="N s/m", source=T1 + " (at the wheel)", description="Rear damper", ge=0, le=1e8)
    rear_arm_mass_kg: float = param(8.0, unit="kg", source=_assume("swing-arm half, hub, brake and sprocket, moving with the rear wheel"), description="Unsprung mass moving with the rear wheel (without it)", gt=0, le=100)
    # -- body split (Sect. 2, Fig. 2) --------------------------------------------------------------
    front_body_mass_kg: float = param(30.0, unit="kg", source=_assume("box beam 9, the inner halves of the wishbones, the lever mount and front bodywork"), description="Mass of the front body (9)", gt=0, le=500)
    front_body_cg_ahead_of_axle_m: float = param(-0.05, unit="m", source=_assume("the box beam spans the front axle"), description="x of the front body's centre of mass ahead of the front axle", ge=-2, le=1)
    front_body_cg_height_m: float = param(0.40, unit="m", source=_assume("box beam at about wheel-centre height plus bodywork"), description="Height of the front body's centre of mass", gt=0, le=2)
    front_body_inertia_kgm2: tuple[float, float, float] = param((1.5, 1.2, 1.5), unit="kg m^2", source=_assume("a 30 kg body about 0.6 m across"), description="Central inertias (xx, yy, zz) of the front body")
    elastic_axis_ahead_of_cg_m: float = param(0.35, unit="m", source=_assume("the bolted joint 12 of Fig. 2 between the front body and the truss, 0.4 m behind the front axle"), description="x of the compliant joint (its lateral slide and longitudinal elastic axis) ahead of G", ge=-2, le=2)
    elastic_axis_height_m: float = param(0.30, unit="m", source=_assume("Sect. 5: 'reduced vertical distance of the longitudinal elastic axis ... from the ground'"), description="Height of the longitudinal elastic axis", gt=0, le=2)
    steering_line_behind_axle_m: float = param(0.35, unit="m", source=_assume("the column runs back from the box beam towards the handlebar"), description="x of the steering line's centre behind the front axle", ge=-1, le=2)
    steering_line_height_m: float = param(0.75, unit="m", source=_assume("handlebar height"), description="Height of the steering line's centre", gt=0, le=2)
    tilt_lever_height_m: float = param(0.40, unit="m", source=_assume("coaxial with the wishbone hinges (Sect. 2)"), description="Height of the lever hinge (on the front axle line)", gt=0, le=2)
    chassis: ChassisCompliance = ChassisCompliance()

    # -- derived -----------------------------------------------------------------------------------
    @property
    def half_track_m(self) -> float:
        return 0.5 * self.front_track_m

    @property
    def lever_arm_m(self) -> float:
        """Wheel travel per lever radian [m]: half_track / tilt_lever_ratio (phi_l = ratio * phi, Sect. 4)."""
        return self.half_track_m / self.tilt_lever_ratio

    @property
    def rear_axle_to_cg_m(self) -> float:
        return self.wheelbase_m - self.front_axle_to_cg_m

    def static_axle_loads_N(self) -> tuple[float, float]:
        """(front axle, rear axle) static loads implied by a, l and m g [N] (the lever rule)."""
        w = self.total_mass_kg * self.gravity_mps2
        return w * self.rear_axle_to_cg_m / self.wheelbase_m, w * self.front_axle_to_cg_m / self.wheelbase_m

    def _known_bodies(self):
        """(name, mass, x, z, Ixx, Iyy, Izz, Ixz tensor) of every body but the rear; x from G, z up."""
        a, b = self.front_axle_to_cg_m, self.rear_axle_to_cg_m
        R1, R2 = self.front_rolling_radius_m, self.rear_rolling_radius_m
        t = self.half_track_m
        out = []
        for side in (1, -1):
            out.append(("wheel", self.front_wheel_mass_kg, a, R1, side * t, self.front_wheel_transverse_inertia_kgm2,
                        self.front_wheel_polar_inertia_kgm2, self.front_wheel_transverse_inertia_kgm2))
            out.append(("upright", self.upright_mass_kg, a, R1, side * t) + (self.upright_inertia_kgm2,) * 3)
        fx, fy, fz = self.front_body_inertia_kgm2
        out.append(("front", self.front_body_mass_kg, a + self.front_body_cg_ahead_of_axle_m,
                    self.front_body_cg_height_m, 0.0, fx, fy, fz))
        out.append(("column", self.steering_line_mass_kg, a - self.steering_line_behind_axle_m,
                    self.steering_line_height_m, 0.0, 0.0, 0.0, 0.0))   # inertia about its own axis added apart
        out.append(("lever", 1.0, a, self.tilt_lever_height_m, 0.0, self.tilt_lever_inertia_kgm2, 0.0, 0.0))
        out.append(("arm", self.rear_arm_mass_kg, -b, R2, 0.0, 0.0, 0.0, 0.0))
        out.append(("rear_wheel", self.rear_wheel_mass_kg, -b, R2, 0.0, self.rear_wheel_transverse_inertia_kgm2,
                    self.rear_wheel_polar_inertia_kgm2, self.rear_wheel_transverse_inertia_kgm2))
        return out

    def layout(self) -> dict[str, float]:
        """The rear body (frame, engine, driver) as the remainder of Table 1's totals.

        Returns its mass ``m_r``, centre ``x_r`` (ahead of G), ``z_r`` (height) and central
        inertias ``Irxx, Iryy, Irzz`` and tensor entry ``Irxz`` (z up) [kg, m, kg m^2], such that
        all bodies together have mass m, centre of mass at (0, h) and, about G, the central
        inertias Jx - m h^2, Jy - m h^2, Jz and the product Jxz (without the wheels unless
        ``inertia_totals_include_wheels``).
        """
        m, h = self.total_mass_kg, self.cg_height_m
        bodies = self._known_bodies()
        ms = sum(bb[1] for bb in bodies)
        m_r = m - ms
        x_r = -sum(bb[1] * bb[2] for bb in bodies) / m_r
        z_r = (m * h - sum(bb[1] * bb[3] for bb in bodies)) / m_r
        # whole-vehicle central tensor (about G), z up
        Ixx, Iyy, Izz = self.Jx_kgm2 - m * h ** 2, self.Jy_kgm2 - m * h ** 2, self.Jz_kgm2
        Ixz = -self.Jxz_kgm2
        for name, mb, x, z, y, ixx, iyy, izz in bodies:
            if name.endswith("wheel") and not self.inertia_totals_include_wheels:
                continue
            dx, dz = x, z - h
            Ixx -= ixx + mb * (y * y + dz * dz)
            Iyy -= iyy + mb * (dx * dx + dz * dz)
            Izz -= izz + mb * (dx * dx + y * y)
            Ixz -= -mb * dx * dz
        # the rear body about its own centre
        dx, dz = x_r, z_r - h
        Ixx -= m_r * dz * dz
        Iyy -= m_r * (dx * dx + dz * dz)
        Izz -= m_r * dx * dx
        Ixz -= -m_r * dx * dz
        # the steering line's own inertia about its (castor-tilted) axis is in the totals as well
        J = self.steering_line_inertia_kgm2
        eta = self.castor_angle_rad
        s = np.array([-math.sin(eta), 0.0, math.cos(eta)])
        Jc = J * np.outer(s, s)
        Ixx -= Jc[0, 0]; Iyy -= 0.0; Izz -= Jc[2, 2]; Ixz -= Jc[0, 2]
        return dict(m_r=m_r, x_r=x_r, z_r=z_r, Irxx=Ixx, Iryy=Iyy, Irzz=Izz, Irxz=Ixz)

    @model_validator(mode="after")
    def _physical(self):
        for i, v in enumerate(self.front_body_inertia_kgm2):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"front_body_inertia_kgm2[{i}] must be a finite number > 0, got {v!r}")
        lay = self.layout()
        if lay["m_r"] <= 0.2 * self.total_mass_kg:
            raise ValueError(f"total_mass_kg ({self.total_mass_kg}) leaves only {lay['m_r']:.1f} kg for the rear body "
                             "once wheels, uprights, front body, steering line, lever and arm are taken out")
        if not (0 < lay["z_r"] < 3 * self.cg_height_m):
            raise ValueError(f"cg_height_m: the rear body's centre would be at {lay['z_r']:.3f} m")
        check_inertia_tensor("Jx_kgm2/Jy_kgm2/Jz_kgm2/Jxz_kgm2 (the rear body's central inertia left once the other "
                             "bodies are taken out of Table 1's totals)",
                             lay["Irxx"], lay["Iryy"], lay["Irzz"], lay["Irxz"])
        Ff, Fr = self.static_axle_loads_N()
        g = self.gravity_mps2
        if Ff / 2 <= (self.front_wheel_mass_kg + self.upright_mass_kg) * g:
            raise ValueError("front_axle_to_cg_m: the front springs would carry no load (front unsprung weight exceeds the axle load)")
        if Fr <= (self.rear_wheel_mass_kg + self.rear_arm_mass_kg) * g:
            raise ValueError("front_axle_to_cg_m: the rear spring would carry no load")
        if self.front_axle_to_cg_m >= self.wheelbase_m:
            raise ValueError(f"front_axle_to_cg_m ({self.front_axle_to_cg_m}) must be smaller than wheelbase_m ({self.wheelbase_m})")
        return self

    def plausibility(self) -> tuple[PlausibilityWarning, ...]:
        """Unusual but possible values: a rear body with a tiny roll radius of gyration, overdamped suspension."""
        out = []
        lay = self.layout()
        k = math.sqrt(lay["Irxx"] / lay["m_r"])
        if k < 0.15:
            out.append(PlausibilityWarning(("Jx_kgm2",), (
                f"the rear body (frame, engine, driver; {lay['m_r']:.0f} kg) keeps a central roll radius of gyration of "
                f"only {k:.3f} m once the wheels and front parts are taken out of Jx")))
        for side, kk, c, mu in (("front", self.front_suspension_stiffness_N_per_m, self.front_suspension_damping_Ns_per_m,
                                 self.static_axle_loads_N()[0] / 2 / self.gravity_mps2),
                                ("rear", self.rear_suspension_stiffness_N_per_m, self.rear_suspension_damping_Ns_per_m,
                                 self.static_axle_loads_N()[1] / self.gravity_mps2)):
            zeta = c / (2 * math.sqrt(kk * mu))
            if zeta > 1.0:
                out.append(PlausibilityWarning((f"{side}_suspension_damping_Ns_per_m",), (
                    f"the {side} suspension is overdamped (damping ratio {zeta:.2f} on the sprung mass it carries); "
                    "Table 1's damper may be quoted at the shock with a motion ratio the text does not give")))
        return tuple(out)


#: Every assumption of the set (field -> reasoning), for the README.
ASSUMPTIONS: dict[str, str] = {
    name: str((info.json_schema_extra or {}).get("source", ""))[len("assumption: "):]
    for name, info in TTW16Parameters.model_fields.items()
    if str((info.json_schema_extra or {}).get("source", "")).startswith("assumption:")
}
