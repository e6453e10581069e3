"""The model interface shared by every vehicle model.

A model is immutable: built from a parameter set plus a tuple of effects.
Linear models are written as a *descriptor* system in the forward speed V::

    E(V) x' = A(V) x + B(V) u,        x = (q, q', z)

with q the generalised coordinates (``all_dof_names``: the model's own plus any
added by effects), q' their rates and z any first-order states (tyre lag, added
by effects). For a purely second-order
model ``E = blkdiag(I, M)``, ``A = [[0, I], [-K, -C]]``, ``B = [[0], [F]]`` for
``M q'' + C q' + K q = F u``. Everything is batched over speed: arrays carry a
leading speed axis, and the explicit state matrices come from one batched
``numpy.linalg.solve`` call.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Callable, ClassVar, Mapping, Sequence

import numpy as np

from ..params.base import ParameterSet


class SpeedError(ValueError):
    """A forward speed outside the range where a model is defined."""


@dataclass(frozen=True)
class LinearSystem:
    """A linearised model at one forward speed.

    Attributes
    ----------
    speed_mps : forward speed [m/s].
    state_names, state_units : names and units of the state vector x.
    input_names, input_units : names and units of u (the steering torque [N m]).
    A : (n, n) state matrix [1/s], ``x' = A x + B u``.
    B : (n, m) input matrix.
    M, C, K : (d, d) mass, damping and stiffness matrices of the second-order
        part ``M q'' + C q' + K q = F u`` when the system is purely second order
        (None when first-order states were added).
    F : (d, m) input matrix of the second-order form.
    dof_names : names of q.
    """

    speed_mps: float
    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    input_names: tuple[str, ...]
    input_units: tuple[str, ...]
    A: np.ndarray
    B: np.ndarray
    dof_names: tuple[str, ...]
    M: np.ndarray | None = None
    C: np.ndarray | None = None
    K: np.ndarray | None = None
    F: np.ndarray | None = None

    def state_index(self, name: str) -> int:
        """Index of a state by name (KeyError naming it otherwise)."""
        try:
            return self.state_names.index(name)
        except ValueError:
            raise KeyError(f"unknown state {name!r}; states are {self.state_names}") from None


@dataclass(frozen=True)
class ModeFeatures:
    """Shape features of one tracked mode, averaged over the labelling reference grid.

    Passed to :meth:`Model.label_modes` by :func:`ttw_core.stability.eigen_sweep`.

    Attributes
    ----------
    eigenvalues : (r,) complex, the mode's representative eigenvalue at each reference
        speed (Im >= 0).
    speeds_mps : (r,) the reference speeds [m/s].
    oscillatory : complex at more than 20 % of the reference speeds.
    oscillatory_at_top : complex at the highest reference speed.
    zero : |lambda| ~ 0 at every reference speed (a neutral coordinate).
    shares : coordinate or added-state name -> mean share |x_i| / sum_k |x_k| over the
        coordinates q (and added first-order states) of the eigenvector.
    """

    eigenvalues: np.ndarray
    speeds_mps: np.ndarray
    oscillatory: bool
    oscillatory_at_top: bool
    zero: bool
    shares: Mapping[str, float]

    @property
    def dominant(self) -> str:
        """The coordinate with the largest share."""
        return max(self.shares, key=self.shares.get)


@dataclass(frozen=True)
class NonlinearSystem:
    """A nonlinear right-hand side ``x' = f(t, x, u)`` at constant forward speed.

    ``state_names`` share their names with the linear model's states wherever the
    state is the same physical quantity, so linear and nonlinear results compare
    by name. ``rhs(t, x, u)`` takes x of shape (n,) and u of shape (m,).
    ``outputs(x)`` returns a dict of named physical outputs for states x of
    shape (n, k).
    """

    speed_mps: float
    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    input_names: tuple[str, ...]
    rhs: Callable[[float, np.ndarray, np.ndarray], np.ndarray]
    outputs: Callable[[np.ndarray], dict[str, np.ndarray]]
    jacobian: Callable[[float, np.ndarray, np.ndarray], np.ndarray] | None = None
    initial_state: np.ndarray | None = None


def rate_name(dof: str) -> str:
    """Name of the rate state of a coordinate: ``'phi' -> 'phi_dot'``."""
    return f"{dof}_dot"


def rate_unit(unit: str) -> str:
    return f"{unit}/s"


def as_speed_array(speeds_mps: Any, *, name: str = "speeds_mps") -> np.ndarray:
    """Validate speeds: finite, 1-D, non-empty. Returns a float array."""
    v = np.atleast_1d(np.asarray(speeds_mps, dtype=float))
    if v.ndim != 1 or v.size == 0:
        raise SpeedError(f"{name}: expected a non-empty 1-D sequence of speeds, got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        bad = int(np.flatnonzero(~np.isfinite(v))[0])
        raise SpeedError(f"{name}[{bad}] is not finite ({v[bad]})")
    return v


class Model(ABC):
    """Base class of every vehicle model.

    Subclasses set the class attributes and implement :meth:`second_order`
    (batched M, C, K, F of the base model). Effects (``ttw_core.effects``)
    declare *contributions* (:mod:`ttw_core.effects.contributions`); the model
    assembles them in :meth:`_second_order_with_effects` / :meth:`_descriptor`
    (linear path) and :meth:`nonlinear_system`. This base class assembles
    relative steer springs and dampers (:class:`~ttw_core.effects.contributions.SteerImpedance`)
    on the steer coordinate; models override the hooks for anything else.
    The assembled model does not depend on the order of the effects.
    """

    name: ClassVar[str]
    description: ClassVar[str]
    parameter_class: ClassVar[type[ParameterSet]]
    dof_names: ClassVar[tuple[str, ...]]
    dof_units: ClassVar[tuple[str, ...]]
    input_names: ClassVar[tuple[str, ...]] = ("steer_torque",)
    input_units: ClassVar[tuple[str, ...]] = ("N m",)
    #: Which dof is the steer angle and which the roll angle (for labels and outputs).
    steer_dof: ClassVar[str] = "delta"
    roll_dof: ClassVar[str] = "phi"

    def __init__(self, params: ParameterSet | None = None, effects: Sequence[Any] = ()):
        if params is None:
            params = self.parameter_class()
        if not isinstance(params, self.parameter_class):
            raise TypeError(f"{self.name}: parameters must be {self.parameter_class.__name__}, got {type(params).__name__}")
        self._params = params
        if isinstance(effects, (str, bytes, dict)) or not hasattr(effects, "__iter__"):
            raise TypeError(f"{self.name}: effects must be a sequence of effects, got {type(effects).__name__}")
        self._effects = tuple(effects)
        names = [getattr(e, "name", None) for e in self._effects]
        for e, n in zip(self._effects, names):
            if not isinstance(n, str) or not callable(getattr(e, "contributions", None)):
                raise TypeError(f"{self.name}: effects must be ttw_core.effects.Effect instances, got {e!r}")
            applies = tuple(getattr(e, "applies_to", ()))
            if self.name not in applies:
                raise ValueError(f"effect {n!r} does not apply to model {self.name!r} (it applies to {list(applies)})")
        if len(set(names)) != len(names):
            raise ValueError(f"{self.name}: effect names must be unique, got {names}")
        contributions = []
        for e in self._effects:
            for c in e.contributions():
                if not isinstance(c, self.supported_contributions()):
                    raise ValueError(f"effect {e.name!r}: model {self.name!r} cannot assemble a "
                                     f"{type(c).__name__} contribution")
                contributions.append(c)
        self._contributions = tuple(contributions)
        self._check_contributions()

    @classmethod
    def supported_contributions(cls) -> tuple[type, ...]:
        """Contribution types (:mod:`ttw_core.effects.contributions`) this model assembles."""
        from ..effects.contributions import GeneralizedForce, SteerImpedance
        return (SteerImpedance, GeneralizedForce)

    def _check_contributions(self) -> None:
        for c in self._contributions:
            if getattr(c, "inertia_kgm2", 0.0):
                raise ValueError(f"model {self.name!r} cannot assemble a steer-axis inertia contribution")

    def contributions(self, path: str = "linear") -> tuple[Any, ...]:
        """The effects' contributions acting in ``path`` (``'linear'`` or ``'nonlinear'``)."""
        return tuple(c for c in self._contributions if getattr(c, "path", "both") in ("both", path))

    # -- identity -----------------------------------------------------------------
    @property
    def params(self) -> ParameterSet:
        return self._params

    @property
    def effects(self) -> tuple[Any, ...]:
        return self._effects

    def with_params(self, params: ParameterSet) -> "Model":
        """A new model of the same kind with other parameters (models are immutable)."""
        return type(self)(params, self._effects)

    def with_effects(self, effects: Sequence[Any]) -> "Model":
        return type(self)(self._params, tuple(effects))

    def __repr__(self) -> str:
        eff = ", ".join(e.name for e in self._effects)
        return f"{type(self).__name__}(name={self.name!r}, effects=[{eff}])"

    # -- states -------------------------------------------------------------------
    @property
    def extra_state_names(self) -> tuple[str, ...]:
        """First-order states added by effects (after q and q')."""
        return ()

    @property
    def extra_state_units(self) -> tuple[str, ...]:
        return ()

    @property
    def all_dof_names(self) -> tuple[str, ...]:
        """Generalised coordinates including any added by effects."""
        return tuple(self.dof_names)

    @property
    def all_dof_units(self) -> tuple[str, ...]:
        return tuple(self.dof_units)

    @property
    def state_names(self) -> tuple[str, ...]:
        q = self.all_dof_names
        return q + tuple(rate_name(n) for n in q) + self.extra_state_names

    @property
    def state_units(self) -> tuple[str, ...]:
        u = self.all_dof_units
        return u + tuple(rate_unit(x) for x in u) + self.extra_state_units

    # -- speed range --------------------------------------------------------------
    #: Whether V = 0 itself is inside the model's range when min_speed_mps() is 0.
    zero_speed_allowed: ClassVar[bool] = True

    def min_speed_mps(self) -> float:
        """Lowest speed at which the linear model is defined (exclusive) [m/s]."""
        return 0.0

    def check_speeds(self, speeds_mps: Any, *, name: str = "speeds_mps") -> np.ndarray:
        """Validated speed array; raises :class:`SpeedError` naming the argument."""
        v = as_speed_array(speeds_mps, name=name)
        vmin = self.min_speed_mps()
        strict = vmin > 0 or not self.zero_speed_allowed
        bad = np.flatnonzero(v <= vmin) if strict else np.flatnonzero(v < vmin)
        if bad.size:
            i = int(bad[0])
            raise SpeedError(f"{name}[{i}] = {v[i]:.6g} m/s is outside the range of {self.name} "
                             f"(speed must be > {vmin:.6g} m/s){self._speed_hint()}")
        return v

    def _speed_hint(self) -> str:
        return ""

    # -- linear model -------------------------------------------------------------
    @abstractmethod
    def second_order(self, speeds_mps: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Batched M, C, K (each (s, d, d)) and F ((s, d, m)) of the base model (no effects)."""

    def second_order_with_effects(self, speeds_mps: Any):
        """Batched (M, C, K, F) including the effects, or None when effects add first-order states."""
        v = self.check_speeds(speeds_mps)
        return self._second_order_with_effects(v)

    def _second_order_with_effects(self, v: np.ndarray):
        M, C, K, F = self.second_order(v)
        imp = [c for c in self.contributions("linear") if type(c).__name__ == "SteerImpedance"]
        if imp:
            C, K = C.copy(), K.copy()
            k = self.dof_names.index(self.steer_dof)
            for c in imp:
                if c.damping_override_Nms_per_rad is not None:
                    C[:, k, k] = c.damping_override_Nms_per_rad
            for c in imp:
                K[:, k, k] += c.stiffness_Nm_per_rad
                C[:, k, k] += c.damping_Nms_per_rad + c.damping_per_speed_Nms_per_rad_per_mps * v
        return M, C, K, F

    def descriptor(self, speeds_mps: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Batched descriptor matrices (E, A, B) including every effect."""
        v = self.check_speeds(speeds_mps)
        return self._descriptor(v)

    def _descriptor(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return second_order_to_descriptor(*self._second_order_with_effects(v))

    def label_modes(self, features: Sequence[ModeFeatures]) -> list[str | None] | None:
        """Model-specific mode labels, one per entry of ``features`` (None: left to the generic rule).

        :func:`ttw_core.stability.eigen_sweep` asks the model first and labels the rest by
        its generic shape rule (weave, wobble, capsize, castor, ...). The default defers
        everything to the generic rule.
        """
        return None

    def state_matrices(self, speeds_mps: Any) -> tuple[np.ndarray, np.ndarray]:
        """Batched explicit state matrices A (s, n, n) and B (s, n, m): ``x' = A x + B u``."""
        v = self.check_speeds(speeds_mps)
        so = self._second_order_with_effects(v)
        if so is not None:
            return second_order_to_state(*so)
        E, A, B = self._descriptor(v)
        sol = np.linalg.solve(E, np.concatenate([A, B], axis=2))
        n = A.shape[2]
        return sol[:, :, :n], sol[:, :, n:]

    def linearize(self, speed_mps: float) -> LinearSystem:
        """The linear system at one speed [m/s] (M, C, K, F set when it is purely second order)."""
        v = self.check_speeds([speed_mps], name="speed_mps")
        A, B = self.state_matrices(v)
        so = self._second_order_with_effects(v)
        M = C = K = F = None
        if so is not None:
            M, C, K, F = (np.array(x[0]) for x in so)
        return LinearSystem(float(v[0]), self.state_names, self.state_units, self.input_names,
                            self.input_units, A[0], B[0], self.all_dof_names, M, C, K, F)

    # -- outputs ------------------------------------------------------------------
    def output_matrix(self, speed_mps: float) -> tuple[tuple[str, ...], tuple[str, ...], np.ndarray]:
        """Named physical outputs as linear functions of the state: ``y = Cy x``.

        Always includes ``steer_angle`` [rad] and ``roll_angle`` [rad]; models add
        ``yaw_rate`` [rad/s], ``lateral_velocity`` [m/s], ``tilt_lever_angle`` [rad]
        where they define them. Returns (names, units, Cy of shape (k, n)).
        """
        names = self.state_names
        rows, out_names, out_units = [], [], []

        def unit_row(state: str) -> np.ndarray:
            r = np.zeros(len(names))
            r[names.index(state)] = 1.0
            return r

        rows.append(unit_row(self.steer_dof)); out_names.append("steer_angle"); out_units.append("rad")
        rows.append(unit_row(self.roll_dof)); out_names.append("roll_angle"); out_units.append("rad")
        for extra_name, extra_unit, row in self._extra_outputs(float(speed_mps)):
            rows.append(row); out_names.append(extra_name); out_units.append(extra_unit)
        return tuple(out_names), tuple(out_units), np.vstack(rows)

    def _extra_outputs(self, speed_mps: float) -> list[tuple[str, str, np.ndarray]]:
        return []

    # -- nonlinear model ----------------------------------------------------------
    def nonlinear_system(self, speed_mps: float) -> NonlinearSystem:
        """Nonlinear right-hand side at constant speed (models that have one)."""
        raise NotImplementedError(f"model {self.name!r} has no nonlinear formulation; use the linear path")

    @property
    def has_nonlinear(self) -> bool:
        return type(self).nonlinear_system is not Model.nonlinear_system


def second_order_to_state(M: np.ndarray, C: np.ndarray, K: np.ndarray, F: np.ndarray):
    """Explicit (A, B) of ``M q'' + C q' + K q = F u`` with x = (q, q'), batched (one solve)."""
    s, d, _ = M.shape
    m = F.shape[2]
    sol = np.linalg.solve(M, np.concatenate([-K, -C, F], axis=2))
    A = np.zeros((s, 2 * d, 2 * d))
    A[:, :d, d:] = np.eye(d)
    A[:, d:, :] = sol[:, :, : 2 * d]
    B = np.zeros((s, 2 * d, m))
    B[:, d:, :] = sol[:, :, 2 * d:]
    return A, B


def second_order_to_descriptor(M: np.ndarray, C: np.ndarray, K: np.ndarray, F: np.ndarray):
    """(E, A, B) of ``M q'' + C q' + K q = F u`` with x = (q, q'), batched."""
    s, d, _ = M.shape
    m = F.shape[2]
    eye = np.broadcast_to(np.eye(d), (s, d, d))
    E = np.zeros((s, 2 * d, 2 * d))
    E[:, :d, :d] = eye
    E[:, d:, d:] = M
    A = np.zeros((s, 2 * d, 2 * d))
    A[:, :d, d:] = eye
    A[:, d:, :d] = -K
    A[:, d:, d:] = -C
    B = np.zeros((s, 2 * d, m))
    B[:, d:, :] = F
    return E, A, B
