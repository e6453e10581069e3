"""Models and presets (read-only, from the core registries)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Query

from ...schemas.catalog import ModelInfo, ModelPage, PresetDetail, PresetPage
from ...schemas.common import responses
from ...services import catalog
from ..deps import PageDep

router = APIRouter(tags=["catalog"])

Name = Annotated[str, Path(max_length=64)]


@router.get("/models", response_model=ModelPage, summary="Models: states, degrees of freedom, parameter schema")
def list_models(page: PageDep):
    items = catalog.list_models()
    return ModelPage(items=page.slice(items), total=len(items), limit=page.limit, offset=page.offset)


@router.get("/models/{name}", response_model=ModelInfo, summary="One model", responses=responses(404))
def get_model(name: Name):
    return catalog.get_model_info(name)


@router.get("/presets", response_model=PresetPage, summary="Named parameter sets")
def list_presets(page: PageDep,
                 model: Annotated[str | None, Query(max_length=64, description="Only presets of this model")] = None):
    items = catalog.list_presets(model)
    return PresetPage(items=page.slice(items), total=len(items), limit=page.limit, offset=page.offset)


@router.get("/presets/{name}", response_model=PresetDetail, summary="One preset with its parameters",
            responses=responses(404))
def get_preset(name: Name):
    return catalog.get_preset_detail(name)
