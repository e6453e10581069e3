"""Design advice (a job): the smallest weighted parameter change that keeps chosen modes damped."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, model_validator

from .analyses import SpeedKmh, SpeedRange, VehicleSpec
from .common import RequestModel
from .jobs import JobMadeItem
from .parameter_studies import ModeLabel, ParameterName


class DesignVariableIn(RequestModel):
    """A parameter the designer may change: its range [the parameter's SI unit] and the cost of a
    unit change (per SI unit, e.g. 1000 per m = 1 per mm of trail)."""

    parameter: ParameterName
    low: float
    high: float
    cost_per_unit: float = Field(1.0, gt=0)


class TargetIn(RequestModel):
    """Modes that must be damped over the band: decay rate ``Re <= -min_decay_rate_per_s`` or
    damping ratio ``>= min_damping_ratio`` (exactly one)."""

    modes: list[ModeLabel] = Field(min_length=1, max_length=8)
    min_decay_rate_per_s: float | None = Field(None, ge=-1e3, le=1e3)
    min_damping_ratio: float | None = Field(None, gt=-1, lt=1)

    @model_validator(mode="after")
    def _one(self):
        if (self.min_decay_rate_per_s is None) == (self.min_damping_ratio is None):
            raise ValueError("give exactly one of min_decay_rate_per_s or min_damping_ratio")
        return self


class DesignAdviceRequest(VehicleSpec):
    speeds_kmh: list[SpeedKmh] | SpeedRange = Field(description="The speed band (the margins are met at every speed)")
    target: TargetIn
    variables: list[DesignVariableIn] = Field(min_length=1, max_length=6)
    n_starts: int = Field(6, ge=1, le=16, description="SLSQP starts (the nominal point + Latin-hypercube points)")

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "preset": "ttw_ct46", "speeds_kmh": {"start": 20, "stop": 120, "step": 2},
        "target": {"modes": ["weave", "wobble"], "min_decay_rate_per_s": 1.0},
        "variables": [{"parameter": "castor_trail_m", "low": 0.005, "high": 0.06, "cost_per_unit": 1000},
                      {"parameter": "steer_damping_Nms_per_rad", "low": 0, "high": 40, "cost_per_unit": 1}]}]})


class MarginOut(BaseModel):
    mode: str
    max_real_part_per_s: float | None = Field(description="Largest real part over the band [1/s]")
    at_speed_kmh: float | None
    min_damping_ratio: float | None
    min_damping_at_speed_kmh: float | None
    margin: float = Field(description="Smallest margin to the target over the band (>= 0: met)")


class ValueOut(BaseModel):
    parameter: str
    nominal: float
    advised: float
    change: float


class DesignAdviceOut(BaseModel):
    id: str = Field(description="The advice's content hash (GET /design-advice/{id})")
    model: str
    vehicle_id: int | None
    speeds_kmh: list[float]
    target: TargetIn
    feasible: bool = Field(description="The target is met at the advised values (checked on a 4x finer grid)")
    values: list[ValueOut]
    cost: float = Field(description="Weighted Euclidean norm of the change, sqrt(sum (cost_per_unit * change)^2)")
    worst_margin: float = Field(description=">= 0 when met; when not, the best the ranges allow")
    margins: list[MarginOut]
    nominal_margins: list[MarginOut]
    method: str
    n_evaluations: int = Field(description="Tracked eigen sweeps computed")
    message: str
    cached: bool


class DesignAdviceItem(JobMadeItem):
    """A design advice in the list (GET the id for the result)."""
