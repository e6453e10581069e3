"""The model registry: one explicit table, name -> model class.

Imports run one way: this module imports the model modules, and no model module
imports it. A new model is added by importing its class here and listing it in
:data:`MODELS`.

>>> sorted(MODELS)
['sharp71_equivalent', 'ttw_multibody', 'whipple_benchmark']
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Any, Mapping, Sequence

from .base import Model
from .sharp71 import Sharp71Equivalent
from .ttw16 import TTWMultibody
from .whipple import WhippleBenchmark

MODELS: Mapping[str, type[Model]] = MappingProxyType({cls.name: cls for cls in (Sharp71Equivalent, TTWMultibody, WhippleBenchmark)})


def get_model_class(name: str) -> type[Model]:
    """Model class by registry name (KeyError listing the known names otherwise)."""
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
