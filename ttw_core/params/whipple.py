"""Parameters of the Whipple bicycle benchmark (Meijaard et al. 2007, Table 1).

Meijaard J.P., Papadopoulos J.M., Ruina A. & Schwab A.L. (2007), *Linearized
dynamics equations for the balance and steer of a bicycle: a benchmark and
review*, Proc. R. Soc. A 463, 1955-1982, doi:10.1098/rspa.2007.1857.

Four rigid bodies: the rear wheel R, the rear body and frame assembly B (rider
included), the front handlebar and fork assembly H and the front wheel F.

Conventions: **Meijaard's own axes**, not the ISO axes of the rest of ttw. The
origin is the rear-wheel contact point P in the upright reference
configuration, x forward, y to the right, z **down**; so mass centres above the
ground have negative z (``rear_body_cm_z_m = -0.9``). Inertia entries are those
of each body's central inertia tensor in these axes (``[[Ixx, 0, Ixz], [0, Iyy,
0], [Ixz, 0, Izz]]``, bodies symmetric about the xz plane). The wheels are
axisymmetric: ``Izz = Ixx`` (Meijaard 2007 eq. A6), so only Ixx and the polar
moment Iyy are parameters. The forward speed v is not a parameter: it is the
argument of the model's matrices.
"""

from __future__ import annotations

import math
from typing import Any

from pydantic import model_validator

from .base import VehicleParameters, check_inertia_tensor, param

T1 = "Meijaard 2007 Table 1"

#: Relative tolerance of the wheel inertia inequalities (the benchmark sits 0.5 % inside them).
_REL_TOL = 1e-9


