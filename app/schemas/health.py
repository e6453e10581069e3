from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field


class Health(BaseModel):
    status: Literal["ok", "degraded"]
    version: str = Field(description="Version of the ttw package (part of every cache key)")
    api_version: str = "v1"
    database: Literal["ok", "unavailable"]

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "status": "ok", "version": "0.1.0", "api_version": "v1", "database": "ok"}]})
