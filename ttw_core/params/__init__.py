"""Parameter sets (SI, validated) and presets."""

from .base import ParameterSet
from .ttw import ChassisCompliance, EquivalentMotorcycleParameters, TTWVehicleData, TyreShape

__all__ = ["ParameterSet", "EquivalentMotorcycleParameters", "TTWVehicleData", "ChassisCompliance", "TyreShape"]
