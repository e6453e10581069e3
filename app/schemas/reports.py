"""The study report of a vehicle (``GET /vehicles/{id}/report``): its content, embedded as JSON in the HTML file."""

from __future__ import annotations

import datetime as dt
from typing import Any

from pydantic import BaseModel, Field


class ReportSoftware(BaseModel):
    ttw: str
    python: str
    numpy: str
    scipy: str
    plotly_js: str | None = Field(description="Version of the plotly.js bundle inlined in the file")


class ReportVersion(BaseModel):
    version: int
    model: str
    effects: list[dict[str, Any]]
    note: str
    created_at: dt.datetime
    changed_parameters: dict[str, list[Any]] = Field(
        description="parameter -> [value before, value in this version] (SI), against the previous version")


class ReportLogError(BaseModel):
    log: str
    speed_kmh: float
    nrmse: float | None
    channels: dict[str, float | None] = Field(description="channel -> NRMSE over the free decay")
    noise_floor: dict[str, float | None] = Field(description="channel -> NRMSE a perfect model would leave")


class ReportPole(BaseModel):
    log: str
    speed_kmh: float
    mode: str
    measured_frequency_hz: float | None
    measured_frequency_hz_se: float | None
    model_frequency_hz: float | None
    measured_real_part_per_s: float | None
    measured_real_part_per_s_se: float | None
    model_real_part_per_s: float | None
    significant: bool


class ReportComparison(BaseModel):
    id: int
    version: int
    created_at: dt.datetime
    log_ids: list[int]
    calibrate: list[str]
    total_error: float
    noise_floor: float | None
    logs: list[ReportLogError]
    poles: list[ReportPole]
    failures: list[str]


class ReportCandidate(BaseModel):
    rank: int
    kind: str
    name: str
    values: dict[str, float | None]
    standard_errors: dict[str, float | None]
    error_after: float | None
    criterion_difference: float | None
    rejection_reason: str | None = Field(None, description="Why it should not be accepted (as the diagnosis API says)")


class ReportDiagnosis(BaseModel):
    id: str
    version: int
    created_at: dt.datetime
    verdict: str
    explanation: str
    baseline_error: float | None
    noise_floor: float | None
    candidates: list[ReportCandidate]
    accepted_candidate: str | None
    accepted_version: int | None


class ReportHistoryPoint(BaseModel):
    version: int
    comparison_id: int | None
    total_error: float | None
    per_log_errors: dict[str, float]


class Report(BaseModel):
    """Everything the report shows, in the API's units (km/h, Hz, 1/s; parameters in SI)."""

    vehicle_id: int
    name: str
    model: str
    preset: str | None
    current_version: int
    generated_at: dt.datetime
    software: ReportSoftware
    logs: list[dict[str, Any]] = Field(description="id, name, speed_kmh, sha256 of each log of the vehicle")
    versions: list[ReportVersion]
    comparisons: list[ReportComparison]
    diagnoses: list[ReportDiagnosis]
    accepted: list[dict[str, Any]] = Field(description="diagnosis id, candidate, version it created")
    history: list[ReportHistoryPoint] = Field(description="per version: its latest comparison on the latest log set")
