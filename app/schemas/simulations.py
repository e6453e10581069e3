"""Time histories of the steering-impulse track test (Amati 2011 Sect. 4)."""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, model_validator

from .analyses import SpeedKmh, VehicleSpec
from .common import RequestModel

Seconds = Annotated[float, Field(ge=-600, le=600)]
#: Hard cap on a sampled torque series at parse time.
MAX_TORQUE_SAMPLES = 200_000


class HalfSineTorque(RequestModel):
    """``peak sin(pi (t - start) / duration)`` on ``[start, start + duration]``."""

    type: Literal["half_sine"]
    peak_Nm: Annotated[float, Field(ge=-1e4, le=1e4, description="Peak steering torque [N m], positive steers left")]
    duration_s: Annotated[float, Field(gt=0, le=60, description="Pulse length [s]")]
    start_s: Seconds = Field(0.0, description="Start on the record's time axis [s] (0 = trigger)")


class RectangularTorque(RequestModel):
    """``peak`` on ``[start, start + duration)``."""

    type: Literal["rectangular"]
    peak_Nm: Annotated[float, Field(ge=-1e4, le=1e4)]
    duration_s: Annotated[float, Field(gt=0, le=60)]
    start_s: Seconds = 0.0


class SampledTorqueIn(RequestModel):
    """A torque series, linearly interpolated, zero outside it."""

    type: Literal["sampled"]
    time_s: list[Annotated[float, Field(ge=-600, le=600)]] = Field(min_length=2, max_length=MAX_TORQUE_SAMPLES,
                                                                   description="Strictly increasing [s]")
    torque_Nm: list[Annotated[float, Field(ge=-1e4, le=1e4)]] = Field(min_length=2, max_length=MAX_TORQUE_SAMPLES)

    @model_validator(mode="after")
    def _same_length(self):
        if len(self.time_s) != len(self.torque_Nm):
            raise ValueError(f"torque_Nm has {len(self.torque_Nm)} values, time_s has {len(self.time_s)}")
        return self


TorqueIn = Annotated[Union[HalfSineTorque, RectangularTorque, SampledTorqueIn], Field(discriminator="type")]


class SteerImpulseRequest(VehicleSpec):
    speed_kmh: SpeedKmh
    torque: TorqueIn | None = Field(
        default_factory=lambda: HalfSineTorque(type="half_sine", peak_Nm=20.0, duration_s=0.05),
        description="Steering torque; null for a free response from initial_state")
    duration_s: Annotated[float, Field(gt=0, le=600, description="Record length after the trigger [s]")] = 3.0
    sample_rate_hz: Annotated[float, Field(gt=0, le=100_000, description="Sample rate [Hz] (1 kHz in Sect. 4)")] = 1000.0
    pre_trigger_s: Annotated[float, Field(ge=0, le=600, description="Record length before the trigger [s]")] = 0.0
    initial_state: dict[str, Annotated[float, Field(ge=-1e6, le=1e6)]] | None = Field(
        None, description="State at the first sample, by state name (missing states are 0)")
    method: Literal["linear", "nonlinear"] = "linear"
    hold: Literal["foh", "zoh"] = "foh"
    roll_limit_rad: Annotated[float, Field(gt=0, le=100)] | None = Field(1.0, description="Stop when |roll| exceeds it (null: never)")
    include_states: bool = Field(False, description="Also return every state's time history")

    model_config = ConfigDict(json_schema_extra={"examples": [
        {"preset": "ttw_ct29", "speed_kmh": 65,
         "torque": {"type": "half_sine", "peak_Nm": 20, "duration_s": 0.05, "start_s": 0},
         "duration_s": 3.0, "pre_trigger_s": 0.2, "method": "linear"}]})


class SimulationOut(BaseModel):
    model: str
    method: Literal["linear", "nonlinear"]
    hold: Literal["foh", "zoh"]
    speed_kmh: float
    sample_rate_hz: float
    pre_trigger_s: float
    n_samples: int = Field(ge=0)
    time_s: list[float]
    steer_torque_Nm: list[float]
    outputs: dict[str, list[float]] = Field(description="steer_angle, roll_angle [rad], and where defined tilt_lever_angle, yaw_rate, lateral_velocity")
    states: dict[str, list[float]] | None = Field(description="Every state (when include_states)")
    units: dict[str, str]
    terminated: bool
    termination_reason: str | None
    termination_time_s: float | None
    cached: bool

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "model": "sharp71_equivalent", "method": "linear", "hold": "foh", "speed_kmh": 65.0,
        "sample_rate_hz": 1000.0, "pre_trigger_s": 0.0, "n_samples": 3, "time_s": [0.0, 0.001, 0.002],
        "steer_torque_Nm": [0.0, 1.25, 2.49], "outputs": {"steer_angle": [0.0, 1e-6, 4e-6],
                                                         "roll_angle": [0.0, 0.0, 1e-8]},
        "states": None, "units": {"time_s": "s", "steer_angle": "rad"}, "terminated": False,
        "termination_reason": None, "termination_time_s": None, "cached": False}]})
