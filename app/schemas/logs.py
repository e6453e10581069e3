"""Track logs and the Eq. 9 fit."""

from __future__ import annotations

import datetime as dt
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from .common import Page, RequestModel


class ChannelInfo(BaseModel):
    name: str
    unit: str = Field(description="SI unit after conversion on read")
    source_unit: str = Field(description="Unit suffix in the file (deg, rad, Nm)")


class ImpulseOut(BaseModel):
    time_s: float
    end_time_s: float = Field(description="Where the forced part ends and the free decay begins [s]")
    source_channel: str
    method: str


class LogSummary(BaseModel):
    channels: list[ChannelInfo]
    n_samples: int = Field(ge=0)
    sample_rate_hz: float
    start_s: float
    stop_s: float
    speed_kmh: float
    castor_trail_mm: float | None
    impulse: ImpulseOut | None = Field(description="Detected hit on the handlebar (null when none was found)")
    free_decay_window_s: list[float] | None = Field(description="[start, stop] of the automatic fit window [s]")
    notes: list[str] = Field(default_factory=list, description="Why no impulse/window was found, if so")


class LogOut(BaseModel):
    id: int
    name: str
    vehicle_id: int | None
    speed_kmh: float
    castor_trail_mm: float | None
    original_filename: str | None = Field(description="The uploaded file's name (a label only)")
    format: Literal["csv", "mat"]
    size_bytes: int
    sha256: str
    created_at: dt.datetime
    summary: LogSummary
    data: dict[str, Any] | None = Field(None, description="With include_data=true: {time_s: [...], channels: {name: [...]}} in SI")

    model_config = ConfigDict(from_attributes=True, json_schema_extra={"examples": [{
        "id": 1, "name": "CT29 77 km/h run 3", "vehicle_id": None, "speed_kmh": 77.0, "castor_trail_mm": 29.0,
        "original_filename": "run3.csv", "format": "csv", "size_bytes": 183_000, "sha256": "ab" * 32,
        "created_at": "2026-01-01T12:00:00Z",
        "summary": {"channels": [{"name": "steer_angle", "unit": "rad", "source_unit": "deg"}], "n_samples": 3501,
                    "sample_rate_hz": 1000.0, "start_s": -0.5, "stop_s": 3.0, "speed_kmh": 77.0,
                    "castor_trail_mm": 29.0,
                    "impulse": {"time_s": 0.019, "end_time_s": 0.058, "source_channel": "steer_angle",
                                "method": "signal_onset"},
                    "free_decay_window_s": [0.058, 3.0], "notes": []},
        "data": None}]})


class LogPage(Page[LogOut]):
    model_config = ConfigDict(json_schema_extra={"examples": [{"items": [], "total": 0, "limit": 100, "offset": 0}]})


class FitWindow(RequestModel):
    start_s: Annotated[float, Field(ge=-1e6, le=1e6)]
    stop_s: Annotated[float, Field(ge=-1e6, le=1e6)]

    @model_validator(mode="after")
    def _ordered(self):
        if self.stop_s <= self.start_s:
            raise ValueError(f"stop_s ({self.stop_s}) must be above start_s ({self.start_s})")
        return self


class FitRequest(RequestModel):
    n_modes: Annotated[int, Field(ge=1, le=8)] | None = Field(None, description="Number of damped modes K (null: chosen by BIC)")
    n_real: Annotated[int, Field(ge=0, le=4)] | None = Field(
        None, description="Real exponential terms R, e.g. the capsize root (null: chosen with K, 0-2)")
    real_terms: Literal["all_valid", "bic"] = Field(
        "all_valid", description="How R is chosen when n_real is null: every real term with a valid fit (nuisance "
                                 "terms: leaving out a real root biases the modes) or the BIC's choice")
    channels: list[Annotated[str, Field(max_length=64)]] | None = Field(None, min_length=1, max_length=8,
                                                                       description="Channels fitted jointly (default: every angle channel)")
    window: FitWindow | None = Field(None, description="Fit window [s] (default: the automatic free-decay window)")
    baseline: Literal["offset", "drift", "none"] = "drift"
    robust_intervals: bool = Field(
        True, description="Widen the modes' standard errors when a real term is weakly identified (the union of their "
                          "intervals over the rates the data do not reject; Andrews & Cheng 2012); false: Wald errors")
    include_series: bool = Field(False, description="Also return time_s, observed, fitted_signal, residual")

    model_config = ConfigDict(json_schema_extra={"examples": [{"n_modes": 2}, {}]})


class FitOut(BaseModel):
    """The Eq. 9 fit (``FitResult.to_dict()`` of the core; non-finite numbers are null)."""

    log_sha256: str = Field(description="Content hash of the log fitted (results are shared by identical logs)")
    modes: list[dict[str, Any]] = Field(description="Per damped mode: frequency_hz, damping_ratio, decay_rate_per_s, "
                                                    "their standard errors, amplitudes, resolved, note")
    real_terms: list[dict[str, Any]]
    channels: list[str]
    window: list[float | None]
    window_method: str
    n_samples: int
    sample_rate_hz: float | None
    r_squared: float | None
    converged: bool
    notes: list[str]
    speed_kmh: float | None = Field(None, description="Speed of the log [km/h]")
    castor_trail_mm: float | None = Field(None, description="Castor trail of the log [mm]")
    cached: bool

    model_config = ConfigDict(extra="allow", json_schema_extra={"examples": [{
        "log_sha256": "ab" * 32, "modes": [{"frequency_hz": 1.53, "damping_ratio": 0.21, "resolved": True}], "real_terms": [],
        "channels": ["steer_angle", "tilt_lever_angle"], "window": [0.058, 3.0], "window_method": "auto",
        "n_samples": 2943, "sample_rate_hz": 1000.0, "r_squared": 0.998, "converged": True, "notes": [],
        "cached": False}]})
