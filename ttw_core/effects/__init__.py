"""Registry of physical effects (Issue 6, part 2).

Each effect is a documented physical mechanism with named parameters (units,
defaults, bounds) that a user adds to a model::

    >>> from ttw_core.effects import EFFECTS, get_effect
    >>> from ttw_core.models import build_model
    >>> from ttw_core.params.presets import get_preset
    >>> sorted(EFFECTS)[:3]
    ['frame_lateral_compliance', 'frame_torsional_compliance', 'rider_arms']
    >>> p = get_preset("ttw_ct29").params
    >>> model = build_model("sharp71_equivalent", p, effects=[get_effect("tyre_relaxation_lag")()])
    >>> model.state_names[-2:]
    ('front_slip_lagged', 'rear_slip_lagged')

Fitting helpers: :func:`fittable_parameters` lists the prefixed names of every
parameter of a tuple of effects (``frame_torsional_compliance.stiffness_Nm_per_rad``),
:func:`fit_parameters` the same as records with value, bounds and unit, and
:func:`with_parameter_values` returns new effects with some of them replaced.
"""

from __future__ import annotations

from typing import Any, Iterable, Mapping, Sequence

from .base import Effect, EffectParameterError, FitParameter, Parameter

EFFECTS: dict[str, type[Effect]] = {}


def register(cls: type[Effect]) -> type[Effect]:
    """Class decorator adding an effect class to the registry (names unique)."""
    name = getattr(cls, "name", None)
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"effect class {cls.__name__}: name must be an identifier, got {name!r}")
    if name in EFFECTS and EFFECTS[name] is not cls:
        raise ValueError(f"effect name {name!r} registered twice")
    seen = set()
    for p in cls.parameters:
        if p.name in seen:
            raise ValueError(f"effect {name!r}: parameter {p.name!r} declared twice")
        seen.add(p.name)
    bad = sorted(set(cls.zero_strength_values) - seen)
    if bad:
        raise ValueError(f"effect {name!r}: zero_strength_values name unknown parameters {bad}")
    cls()                    # the defaults must validate
    cls.zero_strength()      # and so must zero strength
    EFFECTS[name] = cls
    return cls


def get_effect(name: str) -> type[Effect]:
    """Effect class by registry name (KeyError listing the known names otherwise)."""
    try:
        return EFFECTS[name]
    except KeyError:
        raise KeyError(f"unknown effect {name!r}; known effects: {sorted(EFFECTS)}") from None


def effect_from_dict(data: Mapping[str, Any]) -> Effect:
    """Build an effect from ``{"name": ..., "parameters": {...}}`` (the REST layer's form)."""
    return Effect.from_dict(data)


def effects_from_dicts(items: Iterable[Mapping[str, Any]]) -> tuple[Effect, ...]:
    return tuple(effect_from_dict(d) for d in items)


def catalogue() -> list[dict[str, Any]]:
    """JSON-able description of every registered effect (name, description, parameters ...)."""
    return [EFFECTS[k].schema() for k in sorted(EFFECTS)]


def _check_unique(effects: Sequence[Effect]) -> None:
    names = [e.name for e in effects]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"effects: names must be unique (prefix collision), got {dup}")


def fittable_parameters(effects: Sequence[Effect]) -> tuple[str, ...]:
    """Prefixed names of all parameters of ``effects`` (ValueError on a prefix collision)."""
    _check_unique(effects)
    return tuple(n for e in effects for n in e.fittable_parameters())


def fit_parameters(effects: Sequence[Effect], params: Any = None) -> tuple[FitParameter, ...]:
    """All parameters of ``effects`` as :class:`FitParameter` records (value, bounds, unit).

    ``params`` (the model's parameter set) resolves "from the parameter set"
    defaults. Raises ValueError when two effects share a name (prefix collision).
    """
    _check_unique(effects)
    return tuple(f for e in effects for f in e.fit_parameters(params))


def with_parameter_values(effects: Sequence[Effect], values: Mapping[str, float]) -> tuple[Effect, ...]:
    """New effects with the prefixed parameters in ``values`` replaced.

    >>> eff = (get_effect("frame_torsional_compliance")(),)
    >>> with_parameter_values(eff, {"frame_torsional_compliance.stiffness_Nm_per_rad": 1e5})[0].stiffness_Nm_per_rad
    100000.0
    """
    by_name = {e.name: e for e in effects}
    changes: dict[str, dict[str, float]] = {}
    for key, val in values.items():
        eff_name, sep, par = key.partition(".")
        if not sep or eff_name not in by_name:
            raise KeyError(f"{key!r}: not a prefixed parameter of the effects {sorted(by_name)}")
        by_name[eff_name].parameter(par)  # KeyError naming it if unknown
        changes.setdefault(eff_name, {})[par] = val
    return tuple(e.with_values(**changes[e.name]) if e.name in changes else e for e in effects)


# Registration happens on import of the effect modules.
from . import frame_lateral_compliance as _flc  # noqa: E402,F401
from . import frame_torsional_compliance as _ftc  # noqa: E402,F401
from . import rider_arms as _ra  # noqa: E402,F401
from . import rider_lean as _rl  # noqa: E402,F401
from . import speed_dependent_steering_damping as _sd  # noqa: E402,F401
from . import steering_coulomb_friction as _cf  # noqa: E402,F401
from . import tyre_carcass_compliance as _tcc  # noqa: E402,F401
from . import tyre_relaxation_lag as _trl  # noqa: E402,F401

__all__ = ["EFFECTS", "register", "get_effect", "effect_from_dict", "effects_from_dicts", "catalogue",
           "fittable_parameters", "fit_parameters", "with_parameter_values", "Effect", "Parameter", "FitParameter",
           "EffectParameterError"]
