"""Vehicles: a named parameter set = model + optional preset + overrides."""

from __future__ import annotations

import datetime as dt
from typing import Any

from pydantic import ConfigDict, Field, field_validator

from .common import MAX_PARAMETER_KEYS, Page, PlausibilityWarningOut, RequestModel, ResponseModel
from .effects import EffectRef

VEHICLE_EXAMPLE = {"name": "TTW CT29, softer steering damper", "preset": "ttw_ct29",
                   "parameters": {"steer_damping_Nms_per_rad": 12.0}}


class VehicleIn(RequestModel):
    """Create (POST) or replace (PUT) a vehicle.

    ``model`` may be left out when ``preset`` is given (it is the preset's model); when both
    are given they must agree. PUT replaces the whole vehicle: name, preset, overrides and effects
    as sent (left out: none); only ``model`` may be left out without a preset, and then stays the
    vehicle's model. ``parameters`` are overrides on top of the preset (or of the
    model's defaults); nested sets (e.g. ``tyre_shape``) merge key by key.
    """

    name: str = Field(min_length=1, max_length=200)
    model: str | None = Field(None, max_length=64, description="Model name (see GET /api/v1/models)")
    preset: str | None = Field(None, max_length=64, description="Preset name (see GET /api/v1/presets)")
    parameters: dict[str, Any] = Field(default_factory=dict, max_length=MAX_PARAMETER_KEYS,
                                       description="Overrides, SI, field names of the parameter schema")
    effects: list[EffectRef] = Field(default_factory=list, max_length=20,
                                    description="Physical effects to enable (GET /api/v1/effects): names, or {name, parameters}")

    model_config = ConfigDict(json_schema_extra={"examples": [VEHICLE_EXAMPLE]})

    @field_validator("name")
    @classmethod
    def _strip(cls, value: str) -> str:
        value = value.strip()
        if not value:
            raise ValueError("name must not be blank")
        if any(ord(ch) < 32 for ch in value):
            raise ValueError("name must not contain control characters")
        return value


class VehicleOut(ResponseModel):
    id: int
    name: str
    model: str
    preset: str | None
    overrides: dict[str, Any] = Field(description="The overrides as given")
    parameters: dict[str, Any] = Field(description="The full, validated parameter set")
    effects: list[dict[str, Any]] = Field(default_factory=list, description="Enabled effects of the current version")
    version: int = Field(1, ge=1, description="Current version (GET .../history for all of them)")
    log_count: int = Field(0, ge=0, description="Track logs attached to this vehicle")
    warnings: list[PlausibilityWarningOut] = Field(
        default_factory=list, description="Possible but unusual parameters (impossible ones are a 422)")
    created_at: dt.datetime
    updated_at: dt.datetime

    model_config = ConfigDict(from_attributes=True, json_schema_extra={"examples": [{
        "id": 1, "name": "TTW CT29, softer steering damper", "model": "sharp71_equivalent",
        "preset": "ttw_ct29", "overrides": {"steer_damping_Nms_per_rad": 12.0},
        "parameters": {"steer_damping_Nms_per_rad": 12.0, "castor_trail_m": 0.029},
        "log_count": 0, "created_at": "2026-01-01T12:00:00Z", "updated_at": "2026-01-01T12:00:00Z"}]})


class VehiclePage(Page[VehicleOut]):
    model_config = ConfigDict(json_schema_extra={"examples": [{"items": [], "total": 0, "limit": 100, "offset": 0}]})
