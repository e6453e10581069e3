"""Physical effects: the catalogue and an effect as given in a request."""

from __future__ import annotations

from typing import Annotated, Any, Union

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

from .common import Page, RequestModel


class EffectIn(RequestModel):
    """An effect to enable: its registry name and (some of) its parameters, SI."""

    name: str = Field(min_length=1, max_length=64, description="Effect identifier (GET /api/v1/effects)")
    parameters: dict[str, float | None] = Field(default_factory=dict,
                                                description="Parameter values (defaults for the others)")

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, json_schema_extra={"examples": [
        {"name": "frame_torsional_compliance", "parameters": {"stiffness_Nm_per_rad": 150000.0}}]})


EffectName = Annotated[str, Field(min_length=1, max_length=64, description="Effect identifier, its defaults")]


def _from_name(value: Any) -> Any:
    return {"name": value} if isinstance(value, str) else value


#: An effect in a request: its name alone (``"rider_lean"``: the defaults) or ``{name, parameters}``.
EffectRef = Annotated[EffectIn, BeforeValidator(_from_name, json_schema_input_type=Union[EffectName, EffectIn])]


class EffectParameterInfo(BaseModel):
    name: str
    unit: str
    default: float | None
    lower: float | None
    upper: float | None
    lower_inclusive: bool = True
    upper_inclusive: bool = True
    description: str
    source: str | None = None


class EffectInfo(BaseModel):
    name: str
    description: str = Field(description="What the mechanism is, its assumptions and references")
    linear: bool = Field(description="False: nonlinear (time simulation only, or a stated linear equivalent)")
    applies_to: list[str]
    extra_dof_names: list[str]
    extra_state_names: list[str]
    parameters: list[EffectParameterInfo]

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "name": "steering_coulomb_friction", "description": "Dry friction on the steering axis ...",
        "linear": False, "applies_to": ["sharp71_equivalent"], "extra_dof_names": [], "extra_state_names": [],
        "parameters": [{"name": "friction_torque_Nm", "unit": "N m", "default": 1.0, "lower": 0.0, "upper": 50.0,
                        "description": "Breakaway torque", "source": "assumption"}]}]})


def effect_catalogue() -> list[EffectInfo]:
    from ttw_core.effects import catalogue

    out = []
    for item in catalogue():
        data: dict[str, Any] = dict(item)
        data["parameters"] = [{k: v for k, v in p.items() if k in EffectParameterInfo.model_fields}
                              for p in item["parameters"]]
        out.append(EffectInfo.model_validate(data))
    return out


class EffectPage(Page[EffectInfo]):
    """The effects catalogue, by name."""
