"""Turning (model, preset, overrides) or a stored vehicle into a validated parameter set, and
building its core model once.

Errors name the field the client sent (``["body", "parameters", "castor_trail_m"]``). A request
enters this module once (:func:`resolve_spec`); the :class:`Resolved` it returns carries the
validated set, its canonical JSON (the cache key's part) and, through :func:`model_of`, the
built model (cached by that key), down to the computation.
"""

from __future__ import annotations

import json
import threading
from collections import OrderedDict
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any, Sequence

from pydantic import ValidationError
from sqlalchemy.orm import Session

from ttw_core.effects import EffectParameterError, effect_from_dict, effects_from_dicts
from ttw_core.models import MODELS, build_model, get_model_class
from ttw_core.models.base import Model
from ttw_core.params.base import ParameterSet
from ttw_core.params.presets import PRESETS

from ..db.models import Vehicle
from .errors import InvalidRequest, NotFound, pydantic_errors
from .tasks import Task, canonical_json


@dataclass(frozen=True)
class Resolved:
    """A model name, its validated parameters (``parameters_json``: the full set as JSON)
    and its enabled effects (``effects``: ``[{"name", "parameters"}]``, validated)."""

    model: str
    params: ParameterSet
    vehicle_id: int | None = None
    parameters_json: dict[str, Any] = field(default=None, compare=False)  # type: ignore[assignment]
    parameters_canonical: str = field(default=None, compare=False, repr=False)  # type: ignore[assignment]
    #: The set without what no model reads (``uncertainty``): the parameters of analysis and
    #: simulation tasks, so that declaring an uncertainty does not split their cache.
    model_parameters_json: dict[str, Any] = field(default=None, compare=False, repr=False)  # type: ignore[assignment]
    model_parameters_canonical: str = field(default=None, compare=False, repr=False)  # type: ignore[assignment]
    effects: tuple[dict[str, Any], ...] = ()
    version: int | None = None

    def build(self) -> Model:
        """The core model with its effects (built once per parameter key, see :func:`model_of`)."""
        return model_of(self.model, self.model_parameters_canonical, self.effects, self.params)

    def task(self, kind: str, inputs: dict[str, Any]) -> Task:
        """The task of a computation on this vehicle, carrying the built model. The effects join
        the inputs only when there are any (so keys of effect-free requests do not change)."""
        inputs = {**inputs, "effects": list(self.effects)} if self.effects else inputs
        return Task(kind, self.model, self.model_parameters_json, inputs, self.model_parameters_canonical,
                    built=self.build())

    def __post_init__(self) -> None:
        if self.parameters_json is None:
            object.__setattr__(self, "parameters_json", self.params.model_dump(mode="json"))
        if self.parameters_canonical is None:
            object.__setattr__(self, "parameters_canonical", canonical_json(self.parameters_json))
        if self.model_parameters_json is None:
            physical = {k: v for k, v in self.parameters_json.items() if k != "uncertainty"}
            object.__setattr__(self, "model_parameters_json", physical)
            object.__setattr__(self, "model_parameters_canonical", canonical_json(physical))


# -- built models, cached by their parameter key ---------------------------------------------

#: Most models kept built (a model is small: its parameter set and a few cached matrices).
MODEL_CACHE_ENTRIES = 128
_MODELS: OrderedDict[tuple[str, str, str], Model] = OrderedDict()
_MODELS_LOCK = threading.Lock()


def model_of(model: str, parameters_canonical: str, effects: Sequence[dict[str, Any]] = (),
             params: ParameterSet | None = None) -> Model:
    """The core model of (model name, canonical parameter JSON, effects), built once and kept.

    ``params`` is the validated set when the caller has it; otherwise (a job rebuilt from its
    stored task) the JSON is validated here, and a set that no longer validates is a 422."""
    key = (model, parameters_canonical, canonical_json(list(effects)))
    with _MODELS_LOCK:
        built = _MODELS.get(key)
        if built is not None:
            _MODELS.move_to_end(key)
            return built
    try:
        if params is None:
            params = get_model_class(model).parameter_class.model_validate(json.loads(parameters_canonical))
        built = build_model(model, params, effects_from_dicts(effects) if effects else ())
    except ValidationError as exc:
        raise InvalidRequest(pydantic_errors(exc, ["body", "parameters"])) from None
    except (ValueError, TypeError, ArithmeticError) as exc:
        raise InvalidRequest.at(["body", "parameters"], str(exc)) from None
    with _MODELS_LOCK:
        _MODELS[key] = built
        while len(_MODELS) > MODEL_CACHE_ENTRIES:
            _MODELS.popitem(last=False)
    return built


def task_model(task: Task) -> Model:
    """The model of a task: the one its request built, or the cached one of its parameter key."""
    if task.built is not None:
        return task.built
    return model_of(task.model, task.parameters_canonical or canonical_json(task.parameters),
                    task.inputs.get("effects") or ())


def build_with_effects(model: str, params: ParameterSet, effects: Sequence[dict[str, Any]] = ()) -> Model:
    """The core model of a validated set (for the stored vehicle versions of the validation loop)."""
    return model_of(model, canonical_json(params.model_dump(mode="json")), effects, params)


