"""Parameter studies (a job): a grid over named parameters x speed, or an uncertainty study.

Speeds in km/h at this edge; parameter values in the field's own SI unit (the names carry
it: ``castor_trail_m``, ``steer_damping_Nms_per_rad``), as everywhere parameters are sent.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from .analyses import SpeedKmh, SpeedRange, VehicleSpec
from .common import RequestModel
from .jobs import JobMadeItem

ParameterName = Annotated[str, Field(min_length=1, max_length=128, pattern=r"^[A-Za-z0-9_.]+$",
                                     description="A field of the vehicle's parameter class (dotted for a nested set)")]
ModeLabel = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_]+$")]
#: Hard caps at parse time (the configurable limits, TTW_MAX_STUDY_*, are applied by the service).
MAX_AXIS_VALUES = 1000
MAX_SAMPLES = 1_000_000


class GridAxisIn(RequestModel):
    """One grid axis: explicit ``values`` or ``start``/``stop``/``num`` (evenly spaced, both ends included)."""

    parameter: ParameterName
    values: list[float] | None = Field(None, min_length=1, max_length=MAX_AXIS_VALUES,
                                       description="Values in the parameter's SI unit")
    start: float | None = None
    stop: float | None = None
    num: int | None = Field(None, ge=1, le=MAX_AXIS_VALUES)

    @model_validator(mode="after")
    def _one_form(self):
        ranged = (self.start, self.stop, self.num)
        if self.values is not None and any(x is not None for x in ranged):
            raise ValueError("give either values or start/stop/num, not both")
        if self.values is None and any(x is None for x in ranged):
            raise ValueError("give values, or all of start, stop and num")
        return self


class DistributionIn(RequestModel):
    """A declared distribution [the parameter's SI unit]: normal (mean, sd), uniform (low, high),
    truncated_normal (mean, sd, low, high)."""

    parameter: ParameterName
    kind: Literal["normal", "uniform", "truncated_normal"]
    mean: float | None = None
    sd: float | None = Field(None, gt=0)
    low: float | None = None
    high: float | None = None


class UncertaintyIn(RequestModel):
    distributions: list[DistributionIn] | None = Field(
        None, min_length=1, max_length=32,
        description="Uncertain parameters; omitted: the vehicle's declared uncertainties (params.uncertainty), "
                    "as normals truncated at 3 sd and at the field's bounds")
    n_samples: int = Field(256, ge=8, le=MAX_SAMPLES, description=(
        "Latin hypercube: the sample size. Sobol': the base size N (a power of two); N (d + 2) parameter sets "
        "are analysed for the Saltelli design"))
    sampling: Literal["sobol", "lhs"] = "sobol"
    method: Literal["batched", "tracked"] = Field("batched", description=(
        "batched: one stacked eigenvalue call per chunk, labels from the nominal sweep; tracked: one tracked "
        "sweep per sample"))
    damping_speeds_kmh: list[SpeedKmh] = Field(default_factory=list, max_length=20,
                                               description="Speeds at which each mode's real part and damping ratio are reported")
    seed: int = Field(0, ge=0, le=2**32 - 1)


class ParameterStudyRequest(VehicleSpec):
    kind: Literal["grid", "uncertainty"]
    modes: list[ModeLabel] = Field(default_factory=lambda: ["weave", "wobble"], min_length=1, max_length=16)
    speeds_kmh: list[SpeedKmh] | SpeedRange
    grid: list[GridAxisIn] | None = Field(None, min_length=1, max_length=3)
    uncertainty: UncertaintyIn | None = None

    model_config = ConfigDict(json_schema_extra={"examples": [
        {"preset": "ttw_ct29", "kind": "grid", "modes": ["weave", "wobble"],
         "speeds_kmh": {"start": 20, "stop": 120, "step": 5},
         "grid": [{"parameter": "castor_trail_m", "start": 0.005, "stop": 0.06, "num": 12},
                  {"parameter": "steer_damping_Nms_per_rad", "start": 0, "stop": 40, "num": 9}]},
        {"preset": "ttw_ct29", "kind": "uncertainty", "modes": ["weave", "wobble", "capsize"],
         "speeds_kmh": {"start": 20, "stop": 120, "step": 2},
         "uncertainty": {"n_samples": 256, "sampling": "sobol", "damping_speeds_kmh": [65]}},
    ]})

    @model_validator(mode="after")
    def _kind_fields(self):
        if self.kind == "grid" and (self.grid is None or self.uncertainty is not None):
            raise ValueError("a grid study needs grid (and no uncertainty)")
        if self.kind == "uncertainty" and (self.uncertainty is None or self.grid is not None):
            raise ValueError("an uncertainty study needs uncertainty (and no grid)")
        return self


class CriticalSpeedItem(BaseModel):
    mode: str
    speed_kmh: float
    direction: Literal["destabilising", "stabilising"]


class ModeValue(BaseModel):
    mode: str
    value: float | None = Field(description="null where the mode is absent or the point invalid")


class GridPointOut(BaseModel):
    values: list[float] = Field(description="The point's parameter values, in the order of the axes [SI]")
    max_real_part_per_s: list[ModeValue] = Field(description="Each mode's largest real part over the band [1/s]")
    speed_of_max_kmh: list[ModeValue]
    critical_speeds: list[CriticalSpeedItem]
    stable_bands_kmh: list[list[float]] = Field(description="[low, high] bands where every selected mode is stable")
    error: str | None = Field(None, description="Why the point could not be evaluated (invalid parameter combination)")


class AxisOut(BaseModel):
    parameter: str
    unit: str
    values: list[float]


class GridResultOut(BaseModel):
    axes: list[AxisOut]
    shape: list[int]
    points: list[GridPointOut] = Field(description="C order: the last axis varies fastest")


class QuantileOut(BaseModel):
    q: float
    value: float


class HistogramOut(BaseModel):
    edges: list[float]
    counts: list[int]


class IndexOut(BaseModel):
    parameter: str
    first_order: float | None
    total_order: float | None = Field(None, description="Sobol' design only")


class OutputOut(BaseModel):
    key: str = Field(description="e.g. max_real_part:wobble, critical_speed:weave:stabilising, damping_ratio:wobble@65")
    kind: Literal["max_real_part", "critical_speed", "real_part", "damping_ratio"]
    mode: str
    unit: str
    speed_kmh: float | None = None
    direction: str | None = None
    n_defined: int
    fraction_defined: float = Field(description="Share of valid samples in which the output exists")
    mean: float | None
    sd: float | None
    nominal: float | None = Field(description="The nominal vehicle's value")
    quantiles: list[QuantileOut]
    histogram: HistogramOut
    sensitivity: list[IndexOut]


class SampleErrorOut(BaseModel):
    row: int
    message: str


class SamplesOut(BaseModel):
    parameters: list[str]
    outputs: list[str]
    inputs: list[list[float]] = Field(description="One row per sample [SI]")
    values: list[list[float | None]] = Field(description="One row per sample, columns as outputs (km/h for speeds)")


class UncertaintyResultOut(BaseModel):
    distributions: list[DistributionIn]
    sampling: str
    method: str
    n_samples: int
    n_evaluations: int = Field(description="Parameter sets analysed (with the AB rows of the Saltelli design)")
    eigen_analyses: int = Field(description="State matrices decomposed (valid sets x speeds)")
    n_invalid: int
    errors: list[SampleErrorOut]
    sensitivity_estimator: str
    outputs: list[OutputOut]
    samples: SamplesOut


class ParameterStudyOut(BaseModel):
    id: str = Field(description="The study's content hash (GET /parameter-studies/{id})")
    kind: Literal["grid", "uncertainty"]
    model: str
    vehicle_id: int | None
    modes: list[str]
    speeds_kmh: list[float]
    grid: GridResultOut | None = None
    uncertainty: UncertaintyResultOut | None = None
    cached: bool


class ParameterStudyItem(JobMadeItem):
    """A study in the list (GET the id for the result)."""

    kind: str
