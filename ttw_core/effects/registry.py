"""The effects registry: one explicit table, name -> effect class.

Imports run one way: this module imports the effect modules, and no effect module imports it
(each checks its own declaration with :func:`ttw_core.effects.base.register`). A new effect is
added by importing its class here and listing it in :data:`CLASSES`.

>>> sorted(EFFECTS)[:3]
['frame_lateral_compliance', 'frame_torsional_compliance', 'rider_arms']
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Any, Iterable, Mapping, Sequence

from . import base
from .base import Effect, EffectParameterError
from .frame_lateral_compliance import FrameLateralCompliance
from .frame_torsional_compliance import FrameTorsionalCompliance
from .rider_arms import RiderArms
from .rider_lean import RiderLean
from .speed_dependent_steering_damping import SpeedDependentSteeringDamping
from .steering_coulomb_friction import SteeringCoulombFriction
from .tyre_carcass_compliance import TyreCarcassCompliance
from .tyre_relaxation_lag import TyreRelaxationLag

#: Every effect class, in the order of the catalogue's sources (the table is keyed by name).
CLASSES: tuple[type[Effect], ...] = (
    FrameLateralCompliance, FrameTorsionalCompliance, RiderArms, RiderLean, SpeedDependentSteeringDamping,
    SteeringCoulombFriction, TyreCarcassCompliance, TyreRelaxationLag,
)


def effect_table(classes: Sequence[type[Effect]]) -> Mapping[str, type[Effect]]:
    """name -> class, read-only (ValueError when two classes share a name)."""
    table: dict[str, type[Effect]] = {}
    for cls in classes:
        if cls.name in table and table[cls.name] is not cls:
            raise ValueError(f"effect name {cls.name!r} registered twice")
        table[cls.name] = cls
    return MappingProxyType(table)


EFFECTS: Mapping[str, type[Effect]] = effect_table(CLASSES)


def register(cls: type[Effect]) -> type[Effect]:
    """Check that ``cls`` could join the table: its declaration (:func:`.base.register`) and a
    name no listed effect has (ValueError "registered twice"). It changes no table: list the
    class in :data:`CLASSES`."""
    base.register(cls)
    effect_table((*EFFECTS.values(), cls))
    return cls


def get_effect(name: str) -> type[Effect]:
    """Effect class by registry name (KeyError listing the known names otherwise)."""
    try:
        return EFFECTS[name]
    except KeyError:
        raise KeyError(f"unknown effect {name!r}; known effects: {sorted(EFFECTS)}") from None


def effect_from_dict(data: Mapping[str, Any]) -> Effect:
    """Build an effect from ``{"name": ..., "parameters": {...}}`` (the REST layer's form)."""
    if not isinstance(data, Mapping):
        raise EffectParameterError(f"effect: expected a mapping with 'name' and 'parameters', got {data!r}")
    return get_effect(str(data.get("name"))).from_dict(data)


def effects_from_dicts(items: Iterable[Mapping[str, Any]]) -> tuple[Effect, ...]:
    return tuple(effect_from_dict(d) for d in items)


def catalogue() -> list[dict[str, Any]]:
    """JSON-able description of every effect (name, description, parameters ...), by name."""
    return [EFFECTS[k].schema() for k in sorted(EFFECTS)]