class Meijaard2007Parameters(VehicleParameters):
    """The 26 design parameters of the benchmark bicycle (Table 1; g included).

    Defaults are the benchmark values of Table 1. Every field carries its unit,
    Meijaard's symbol and the source in its metadata (``json_schema_extra``);
    :meth:`to_meijaard` / :meth:`from_meijaard` convert to and from a dict keyed
    by those symbols (``w``, ``c``, ``lambda``, ``g``, ``rR``, ``mR``, ...), the
    form used by BicycleParameters and the paper.

    Physical checks (each error names the field(s)): positive masses, radii,
    wheelbase, gravity and wheel inertias; steer-axis tilt in [0, pi/2);
    mass centres of B and H above the ground (z < 0, z down); wheel inertias
    of an axisymmetric wheel (``Iyy <= 2 Ixx``, the thin-disc limit of the
    triangle inequality with ``Izz = Ixx``, and ``Iyy <= m r^2``, mass inside
    the rolling radius); B and H inertia tensors positive definite and
    satisfying the triangle inequality.

    Examples
    --------
    >>> p = Meijaard2007Parameters()
    >>> p.wheelbase_m, p.trail_m, round(p.steer_axis_tilt_rad, 12)
    (1.02, 0.08, 0.314159265359)
    >>> p.to_meijaard()["IBxz"]
    2.4
    """

    # -- geometry and gravity -----------------------------------------------------
    wheelbase_m: float = param(1.02, unit="m", symbol="w", source=T1, gt=0,
                               description="Wheel base: distance between the wheel contact points (upright)", le=100.0)
    trail_m: float = param(0.08, unit="m", symbol="c", source=T1,
                           description="Trail: distance of the front contact point behind the steer axis intersection "
                                       "with the ground (negative: ahead of it)", le=100.0)
    steer_axis_tilt_rad: float = param(math.pi / 10, unit="rad", symbol="lambda", source=T1 + " (pi/10 = 18 deg)",
                                       ge=0, lt=math.pi / 2,
                                       description="Steer axis tilt from the vertical (90 deg minus the head angle)")
    gravity_mps2: float = param(9.81, unit="m/s^2", symbol="g", source=T1, gt=0,
                                description="Gravitational acceleration", le=100.0)

    # -- rear wheel R ---------------------------------------------------------------
    rear_wheel_radius_m: float = param(0.3, unit="m", symbol="rR", source=T1, gt=0,
                                       description="Rear wheel radius", le=100.0)
    rear_wheel_mass_kg: float = param(2.0, unit="kg", symbol="mR", source=T1, gt=0,
                                      description="Rear wheel mass", le=1e4)
    rear_wheel_Ixx_kgm2: float = param(0.0603, unit="kg m^2", symbol="IRxx", source=T1, gt=0,
                                       description="Rear wheel moment of inertia about a diameter (IRzz = IRxx)", le=1e5)
    rear_wheel_Iyy_kgm2: float = param(0.12, unit="kg m^2", symbol="IRyy", source=T1, gt=0,
                                       description="Rear wheel polar moment of inertia (about the axle)", le=1e5)

    # -- rear body and frame assembly B (rider included) ---------------------------
    rear_body_cm_x_m: float = param(0.3, unit="m", symbol="xB", source=T1,
                                    description="x (forward) coordinate of the rear body mass centre from the rear contact point", le=100.0)
    rear_body_cm_z_m: float = param(-0.9, unit="m", symbol="zB", source=T1, lt=0,
                                    description="z (down) coordinate of the rear body mass centre; negative = above the ground")
    rear_body_mass_kg: float = param(85.0, unit="kg", symbol="mB", source=T1, gt=0,
                                     description="Rear body and frame mass (rider included)", le=1e4)
    rear_body_Ixx_kgm2: float = param(9.2, unit="kg m^2", symbol="IBxx", source=T1, gt=0,
                                      description="Rear body central moment of inertia about x", le=1e5)
    rear_body_Iyy_kgm2: float = param(11.0, unit="kg m^2", symbol="IByy", source=T1, gt=0,
                                      description="Rear body central moment of inertia about y", le=1e5)
    rear_body_Izz_kgm2: float = param(2.8, unit="kg m^2", symbol="IBzz", source=T1, gt=0,
                                      description="Rear body central moment of inertia about z", le=1e5)
    rear_body_Ixz_kgm2: float = param(2.4, unit="kg m^2", symbol="IBxz", source=T1,
                                      description="Rear body central inertia-tensor entry xz (Meijaard axes, z down)", le=1e5)

    # -- front handlebar and fork assembly H ----------------------------------------
    front_frame_cm_x_m: float = param(0.9, unit="m", symbol="xH", source=T1,
                                      description="x (forward) coordinate of the handlebar/fork mass centre from the rear contact point", le=100.0)
    front_frame_cm_z_m: float = param(-0.7, unit="m", symbol="zH", source=T1, lt=0,
                                      description="z (down) coordinate of the handlebar/fork mass centre; negative = above the ground")
    front_frame_mass_kg: float = param(4.0, unit="kg", symbol="mH", source=T1, gt=0,
                                       description="Handlebar and fork assembly mass", le=1e4)
    front_frame_Ixx_kgm2: float = param(0.05892, unit="kg m^2", symbol="IHxx", source=T1, gt=0,
                                        description="Handlebar/fork central moment of inertia about x", le=1e5)
    front_frame_Iyy_kgm2: float = param(0.06, unit="kg m^2", symbol="IHyy", source=T1, gt=0,
                                        description="Handlebar/fork central moment of inertia about y", le=1e5)
    front_frame_Izz_kgm2: float = param(0.00708, unit="kg m^2", symbol="IHzz", source=T1, gt=0,
                                        description="Handlebar/fork central moment of inertia about z", le=1e5)
    front_frame_Ixz_kgm2: float = param(-0.00756, unit="kg m^2", symbol="IHxz", source=T1,
                                        description="Handlebar/fork central inertia-tensor entry xz (Meijaard axes, z down)", le=1e5)

    # -- front wheel F ----------------------------------------------------------------
    front_wheel_radius_m: float = param(0.35, unit="m", symbol="rF", source=T1, gt=0,
                                        description="Front wheel radius", le=100.0)
    front_wheel_mass_kg: float = param(3.0, unit="kg", symbol="mF", source=T1, gt=0,
                                       description="Front wheel mass", le=1e4)
    front_wheel_Ixx_kgm2: float = param(0.1405, unit="kg m^2", symbol="IFxx", source=T1, gt=0,
                                        description="Front wheel moment of inertia about a diameter (IFzz = IFxx)", le=1e5)
    front_wheel_Iyy_kgm2: float = param(0.28, unit="kg m^2", symbol="IFyy", source=T1, gt=0,
                                        description="Front wheel polar moment of inertia (about the axle)", le=1e5)

    # -- conversions ------------------------------------------------------------------
    @classmethod
    def symbol_map(cls) -> dict[str, str]:
        """Map Meijaard symbol -> field name (``{"w": "wheelbase_m", ...}``)."""
        out = {}
        for name, info in cls.model_fields.items():
            extra = info.json_schema_extra
            if isinstance(extra, dict) and "symbol" in extra:
                out[str(extra["symbol"])] = name
        return out

    def to_meijaard(self) -> dict[str, float]:
        """The parameters keyed by Meijaard's symbols (SI): ``{"w": 1.02, "c": 0.08, ...}``."""
        return {sym: float(getattr(self, name)) for sym, name in self.symbol_map().items()}

    @classmethod
    def from_meijaard(cls, values: dict[str, Any]) -> "Meijaard2007Parameters":
        """Build from a dict keyed by Meijaard's symbols (missing keys keep their default).

        ``lam`` is accepted for ``lambda`` (BicycleParameters spelling). Unknown
        symbols raise ``ValueError`` naming them; IRzz/IFzz are not parameters
        (an axisymmetric wheel has Izz = Ixx), so they are rejected too unless equal to Ixx.
        """
        sym = cls.symbol_map()
        data: dict[str, Any] = {}
        for key, value in values.items():
            if key == "lam":
                key = "lambda"
            if key in ("IRzz", "IFzz"):
                ixx = values.get(key[:2] + "xx")
                if ixx is not None and value == ixx:
                    continue
                raise ValueError(f"{key}: the benchmark wheel is axisymmetric (Izz = Ixx); "
                                 f"got {key} = {value} and {key[:2]}xx = {ixx}")
            if key not in sym:
                raise ValueError(f"unknown Meijaard 2007 symbol {key!r}; known symbols: {sorted(sym)}")
            data[sym[key]] = value
        return cls.model_validate(data)

    # -- physical consistency ---------------------------------------------------------
    @model_validator(mode="after")
    def _physical(self):
        for wheel in ("rear", "front"):
            ixx = getattr(self, f"{wheel}_wheel_Ixx_kgm2")
            iyy = getattr(self, f"{wheel}_wheel_Iyy_kgm2")
            m = getattr(self, f"{wheel}_wheel_mass_kg")
            r = getattr(self, f"{wheel}_wheel_radius_m")
            if iyy > 2.0 * ixx * (1.0 + _REL_TOL):
                raise ValueError(
                    f"{wheel}_wheel_Iyy_kgm2 ({iyy:.6g}) exceeds 2 * {wheel}_wheel_Ixx_kgm2 ({2 * ixx:.6g}): "
                    f"an axisymmetric wheel (Izz = Ixx) violates the triangle inequality unless "
                    f"Iyy <= Ixx + Izz = 2 Ixx (equality for a thin disc or ring)")
            if iyy > m * r * r * (1.0 + _REL_TOL):
                raise ValueError(
                    f"{wheel}_wheel_Iyy_kgm2 ({iyy:.6g}) exceeds {wheel}_wheel_mass_kg * {wheel}_wheel_radius_m^2 "
                    f"({m * r * r:.6g}): no wheel with its mass inside its rolling radius has that polar moment")
        check_inertia_tensor("rear_body_Ixx_kgm2/rear_body_Iyy_kgm2/rear_body_Izz_kgm2/rear_body_Ixz_kgm2",
                             self.rear_body_Ixx_kgm2, self.rear_body_Iyy_kgm2, self.rear_body_Izz_kgm2,
                             self.rear_body_Ixz_kgm2)
        check_inertia_tensor("front_frame_Ixx_kgm2/front_frame_Iyy_kgm2/front_frame_Izz_kgm2/front_frame_Ixz_kgm2",
                             self.front_frame_Ixx_kgm2, self.front_frame_Iyy_kgm2, self.front_frame_Izz_kgm2,
                             self.front_frame_Ixz_kgm2)
        return self


__all__ = ["Meijaard2007Parameters"]
