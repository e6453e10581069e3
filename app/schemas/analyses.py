"""Eigen-analyses over speed: root locus, decay rate, mode shapes (speeds in km/h here)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from .common import MAX_PARAMETER_KEYS, Complex, RequestModel
from .effects import EffectRef

#: A speed at the HTTP edge [km/h].
SpeedKmh = Annotated[float, Field(gt=0, le=1000, description="Forward speed [km/h]")]
#: Hard cap on the length of a speed list at parse time (the configurable cap,
#: ``TTW_MAX_SPEEDS_PER_SWEEP``, is applied by the service and is usually lower).
MAX_LIST_SPEEDS = 100_000


class SpeedRange(RequestModel):
    """``start, start + step, ...`` up to and including ``stop`` (within 1e-9 step)."""

    start: SpeedKmh
    stop: SpeedKmh
    step: Annotated[float, Field(gt=0, le=1000, description="Step [km/h]")]

    model_config = ConfigDict(json_schema_extra={"examples": [{"start": 5, "stop": 120, "step": 5}]})

    @model_validator(mode="after")
    def _ordered(self):
        if self.stop < self.start:
            raise ValueError(f"stop ({self.stop}) must not be below start ({self.start})")
        return self


class VehicleSpec(RequestModel):
    """Which vehicle: ``vehicle_id`` of a stored vehicle, or inline ``model``/``preset``/``parameters``."""

    vehicle_id: int | None = Field(None, ge=1, le=2**63 - 1, description="A stored vehicle (exclusive with model/preset/parameters)")
    model: str | None = Field(None, max_length=64, description="Model name; may be omitted when preset is given")
    preset: str | None = Field(None, max_length=64, description="Preset name")
    parameters: dict[str, Any] | None = Field(None, max_length=MAX_PARAMETER_KEYS,
                                               description="Overrides on top of the preset or the model defaults")
    effects: list[EffectRef] | None = Field(None, max_length=20, description=(
        "Physical effects to enable (GET /api/v1/effects): names, or {name, parameters}"))

    @model_validator(mode="after")
    def _one_source(self):
        inline = (self.model is not None or self.preset is not None or self.parameters is not None
                  or self.effects is not None)
        if self.vehicle_id is not None and inline:
            raise ValueError("give either vehicle_id or model/preset/parameters, not both")
        if self.vehicle_id is None and self.model is None and self.preset is None:
            raise ValueError("give vehicle_id, or model and/or preset")
        return self


class SweepRequest(VehicleSpec):
    speeds_kmh: list[SpeedKmh] | SpeedRange = Field(
        description="Strictly increasing speeds [km/h], or a {start, stop, step} range")

    model_config = ConfigDict(json_schema_extra={"examples": [
        {"preset": "ttw_ct29", "speeds_kmh": {"start": 10, "stop": 120, "step": 5}},
        {"model": "sharp71_equivalent", "preset": "ttw_ct29", "parameters": {"castor_trail_m": 0.046},
         "speeds_kmh": [20, 40, 60, 80]},
    ]})


class ModeShapesRequest(VehicleSpec):
    speed_kmh: SpeedKmh

    model_config = ConfigDict(json_schema_extra={"examples": [{"preset": "ttw_ct29", "speed_kmh": 60}]})


class CriticalSpeedOut(BaseModel):
    label: str
    speed_kmh: float
    frequency_hz: float
    direction: Literal["destabilising", "stabilising"]


class RootLocusMode(BaseModel):
    label: str = Field(description="weave, wobble, capsize, castor, neutral_<state>, ...")
    eigenvalues: list[Complex] = Field(description="Representative root per speed (Im >= 0) [1/s]")
    partner: list[Complex] | None = Field(description="Conjugate, or second real root where the pair has split; null for a real mode")
    frequency_hz: list[float]
    damping_ratio: list[float | None] = Field(description="-Re/|lambda|; null where lambda = 0")


class RootLocusResult(BaseModel):
    model: str
    speeds_kmh: list[float]
    state_names: list[str]
    modes: list[RootLocusMode]
    critical_speeds: list[CriticalSpeedOut]
    quasi_static_trusted: list[bool] = Field(description="False where the quasi-static tyre-lag expansion is not to be trusted")
    cached: bool = Field(description="True when the stored result of an identical request was returned")

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "model": "sharp71_equivalent", "speeds_kmh": [60.0], "state_names": ["y", "psi", "phi", "delta"],
        "modes": [{"label": "weave", "eigenvalues": [{"re": -1.2, "im": 12.5}],
                   "partner": [{"re": -1.2, "im": -12.5}], "frequency_hz": [1.99], "damping_ratio": [0.095]}],
        "critical_speeds": [{"label": "weave", "speed_kmh": 16.9, "frequency_hz": 1.3, "direction": "stabilising"}],
        "quasi_static_trusted": [True], "cached": False}]})


class DecayRateMode(BaseModel):
    label: str
    real_part_per_s: list[float] = Field(description="Re(lambda) per speed [1/s]; > 0 is unstable")


class DecayRateResult(BaseModel):
    model: str
    speeds_kmh: list[float]
    modes: list[DecayRateMode]
    critical_speeds: list[CriticalSpeedOut]
    quasi_static_trusted: list[bool]
    cached: bool

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "model": "sharp71_equivalent", "speeds_kmh": [20.0, 40.0],
        "modes": [{"label": "weave", "real_part_per_s": [-0.4, -1.9]}],
        "critical_speeds": [], "quasi_static_trusted": [True, True], "cached": True}]})


class ShapeComponent(BaseModel):
    state: str
    re: float
    im: float
    magnitude: float
    phase_deg: float = Field(description="Phase relative to the steer component [deg]")


class ModeShapeOut(BaseModel):
    label: str
    eigenvalue: Complex
    frequency_hz: float
    damping_ratio: float | None
    shape: list[ShapeComponent] = Field(description="Normalised eigenvector, steer component = 1 where steer takes part")


class ModeShapesResult(BaseModel):
    model: str
    speed_kmh: float
    state_names: list[str]
    modes: list[ModeShapeOut]
    cached: bool

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "model": "sharp71_equivalent", "speed_kmh": 60.0, "state_names": ["phi", "delta"],
        "modes": [{"label": "weave", "eigenvalue": {"re": -2.6, "im": 8.3}, "frequency_hz": 1.33,
                   "damping_ratio": 0.3, "shape": [
                       {"state": "phi", "re": 0.0, "im": 0.47, "magnitude": 0.47, "phase_deg": 89.3},
                       {"state": "delta", "re": 1.0, "im": 0.0, "magnitude": 1.0, "phase_deg": 0.0}]}],
        "cached": False}]})
