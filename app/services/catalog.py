"""Models and presets, read from the core registries (no database)."""

from __future__ import annotations

from functools import lru_cache
from typing import Any

from ttw_core.models import MODELS
from ttw_core.params.presets import PRESETS
from ttw_core.units import mps_to_kmh

from ..schemas.catalog import ModelInfo, NamedUnit, PresetDetail, PresetSummary
from .errors import NotFound


@lru_cache(maxsize=None)
def _model_info(name: str) -> ModelInfo:
    cls = MODELS[name]
    model = cls()
    return ModelInfo(
        name=name,
        description=cls.description,
        degrees_of_freedom=[NamedUnit(name=n, unit=u) for n, u in zip(model.all_dof_names, model.all_dof_units)],
        states=[NamedUnit(name=n, unit=u) for n, u in zip(model.state_names, model.state_units)],
        inputs=[NamedUnit(name=n, unit=u) for n, u in zip(cls.input_names, cls.input_units)],
        min_speed_kmh=float(mps_to_kmh(model.min_speed_mps())),
        has_nonlinear=bool(model.has_nonlinear),
        parameter_schema=cls.parameter_class.model_json_schema(),
    )


def list_models() -> list[ModelInfo]:
    return [_model_info(name) for name in sorted(MODELS)]


def get_model_info(name: str) -> ModelInfo:
    if name not in MODELS:
        raise NotFound("model", name)
    return _model_info(name)


def _summary(name: str) -> dict[str, Any]:
    p = PRESETS[name]
    return {"name": p.name, "model": p.model, "description": p.description, "source": p.source}


def list_presets(model: str | None = None) -> list[PresetSummary]:
    return [PresetSummary(**_summary(n)) for n in sorted(PRESETS) if model is None or PRESETS[n].model == model]


def get_preset_detail(name: str) -> PresetDetail:
    if name not in PRESETS:
        raise NotFound("preset", name)
    return PresetDetail(**_summary(name), parameters=PRESETS[name].params.model_dump(mode="json"))
