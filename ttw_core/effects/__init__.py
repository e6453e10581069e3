"""Physical effects and their registry (the explicit table of :mod:`ttw_core.effects.registry`).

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

from typing import Any, Mapping, Sequence

from .base import Effect, EffectParameterError, FitParameter, Parameter
from .registry import EFFECTS, catalogue, effect_from_dict, effects_from_dicts, get_effect, register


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


__all__ = ["EFFECTS", "register", "get_effect", "effect_from_dict", "effects_from_dicts", "catalogue",
           "fittable_parameters", "fit_parameters", "with_parameter_values", "Effect", "Parameter", "FitParameter",
           "EffectParameterError"]
