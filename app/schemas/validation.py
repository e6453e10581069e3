"""The validation loop: comparisons, diagnoses, accepting a candidate, versions, history, studies."""

from __future__ import annotations

import datetime as dt
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from .common import MAX_PARAMETER_KEYS, NAME_PATTERN, DbId, Page, PlausibilityWarningOut, RequestModel, ResponseModel
from .effects import EffectRef

ParameterName = str
CHANNELS = ("steer_angle", "tilt_lever_angle", "roll_angle")


class LogSelection(RequestModel):
    vehicle_id: DbId = Field(description="The vehicle (its current version unless `version` is given)")
    version: int | None = Field(None, ge=1, le=10**6, description="Vehicle version to use (default: current)")
    log_ids: list[DbId] | None = Field(None, min_length=1, max_length=50,
                                       description="Logs to use (default: every log attached to the vehicle)")
    channels: list[Literal["steer_angle", "tilt_lever_angle", "roll_angle"]] = Field(
        default_factory=lambda: ["steer_angle", "tilt_lever_angle"], min_length=1, max_length=3)


class ComparisonRequest(LogSelection):
    calibrate: list[ParameterName] = Field(default_factory=list, max_length=10, description=(
        "Parameters fitted jointly over all logs with the torque pulses: parameter-set fields "
        "(e.g. steer_damping_Nms_per_rad, castor_trail_m), relaxation_length_m, or effect.parameter"))

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [
        {"vehicle_id": 1, "calibrate": ["steer_damping_Nms_per_rad"]}]})


class DiagnosisRequest(LogSelection):
    effects: list[str] | None = Field(None, max_length=30, description="Effects to try (default: every applicable one)")
    recalibrate: list[ParameterName] | None = Field(None, max_length=10, description=(
        "Existing parameters to try refitting, one candidate each, each with the Gaussian prior the vehicle "
        "declares in parameters.uncertainty (default: every parameter the vehicle declares uncertain; for a "
        "vehicle declaring none, steering damping, relaxation length and castor trail)"))
    models: list[Annotated[str, Field(min_length=1, max_length=64)]] | None = Field(
        default_factory=list, max_length=10, description=(
            "Model moves to try (a richer model replacing the vehicle's, e.g. ttw_multibody, "
            "ttw_multibody.rigid_frame); default none; null: every move that applies to the vehicle's model"))

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"vehicle_id": 1}]})


class AcceptRequest(RequestModel):
    candidate: str = Field(min_length=1, max_length=200, description="Candidate name from the diagnosis")
    note: str = Field("", max_length=2000)
    confirm: bool = Field(False, description="Required (true) to accept a rejected candidate")

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"candidate": "rider_lean"}]})


class VersionIn(RequestModel):
    """A new version of a vehicle: effects replace the current list; parameters override the current set."""

    effects: list[EffectRef] | None = Field(None, max_length=20)
    parameters: dict[str, Any] = Field(default_factory=dict, max_length=MAX_PARAMETER_KEYS)
    note: str = Field("", max_length=2000)

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [
        {"effects": [{"name": "rider_lean", "parameters": {}}], "note": "rider lean added by hand"}]})


class ComparisonOut(ResponseModel):
    id: int
    vehicle_id: int
    version: int
    log_ids: list[int]
    calibrate: list[str]
    total_error: float = Field(description="Mean NRMSE over logs and channels (free decay)")
    result: dict[str, Any] = Field(description="Per-log pulses, channel errors, pole comparisons, where it fails")
    created_at: dt.datetime


class CandidateOut(BaseModel):
    kind: Literal["effect", "parameter", "model"]
    name: str
    values: dict[str, float | None]
    standard_errors: dict[str, float | None]
    error_after: float | None
    error_reduction: float | None
    bic: float | None
    criterion_difference: float | None
    identifiability: dict[str, Any]
    screen_score: float | None = None
    fit_seconds: float | None = None
    model: str | None = Field(None, description="A model move: the new model of the vehicle")
    parameters: dict[str, Any] | None = Field(None, description="A model move: its full parameter set, fitted values "
                                                                "applied (SI)")
    rejected: bool = Field(False, description="True when the candidate makes the criterion worse (or was not "
                                              "fitted): accepting it needs `confirm: true`")
    rejection_reason: str | None = Field(None, description="Why it is rejected")


class DiagnosisOut(BaseModel):
    id: str
    vehicle_id: int
    version: int
    log_ids: list[int]
    verdict: Literal["adequate", "recalibrate", "add_effect", "change_model", "unexplained"]
    explanation: str
    criterion: str
    n_samples: int
    n_effective_samples: float
    baseline_error: float
    noise_floor: float
    candidates: list[CandidateOut]
    seconds: float
    accepted_candidate: str | None = None
    accepted_version: int | None = None
    cached: bool = False

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "id": "3f2a...", "vehicle_id": 1, "version": 1, "log_ids": [1, 2, 3], "verdict": "add_effect",
        "explanation": "Add the effect rider_lean ...", "criterion": "BIC with effective sample size",
        "n_samples": 30000, "n_effective_samples": 2400.0, "baseline_error": 0.31, "noise_floor": 0.12,
        "candidates": [], "seconds": 12.3, "cached": False}]})


class VersionOut(ResponseModel):
    vehicle_id: int
    version: int = Field(ge=1, description="The version number (1 at creation)")
    model: str
    parameters: dict[str, Any]
    effects: list[dict[str, Any]]
    note: str
    created_at: dt.datetime
    warnings: list[PlausibilityWarningOut] = Field(
        default_factory=list, description="Possible but unusual parameters (impossible ones are a 422)")


class HistoryEntry(BaseModel):
    version: int
    model: str
    effects: list[dict[str, Any]]
    parameters: dict[str, Any]
    note: str
    created_at: dt.datetime
    comparison_id: int | None = None
    log_ids: list[int] = []
    per_log_errors: dict[str, float] = Field(default_factory=dict, description="log name -> NRMSE")
    total_error: float | None = None


class HistoryOut(BaseModel):
    vehicle_id: int
    current_version: int
    log_ids: list[int] = Field(description="The logs every entry was compared against (the latest set)")
    versions: list[HistoryEntry]


class AcceptOut(BaseModel):
    diagnosis_id: str
    candidate: str
    version: VersionOut
    comparison: ComparisonOut


class StudyInfo(BaseModel):
    name: str
    description: str
    preset: str
    expected_verdict: str
    expected_candidate: str | None
    n_logs: int
    speeds_kmh: list[float]


class StudyLoadRequest(RequestModel):
    vehicle_name: str | None = Field(None, min_length=1, max_length=200, pattern=NAME_PATTERN,
                                     description="Name of the new vehicle (default: 'study <name>', or the first "
                                                 "free 'study <name> (k)')")


class StudyLoadOut(BaseModel):
    study: str
    vehicle_id: int
    vehicle_name: str = Field(description="The new vehicle's name")
    log_ids: list[int]


class ComparisonPage(Page[ComparisonOut]):
    """Comparisons of a vehicle, oldest first."""


class VersionPage(Page[VersionOut]):
    """Versions of a vehicle, in order."""


class StudyPage(Page[StudyInfo]):
    """The shipped studies, by name."""