def resolve_parameters(model: str | None, preset: str | None, overrides: dict[str, Any] | None,
                       *, loc: Sequence[str | int] = ("body",)) -> Resolved:
    """Validate a model/preset/overrides triple (422 naming the field otherwise).

    Memoised on the sorted JSON of the overrides (parameter sets are immutable), so the repeated
    requests a cache serves do not re-validate the same set; a NaN is kept in that key, so that
    the validation names its field."""
    return _resolve_memo(model, preset, json.dumps(overrides or {}, sort_keys=True, separators=(",", ":")), tuple(loc))


@lru_cache(maxsize=512)
def _resolve_memo(model: str | None, preset: str | None, overrides_json: str, loc: tuple) -> Resolved:
    return _resolve(model, preset, json.loads(overrides_json), loc)


def _resolve(model: str | None, preset: str | None, overrides: dict[str, Any] | None, loc_: tuple) -> Resolved:
    loc = list(loc_)
    if preset is not None:
        if preset not in PRESETS:
            raise InvalidRequest.at([*loc, "preset"], f"unknown preset {preset!r}; known presets: {sorted(PRESETS)}")
        p = PRESETS[preset]
        if model is not None and model != p.model:
            raise InvalidRequest.at([*loc, "model"], f"preset {preset!r} is for model {p.model!r}, not {model!r}")
        model = p.model
    if model is None:
        raise InvalidRequest.at([*loc, "model"], "give a model or a preset")
    if model not in MODELS:
        raise InvalidRequest.at([*loc, "model"], f"unknown model {model!r}; known models: {sorted(MODELS)}")
    cls = get_model_class(model)
    try:
        if preset is not None:
            params = PRESETS[preset].params.with_overrides(overrides or {})
        else:
            params = cls.parameter_class.model_validate(overrides or {})
    except ValidationError as exc:
        raise InvalidRequest(pydantic_errors(exc, [*loc, "parameters"])) from None
    except (ValueError, TypeError, ArithmeticError) as exc:  # a validator that raised outside pydantic
        raise InvalidRequest.at([*loc, "parameters"], str(exc)) from None
    return Resolved(model, params)


def validate_effects(model: str, items: Sequence[Any] | None, loc: Sequence[str | int] = ("body", "effects")
                     ) -> tuple[dict[str, Any], ...]:
    """Effects as validated, canonical JSON dicts (422 naming the effect and parameter otherwise)."""
    if not items:
        return ()
    out = []
    names = []
    for i, item in enumerate(items):
        data = item.model_dump() if hasattr(item, "model_dump") else {"name": item} if isinstance(item, str) else dict(item)
        try:
            eff = effect_from_dict(data)
        except KeyError as exc:
            raise InvalidRequest.at([*loc, i, "name"], str(exc.args[0] if exc.args else exc)) from None
        except (EffectParameterError, ValueError, TypeError) as exc:
            raise InvalidRequest.at([*loc, i, "parameters"], str(exc)) from None
        if model not in getattr(eff, "applies_to", (model,)):
            raise InvalidRequest.at([*loc, i, "name"], f"effect {eff.name!r} does not apply to model {model!r}")
        if eff.name in names:
            raise InvalidRequest.at([*loc, i, "name"], f"effect {eff.name!r} given twice")
        names.append(eff.name)
        out.append(eff.to_dict())
    return tuple(out)


def resolve_vehicle(session: Session, vehicle_id: int, *, loc: Sequence[str | int] = ("body", "vehicle_id")) -> Resolved:
    """Parameters of a stored vehicle (404 if unknown)."""
    vehicle = session.get(Vehicle, vehicle_id)
    if vehicle is None:
        raise NotFound("vehicle", vehicle_id)
    if vehicle.model not in MODELS:
        raise InvalidRequest.at(list(loc), f"vehicle {vehicle_id} uses model {vehicle.model!r}, which this build does not have")
    try:
        params = get_model_class(vehicle.model).parameter_class.model_validate(vehicle.parameters)
    except ValidationError as exc:
        raise InvalidRequest([{**e, "msg": f"stored parameters of vehicle {vehicle_id} are no longer valid: {e['msg']}"}
                              for e in pydantic_errors(exc, list(loc))]) from None
    return Resolved(vehicle.model, params, vehicle.id, effects=tuple(vehicle.effects or ()),
                    version=vehicle.version)


def resolve_spec(session: Session, spec: Any) -> Resolved:
    """A request with ``vehicle_id`` or inline ``model``/``preset``/``parameters``/``effects``."""
    if spec.vehicle_id is not None:
        return resolve_vehicle(session, spec.vehicle_id)
    resolved = resolve_parameters(spec.model, spec.preset, spec.parameters)
    effects = validate_effects(resolved.model, getattr(spec, "effects", None))
    return replace(resolved, effects=effects) if effects else resolved


def plausibility_warnings(model: str, parameters: dict[str, Any]) -> list[dict[str, Any]]:
    """``[{fields, message}]`` of ``params.plausibility()`` for a stored (already validated) set.

    A set that no longer validates (e.g. stored before a bound tightened) gives one warning naming
    the fields instead of failing the read."""
    try:
        cls = get_model_class(model).parameter_class
        params = cls.model_validate(parameters)
    except KeyError:
        return []
    except (ValidationError, ValueError) as exc:
        errors = exc.errors() if isinstance(exc, ValidationError) else []
        fields = [".".join(str(p) for p in e.get("loc", ())) for e in errors] or []
        return [{"fields": fields, "message": f"the stored parameter set no longer validates: {exc}"[:500]}]
    check = getattr(params, "plausibility", None)
    return [w.to_dict() for w in check()] if callable(check) else []
