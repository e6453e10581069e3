"""Models and presets."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from .common import Page


class NamedUnit(BaseModel):
    name: str
    unit: str


class ModelInfo(BaseModel):
    name: str = Field(description="Registry name, used as `model` in requests")
    description: str
    degrees_of_freedom: list[NamedUnit] = Field(description="Generalised coordinates q")
    states: list[NamedUnit] = Field(description="State vector x = (q, q', added states)")
    inputs: list[NamedUnit]
    min_speed_kmh: float = Field(description="Lowest speed (exclusive) with the default parameters [km/h]")
    has_nonlinear: bool = Field(description="Whether a nonlinear time-domain formulation exists")
    parameter_schema: dict[str, Any] = Field(description="JSON schema of the parameter set (units, bounds, sources)")

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "name": "sharp71_equivalent",
        "description": "Four-DOF equivalent motorcycle (Amati 2011 Sect. 3.4)",
        "degrees_of_freedom": [{"name": "y", "unit": "m"}, {"name": "psi", "unit": "rad"},
                               {"name": "phi", "unit": "rad"}, {"name": "delta", "unit": "rad"}],
        "states": [{"name": "y", "unit": "m"}, {"name": "y_dot", "unit": "m/s"}],
        "inputs": [{"name": "steer_torque", "unit": "N m"}],
        "min_speed_kmh": 8.68, "has_nonlinear": True,
        "parameter_schema": {"title": "EquivalentMotorcycleParameters", "type": "object"}}]})


class PresetSummary(BaseModel):
    name: str
    model: str
    description: str
    source: str

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "name": "ttw_ct29", "model": "sharp71_equivalent",
        "description": "TTW tilting tricycle, equivalent motorcycle, castor trail 29 mm",
        "source": "Amati et al. 2011, VSD 49(6), Tables 1, 3, 4"}]})


class PresetDetail(PresetSummary):
    parameters: dict[str, Any] = Field(description="The full parameter set (SI, names carry units)")

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "name": "ttw_ct29", "model": "sharp71_equivalent",
        "description": "TTW tilting tricycle, equivalent motorcycle, castor trail 29 mm",
        "source": "Amati et al. 2011, VSD 49(6), Tables 1, 3, 4",
        "parameters": {"total_mass_kg": 301.0, "castor_trail_m": 0.029}}]})


class ModelPage(Page[ModelInfo]):
    """The models, by name."""


class PresetPage(Page[PresetSummary]):
    """The presets, by name."""
