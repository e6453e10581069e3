"""Model registry: name -> model class.

>>> from ttw_core.models import get_model_class, MODELS
>>> sorted(MODELS)
['sharp71_equivalent', 'whipple_benchmark']
"""

from __future__ import annotations

from typing import Any, Sequence

from .base import LinearSystem, Model, NonlinearSystem, SpeedError

MODELS: dict[str, type[Model]] = {}


def register(cls: type[Model]) -> type[Model]:
    """Class decorator adding a model to the registry (names must be unique)."""
    if cls.name in MODELS and MODELS[cls.name] is not cls:
        raise ValueError(f"model name {cls.name!r} registered twice")
    MODELS[cls.name] = cls
    return cls


def get_model_class(name: str) -> type[Model]:
    try:
        return MODELS[name]
    except KeyError:
        raise KeyError(f"unknown model {name!r}; known models: {sorted(MODELS)}") from None


def build_model(name: str, params: Any = None, effects: Sequence[Any] = ()) -> Model:
    """Instantiate a registered model from a parameter set (or dict of fields)."""
    cls = get_model_class(name)
    if isinstance(params, dict):
        params = cls.parameter_class.model_validate(params)
    return cls(params, effects)


# Registration happens on import of the model modules.
from . import sharp71 as _sharp71  # noqa: E402,F401
from . import whipple as _whipple  # noqa: E402,F401

__all__ = ["MODELS", "register", "get_model_class", "build_model", "Model", "LinearSystem",
           "NonlinearSystem", "SpeedError"]
