"""Vehicle models and their registry (:mod:`ttw_core.models.registry`).

>>> from ttw_core.models import get_model_class, MODELS
>>> sorted(MODELS)
['sharp71_equivalent', 'ttw_multibody', 'whipple_benchmark']
"""

from __future__ import annotations

from .base import LinearSystem, Model, NonlinearSystem, SpeedError
from .registry import MODELS, build_model, get_model_class

__all__ = ["MODELS", "get_model_class", "build_model", "Model", "LinearSystem", "NonlinearSystem", "SpeedError"]
