"""The 16-DOF multibody model of the TTW tricycle (Amati et al. 2011, Sect. 3.1-3.2, Table 2,
Figs 4-5, Appendix 1).

Freedoms (Table 2; ISO axes x forward, y left, z up; angles in rad, lengths in m):

====================  =====  ==========================================================================
coordinate            Table  meaning
====================  =====  ==========================================================================
(longitudinal)        2      constrained: constant forward speed V (Sect. 3, assumption 3)
``y``                 4      lateral displacement of the rear body's ground point B0 in the yawing
                             frame (its rate is the side-slip velocity, beta_r = y_dot / V)
``z``                 1      rear body vertical motion
``psi``               3      rear body yaw
``theta``             5      rear body pitch (positive nose down)
``phi``               6      rear body roll (positive leaning right)
``front_twist``       7      front body rotation about the longitudinal elastic axis (Table 3)
``front_lateral``     8      front body lateral displacement along the rear body's y (Table 3)
``tilt_lever``        9      tilting lever angle relative to the front body (removed when locked)
``delta``             10     steering column angle (positive steering left); uprights steer
                             ``steering_ratio * delta`` about their king pins
``front_left_z`` ...  11-13  vertical travel of the two front wheels (parallel equal wishbones: the
                             upright translates parallel to the front body) and of the rear wheel
``front_left_spin``   14-16  spin angles of the three wheels relative to steady rolling at V / R0
====================  =====  ==========================================================================

Equations: Kane's method (``tools/derive_ttw16.py`` -> ``_ttw16_generated.py``), tyres and force
elements at run time (:mod:`.ttw16_assembly`). Linearised about straight running with the
analytic derivatives of the generated equations (checked against finite differences of the
nonlinear right-hand side in the tests).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any, ClassVar, Sequence

import numpy as np

from ..params.ttw16 import TTW16Parameters
from .base import Model, ModeFeatures, NonlinearSystem
from .ttw16_assembly import Elements, MultibodySystem, TyreSet

@dataclass(frozen=True)
class SplitNonlinearSystem(NonlinearSystem):
    """A :class:`NonlinearSystem` with its exact linearisation ``linear_split = (A, B)`` at the
    operating point (x = 0, u = 0): ``rhs(t, x, u) = A x + B u + O(|x, u|^2)``."""

    linear_split: tuple[np.ndarray, np.ndarray] | None = None


DOFS = ("y", "z", "psi", "theta", "phi", "front_twist", "front_lateral", "tilt_lever", "delta",
        "front_left_z", "front_right_z", "rear_z", "front_left_spin", "front_right_spin", "rear_spin")
UNITS = ("m", "m", "rad", "rad", "rad", "rad", "m", "rad", "rad", "m", "m", "m", "rad", "rad", "rad")
LAG_STATES = ("front_left_slip_lagged", "front_right_slip_lagged", "rear_slip_lagged")
_I = {n: i for i, n in enumerate(DOFS)}


def generated_parameters(p: TTW16Parameters) -> dict[str, float]:
    """The symbols of the generated equations from a parameter set (SI; x from G, z up)."""
    lay = p.layout()
    a, b = p.front_axle_to_cg_m, p.rear_axle_to_cg_m
    fx, fy, fz = p.front_body_inertia_kgm2
    return dict(
        g=p.gravity_mps2, m_r=lay["m_r"], x_r=lay["x_r"], z_r=lay["z_r"], Irxx=lay["Irxx"], Iryy=lay["Iryy"],
        Irzz=lay["Irzz"], Irxz=lay["Irxz"], x_j=p.elastic_axis_ahead_of_cg_m, z_j=p.elastic_axis_height_m,
        x_f=a + p.front_body_cg_ahead_of_axle_m, z_f=p.front_body_cg_height_m, m_f=p.front_body_mass_kg,
        Ifxx=fx, Ifyy=fy, Ifzz=fz, Ifxz=0.0, eta=p.castor_angle_rad, lam=p.kingpin_angle_rad,
        rho_link=p.steering_ratio, x_c=a - p.steering_line_behind_axle_m, z_c=p.steering_line_height_m,
        m_c=p.steering_line_mass_kg, Jc_t=0.0, J_col=p.steering_line_inertia_kgm2, x_l=a,
        z_l=p.tilt_lever_height_m, m_l=1.0, J_l=p.tilt_lever_inertia_kgm2, Jl_t=0.0, x_a=a,
        trail=p.castor_trail_m, half_track=p.half_track_m, kp_offset=p.kingpin_offset_m,
        R01=p.front_rolling_radius_m, m_u=p.upright_mass_kg, Iu=p.upright_inertia_kgm2,
        m_w1=p.front_wheel_mass_kg, It1=p.front_wheel_transverse_inertia_kgm2, Ip1=p.front_wheel_polar_inertia_kgm2,
        rt1=p.front_crown_radius_m, x_b=-b, R02=p.rear_rolling_radius_m, m_a3=p.rear_arm_mass_kg,
        m_w3=p.rear_wheel_mass_kg, It3=p.rear_wheel_transverse_inertia_kgm2, Ip3=p.rear_wheel_polar_inertia_kgm2,
        rt3=p.rear_crown_radius_m)


def build_system(p: TTW16Parameters) -> MultibodySystem:
    """The TTW assembly with its tyres and force elements (Tables 1, 3; Sect. 2)."""
    Ff, Fr = p.static_axle_loads_N()
    g = p.gravity_mps2
    one = np.ones(3)
    tyres = TyreSet(
        Fz0_N=np.array([Ff / 2, Ff / 2, Fr]),
        radial_stiffness_N_per_m=np.array([p.front_tyre_radial_stiffness_N_per_m] * 2 + [p.rear_tyre_radial_stiffness_N_per_m]),
        radial_damping_Ns_per_m=np.array([p.front_tyre_radial_damping_Ns_per_m] * 2 + [p.rear_tyre_radial_damping_Ns_per_m]),
        crown_radius_m=np.array([p.front_crown_radius_m] * 2 + [p.rear_crown_radius_m]),
        c_alpha_per_load=p.cornering_stiffness_per_load * one, c_gamma_per_load=p.camber_stiffness_per_load * one,
        c_mz_per_load_m=p.aligning_stiffness_per_load_m * one, c_kappa_per_load=p.longitudinal_slip_stiffness_per_load * one,
        relaxation_length_m=p.relaxation_length_m * one, shape=p.tyre_shape)
    n = len(DOFS)
    Q0 = np.zeros(n); Kq = np.zeros((n, n)); Cu = np.zeros((n, n))
    inputs = ["steer_torque"] + (["tilt_lever_command"] if p.tilt_lever_mode == "actuated" else [])
    Bu = np.zeros((n, len(inputs)))
    ch = p.chassis
    i = _I
    Kq[i["front_twist"], i["front_twist"]] = -ch.torsional_stiffness_Nm_per_rad
    Cu[i["front_twist"], i["front_twist"]] = -ch.torsional_damping_Nms_per_rad
    Kq[i["front_lateral"], i["front_lateral"]] = -ch.lateral_stiffness_N_per_m
    Cu[i["front_lateral"], i["front_lateral"]] = -ch.lateral_damping_Ns_per_m
    Cu[i["delta"], i["delta"]] = -p.steer_damping_Nms_per_rad
    Bu[i["delta"], 0] = 1.0
    # front shock absorbers between the upper wishbones and the lever end: deflection at the wheel
    # e_left = z_left + l phi_l, e_right = z_right - l phi_l (no deflection in free roll, Sect. 2)
    ell = p.lever_arm_m
    k, c = p.front_suspension_stiffness_N_per_m, p.front_suspension_damping_Ns_per_m
    F0 = Ff / 2 - (p.upright_mass_kg + p.front_wheel_mass_kg) * g
    for zi, sgn in (("front_left_z", 1.0), ("front_right_z", -1.0)):
        d = np.zeros(n); d[i[zi]] = 1.0; d[i["tilt_lever"]] = sgn * ell      # d e / d q
        Kq -= k * np.outer(d, d); Cu -= c * np.outer(d, d); Q0 -= F0 * d
    kr, cr = p.rear_suspension_stiffness_N_per_m, p.rear_suspension_damping_Ns_per_m
    Kq[i["rear_z"], i["rear_z"]] -= kr; Cu[i["rear_z"], i["rear_z"]] -= cr
    Q0[i["rear_z"]] -= Fr - (p.rear_arm_mass_kg + p.rear_wheel_mass_kg) * g
    if p.tilt_lever_mode == "actuated":
        Kq[i["tilt_lever"], i["tilt_lever"]] -= p.tilt_actuator_stiffness_Nm_per_rad
        Cu[i["tilt_lever"], i["tilt_lever"]] -= p.tilt_actuator_damping_Nms_per_rad
        Bu[i["tilt_lever"], 1] = p.tilt_actuator_stiffness_Nm_per_rad
    keep = np.array([j for j, name in enumerate(DOFS) if not (name == "tilt_lever" and p.tilt_lever_mode == "locked")])
    return MultibodySystem("ttw", generated_parameters(p), tyres, Elements(Q0, Kq, Cu, Bu), keep,
                           np.array([p.front_rolling_radius_m] * 2 + [p.rear_rolling_radius_m]))


class TTWMultibody(Model):
    """The TTW as Amati et al. (2011) model it: 16 freedoms, three tyres, compliant frame.

    States: the coordinates (:data:`DOFS`, without ``tilt_lever`` when it is locked), their
    rates and the three lagged tyre slips. Inputs: ``steer_torque`` [N m] at the column, and
    ``tilt_lever_command`` [rad] when the lever is actuated.

    Examples
    --------
    >>> from ttw_core.params.presets import get_preset
    >>> model = TTWMultibody(get_preset("ttw16_ct29").params)
    >>> A, B = model.state_matrices([65 / 3.6])
    >>> A.shape, model.state_names[8]
    ((1, 33, 33), 'delta')
    """

    name: ClassVar[str] = "ttw_multibody"
    description: ClassVar[str] = (
        "16-DOF multibody model of the TTW tilting tricycle (Amati et al. 2011, Sect. 3.1-3.2, Table 2): rear "
        "body, compliant front-rear joint (Table 3), tilting lever (free, locked or actuated), steering column "
        "with king-pin uprights, three suspended wheels with spin, Magic-Formula tyres with radial "
        "spring-dampers, first-order relaxation and contact-point migration; constant forward speed.")
    parameter_class: ClassVar[type] = TTW16Parameters
    dof_names: ClassVar[tuple[str, ...]] = DOFS
    dof_units: ClassVar[tuple[str, ...]] = UNITS
    zero_speed_allowed: ClassVar[bool] = False

    @classmethod
    def supported_contributions(cls) -> tuple[type, ...]:
        return ()

    def _check_contributions(self) -> None:
        return None

    @cached_property
    def system(self) -> MultibodySystem:
        return build_system(self.params)

    def __init__(self, params: TTW16Parameters | None = None, effects: Sequence[Any] = ()):
        super().__init__(params, effects)
        if self.params.tilt_lever_mode == "actuated":     # the lever command joins the steering torque
            self.input_names = ("steer_torque", "tilt_lever_command")
            self.input_units = ("N m", "rad")

    @property
    def all_dof_names(self) -> tuple[str, ...]:
        return tuple(DOFS[j] for j in self.system.keep)

    @property
    def all_dof_units(self) -> tuple[str, ...]:
        return tuple(UNITS[j] for j in self.system.keep)

    @property
    def extra_state_names(self) -> tuple[str, ...]:
        return tuple(LAG_STATES[j] for j in self.system.lagged)

    @property
    def extra_state_units(self) -> tuple[str, ...]:
        return ("rad",) * self.system.lagged.size

    # -- linear model -----------------------------------------------------------------------------
    def second_order(self, speeds_mps: np.ndarray):
        """Not available: the tyre lag states make the model first order (use :meth:`state_matrices`)."""
        raise NotImplementedError("ttw_multibody carries tyre lag states; use state_matrices()")

    def _second_order_with_effects(self, v: np.ndarray):
        return None

    def state_matrices(self, speeds_mps: Any) -> tuple[np.ndarray, np.ndarray]:
        """Batched A (s, n, n) [1/s] and B (s, n, m) about straight running at each speed [m/s]."""
        v = self.check_speeds(speeds_mps)
        return self.system.state_matrices(v)

    def _descriptor(self, v: np.ndarray):
        A, B = self.system.state_matrices(v)
        E = np.broadcast_to(np.eye(A.shape[1]), A.shape).copy()
        return E, A, B

    # -- outputs ------------------------------------------------------------------------------------
    def _extra_outputs(self, speed_mps: float):
        names = self.state_names
        out = []
        for out_name, state, unit in (("tilt_lever_angle", "tilt_lever", "rad"), ("yaw_rate", "psi_dot", "rad/s"),
                                      ("lateral_velocity", "y_dot", "m/s")):
            row = np.zeros(len(names))
            if state in names:
                row[names.index(state)] = 1.0
            out.append((out_name, unit, row))
        return out

    # -- nonlinear model --------------------------------------------------------------------------------
    def nonlinear_system(self, speed_mps: float, *, saturating: bool = True) -> NonlinearSystem:
        """Full nonlinear kinematics, Magic-Formula tyres, radial tyre springs, lag states, at speed V.

        ``jacobian`` is the analytic linearisation at straight running (constant), which implicit
        integrators use for their Newton iterations; it is exact at small amplitude. The same
        linearisation is ``linear_split``, with which :func:`ttw_core.simulation.nonlinear.simulate_split`
        integrates the stiff linear part exactly and the nonlinear remainder on a coarse step.
        """
        V = float(self.check_speeds([speed_mps], name="speed_mps")[0])
        sysm = self.system
        rhs0 = sysm.rhs_factory(V, saturating)
        A, B = sysm.state_matrices(np.array([V]))
        J = A[0]
        names = self.state_names
        idx = {n: names.index(n) for n in ("delta", "phi", "psi_dot", "y_dot")}
        i_lever = names.index("tilt_lever") if "tilt_lever" in names else None

        def outputs(xs: np.ndarray) -> dict[str, np.ndarray]:
            xs = np.asarray(xs)
            lever = xs[i_lever] if i_lever is not None else np.zeros_like(xs[0])
            return {"steer_angle": xs[idx["delta"]], "roll_angle": xs[idx["phi"]], "tilt_lever_angle": lever,
                    "yaw_rate": xs[idx["psi_dot"]], "lateral_velocity": xs[idx["y_dot"]]}

        return SplitNonlinearSystem(V, names, self.state_units, self.input_names, rhs0, outputs,
                                    jacobian=lambda t, x, u: J, initial_state=np.zeros(len(names)),
                                    linear_split=(J, B[0]))

    # -- labels ---------------------------------------------------------------------------------------
    def label_modes(self, features: Sequence[ModeFeatures]) -> list[str | None]:
        from .ttw16_labels import label_modes
        return label_modes(self, features)


def static_equilibrium(model: TTWMultibody, *, with_preloads: bool = False, speed_mps: float = 10.0):
    """Straight-running vertical equilibrium from the nonlinear equations (Newton, scipy ``root``).

    With ``with_preloads=False`` the spring preloads and static tyre deflections that the model
    derives from the lever rule are removed first, so the equations alone must find where the
    vehicle settles and how its weight is shared. Returns ``(coordinates dict [m, rad],
    tyre vertical loads (front left, front right, rear) [N])``.
    """
    import dataclasses

    from scipy.optimize import root

    from . import _ttw16_generated as gen

    sysm = model.system
    if not with_preloads:
        sysm = dataclasses.replace(sysm, elements=dataclasses.replace(sysm.elements, Q0=np.zeros_like(sysm.elements.Q0)),
                                   tyres=dataclasses.replace(sysm.tyres, Fz0_N=np.zeros(3)))
    V = float(speed_mps)
    rhs = sysm.rhs_factory(V, saturating=False)
    names = model.all_dof_names
    vert = [names.index(n) for n in ("z", "theta", "front_left_z", "front_right_z", "rear_z", "tilt_lever") if n in names]
    nk, nl = sysm.keep.size, sysm.lagged.size

    def state(qv):
        x = np.zeros(2 * nk + nl)
        x[vert] = qv
        return x

    # starting point (not the answer): tyres and springs deflected by the lever-rule loads
    guess = np.zeros(len(vert))
    if not with_preloads:
        p = model.params
        Ff, Fr = p.static_axle_loads_N()
        g = p.gravity_mps2
        sf = (Ff / 2 - (p.upright_mass_kg + p.front_wheel_mass_kg) * g) / p.front_suspension_stiffness_N_per_m
        sr = (Fr - (p.rear_arm_mass_kg + p.rear_wheel_mass_kg) * g) / p.rear_suspension_stiffness_N_per_m
        front = Ff / 2 / p.front_tyre_radial_stiffness_N_per_m + sf
        rear = Fr / p.rear_tyre_radial_stiffness_N_per_m + sr
        xa, xb = p.front_axle_to_cg_m, -p.rear_axle_to_cg_m
        theta = (front - rear) / (xa - xb)            # front height z - xa theta = -front
        z = -front + xa * theta
        start = {"z": z, "theta": theta, "front_left_z": sf, "front_right_z": sf, "rear_z": sr}
        guess = np.array([start.get(names[j], 0.0) for j in vert])
    def residual(qv):
        return rhs(0.0, state(qv), np.zeros(len(model.input_names)))[nk:2 * nk][vert]

    sol = root(residual, guess, tol=1e-12)
    worst = float(np.max(np.abs(residual(sol.x))))
    if worst > 1e-8:                                 # accelerations [m/s^2, rad/s^2]
        raise RuntimeError(f"static equilibrium not found ({sol.message}; residual {worst:.3g})")
    q_all, du, _ = sysm.full_vectors(state(sol.x), V)
    kin = gen.ttw_tyre_kinematics(q_all[1:1 + sysm.nq], sysm.u0(V) + du, sysm.pvec(V))[:, 0]
    L, _ = sysm.tyre_loads(kin, np.zeros(3), V, saturating=False)
    return {names[j]: float(sol.x[i]) for i, j in enumerate(vert)}, L[2::4].copy()
