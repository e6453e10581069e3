"""The result of a time-history simulation."""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np


def _frozen_array(a: Any) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.flags.writeable:
        arr = arr.view()
    arr.flags.writeable = False
    return arr


def format_limit(x: float) -> str:
    """``1.0 -> '1.0'``, ``1.0471975 -> '1.047'``."""
    return np.format_float_positional(float(x), precision=4, trim="0")


def capsize_reason(time_s: float, roll_limit_rad: float) -> str:
    """``'capsized at t = 3.20 s (|roll| > 1.0 rad)'``."""
    return f"capsized at t = {time_s:.2f} s (|roll| > {format_limit(roll_limit_rad)} rad)"


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Time histories of one simulated track test (Amati 2011 Sect. 4, Figs 11-12).

    Every array is read-only and has the shape (K,) of ``time_s``, where K is the
    number of samples on the grid or fewer when the run was stopped early
    (``terminated``). SI units, radians.

    Attributes
    ----------
    model_name : registry name of the model; ``effects`` the names of its effects.
    method : ``'linear'`` or ``'nonlinear'``; ``hold`` ``'zoh'`` or ``'foh'``.
    speed_mps : forward speed [m/s]; ``sample_rate_hz`` [Hz]; ``pre_trigger_s`` [s].
    time_s : sample instants [s]; 0 is the trigger, the record starts at ``-pre_trigger_s``.
    steer_torque_Nm : applied steering torque at the sample instants [N m].
    outputs : name -> array: ``steer_angle`` delta [rad], ``roll_angle`` phi [rad]
        and, where the model defines them, ``tilt_lever_angle`` phi_l [rad],
        ``yaw_rate`` [rad/s], ``lateral_velocity`` [m/s].
    states : name -> array, every model state (the nonlinear path's own state
        vector on that path; names are shared where the quantity is the same).
    units : name -> unit for ``time_s``, ``steer_torque_Nm``, every output and state
        (an output and a state may share a name only if they are the same quantity).
    terminated : True when the run stopped before the end of the record.
    termination_reason : e.g. ``'capsized at t = 3.20 s (|roll| > 1.0 rad)'``; None otherwise.
    termination_time_s : when it stopped [s] (None if it ran to the end).
    """

    model_name: str
    effects: tuple[str, ...]
    method: str
    hold: str
    speed_mps: float
    sample_rate_hz: float
    pre_trigger_s: float
    time_s: np.ndarray
    steer_torque_Nm: np.ndarray
    outputs: Mapping[str, np.ndarray]
    states: Mapping[str, np.ndarray]
    units: Mapping[str, str]
    terminated: bool = False
    termination_reason: str | None = None
    termination_time_s: float | None = None

    def __post_init__(self) -> None:
        k = np.shape(self.time_s)[0]
        object.__setattr__(self, "time_s", _frozen_array(self.time_s))
        object.__setattr__(self, "steer_torque_Nm", _frozen_array(self.steer_torque_Nm))
        for field in ("outputs", "states"):
            arrays = {str(name): _frozen_array(a) for name, a in dict(getattr(self, field)).items()}
            for name, a in arrays.items():
                if a.shape != (k,):
                    raise ValueError(f"SimulationResult.{field}[{name!r}]: shape {a.shape}, expected ({k},)")
            object.__setattr__(self, field, MappingProxyType(arrays))
        if self.steer_torque_Nm.shape != (k,):
            raise ValueError(f"SimulationResult.steer_torque_Nm: shape {self.steer_torque_Nm.shape}, expected ({k},)")
        object.__setattr__(self, "units", MappingProxyType(dict(self.units)))
        object.__setattr__(self, "effects", tuple(self.effects))

    @property
    def n_samples(self) -> int:
        return int(self.time_s.size)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-friendly dict (lists of floats, no NaN: a stopped run is truncated, not padded)."""
        return {
            "model_name": self.model_name,
            "effects": list(self.effects),
            "method": self.method,
            "hold": self.hold,
            "speed_mps": float(self.speed_mps),
            "sample_rate_hz": float(self.sample_rate_hz),
            "pre_trigger_s": float(self.pre_trigger_s),
            "time_s": self.time_s.tolist(),
            "steer_torque_Nm": self.steer_torque_Nm.tolist(),
            "outputs": {k: v.tolist() for k, v in self.outputs.items()},
            "states": {k: v.tolist() for k, v in self.states.items()},
            "units": dict(self.units),
            "terminated": bool(self.terminated),
            "termination_reason": self.termination_reason,
            "termination_time_s": None if self.termination_time_s is None else float(self.termination_time_s),
        }
