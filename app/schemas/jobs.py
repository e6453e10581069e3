"""Background jobs (long sweeps, long simulations)."""

from __future__ import annotations

import datetime as dt
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from .common import Page

JobState = Literal["queued", "running", "succeeded", "failed", "cancelled"]


class JobAccepted(BaseModel):
    """202: the work runs in the background; poll ``status_url``."""

    job_id: str
    kind: str
    state: JobState
    status_url: str

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "job_id": "4f0c2a8e9b3d4c1fa2e6b7c8d9e0f1a2", "kind": "root-locus", "state": "queued",
        "status_url": "/api/v1/jobs/4f0c2a8e9b3d4c1fa2e6b7c8d9e0f1a2"}]})


class JobMadeItem(BaseModel):
    """A job-made resource in its list (parameter studies, design advice): its content key, its job's state and
    the request's summary; GET the id for the result."""

    id: str = Field(description="Content key: SHA-256 of the canonical request (64 hex)")
    job_id: str
    state: JobState
    progress: float
    model: str
    vehicle_id: int | None
    created_at: dt.datetime
    finished_at: dt.datetime | None


class JobError(BaseModel):
    status_code: int = Field(description="The HTTP status the request would have had if run synchronously")
    detail: Any


class JobOut(BaseModel):
    id: str
    kind: str
    state: JobState
    progress: float = Field(ge=0, le=1)
    created_at: dt.datetime
    started_at: dt.datetime | None
    finished_at: dt.datetime | None
    error: JobError | None = None
    result: dict[str, Any] | None = Field(None, description=(
        "When succeeded: the stored answer, with the schema of the synchronous 200 answer, as a repeated "
        "request gives it (`cached: true`)"))

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "id": "4f0c2a8e9b3d4c1fa2e6b7c8d9e0f1a2", "kind": "root-locus", "state": "succeeded", "progress": 1.0,
        "created_at": "2026-01-01T12:00:00Z", "started_at": "2026-01-01T12:00:00Z",
        "finished_at": "2026-01-01T12:00:02Z", "error": None,
        "result": {"model": "sharp71_equivalent", "speeds_kmh": [10.0], "cached": False}}]})


class JobPage(Page[JobOut]):
    """Jobs, newest first, without their results (GET the job for it)."""

    model_config = ConfigDict(json_schema_extra={"examples": [{"items": [], "total": 0, "limit": 50, "offset": 0}]})
