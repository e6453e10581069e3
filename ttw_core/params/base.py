"""Common machinery for parameter sets: frozen, strict, finite pydantic models.

Every field carries its unit and, where the paper has one, its symbol and source
(``json_schema_extra``), so the JSON schema served by the API is the single
definition of each parameter's name, unit and bounds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator
from pydantic_core import InitErrorDetails, PydanticCustomError

#: Names that changed: old -> new. One spelling of castor (not caster); the newton keeps its
#: capital N (``_Nm``, never ``_nm``, which reads as nanometres). A set or a request given an old
#: name is refused at that name with what it is called now (:func:`refuse_renamed`).
RENAMED: dict[str, str] = {
    "caster_angle_rad": "castor_angle_rad",
    "peak_nm": "peak_Nm",
    "peak_nm_se": "peak_Nm_se",
    "torque_nm": "torque_Nm",
    "steer_torque_nm": "steer_torque_Nm",
}


def renamed_hint(name: str) -> str:
    """``" (renamed to castor_angle_rad)"`` when the last part of a (dotted) name is an old name, else "".

    >>> renamed_hint("caster_angle_rad"), renamed_hint("castor_trail_m")
    (' (renamed to castor_angle_rad)', '')
    """
    head, _, leaf = str(name).rpartition(".")
    new = RENAMED.get(leaf)
    return "" if new is None else f" (renamed to {head + '.' if head else ''}{new})"


def refuse_renamed(model: type[BaseModel], data: Any) -> None:
    """Raise a ``pydantic.ValidationError`` with one ``renamed`` item at each old key of ``data``
    whose new name is a field of ``model`` (:data:`RENAMED`). Called from a ``mode="before"``
    validator, so the items sit at the old keys' locations (``["body", "parameters",
    "caster_angle_rad"]`` in a request), instead of pydantic's "extra inputs are not permitted"
    there plus "field required" at the new name.

    >>> from pydantic import BaseModel
    >>> class Pulse(BaseModel):
    ...     peak_Nm: float
    >>> try:
    ...     refuse_renamed(Pulse, {"peak_nm": 20.0})
    ... except ValidationError as exc:
    ...     [(e["loc"], e["msg"], e["type"]) for e in exc.errors()]
    [(('peak_nm',), 'renamed to peak_Nm', 'renamed')]
    """
    if not isinstance(data, dict):
        return
    items = [InitErrorDetails(type=PydanticCustomError("renamed", "renamed to {new}", {"new": new}),
                              loc=(old,), input=data[old])
             for old, new in RENAMED.items() if old in data and new in model.model_fields]
    if items:
        raise ValidationError.from_exception_data(model.__name__, items)


def param(default: Any, *, unit: str, description: str, symbol: str | None = None,
          source: str | None = None, **constraints: Any) -> Any:
    """A documented parameter field.

    Parameters
    ----------
    default : default value (SI).
    unit : SI unit, e.g. ``"kg m^2"``.
    description : what it is.
    symbol : the paper's symbol (e.g. ``"e1"``).
    source : where the value comes from (e.g. ``"Amati 2011 Table 4"``).
    constraints : pydantic bounds (``gt``, ``ge``, ``lt``, ``le``).
    """
    extra: dict[str, Any] = {"unit": unit}
    if symbol is not None:
        extra["symbol"] = symbol
    if source is not None:
        extra["source"] = source
    text = f"{description} [{unit}]"
    if symbol:
        text += f" (symbol {symbol})"
    return Field(default, description=text, json_schema_extra=extra, **constraints)


@dataclass(frozen=True)
class PlausibilityWarning:
    """A parameter set that is physically possible but unusual (returned, never raised).

    ``fields`` are the parameter names involved (dotted for nested sets), ``message``
    says what is unusual, with the numbers.
    """

    fields: tuple[str, ...]
    message: str

    def to_dict(self) -> dict[str, Any]:
        return {"fields": list(self.fields), "message": self.message}


class ParameterSet(BaseModel):
    """Base class: immutable, unknown keys rejected, NaN/inf rejected."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False,
                              validate_default=True)

    @model_validator(mode="before")
    @classmethod
    def _refuse_renamed(cls, data: Any) -> Any:
        refuse_renamed(cls, data)
        return data

    def plausibility(self) -> tuple[PlausibilityWarning, ...]:
        """Warnings for a possible but unusual set (radii of gyration, proportions).

        Impossible sets are rejected when the set is built (``ValueError`` naming the
        fields); this reports what is merely implausible. The base class has none.
        """
        return ()

    def with_overrides(self, overrides: dict[str, Any] | None = None, /, **kwargs: Any):
        """Return a new, re-validated set with some fields replaced.

        Nested parameter sets accept partial dicts (merged recursively).
        Raises ``pydantic.ValidationError`` naming the offending field.
        """
        changes = dict(overrides or {})
        changes.update(kwargs)
        data = self.model_dump()
        _deep_merge(data, changes)
        return type(self).model_validate(data)

    @classmethod
    def field_units(cls) -> dict[str, str]:
        """Map field name -> unit string (nested sets are not expanded)."""
        out = {}
        for name, info in cls.model_fields.items():
            extra = info.json_schema_extra or {}
            if isinstance(extra, dict) and "unit" in extra:
                out[name] = str(extra["unit"])
        return out


class VehicleParameters(ParameterSet):
    """A whole vehicle's parameter set (what a model is built from).

    ``uncertainty`` declares which parameters are uncertain: a map from a float
    field's name (dotted for a nested set, e.g. ``"tyre_shape.side_force_shape"``)
    to its standard deviation, in the field's own unit. Recalibration candidates
    of the validation loop use it as a Gaussian prior (:mod:`ttw_core.validation`).
    It does not change any model.
    """

    uncertainty: dict[str, float] = Field(
        default_factory=dict,
        description="Standard deviation of each uncertain parameter, in the parameter's own unit "
                    "(keys: field names, dotted for nested sets)")

    @classmethod
    def physical_fields(cls) -> dict[str, Any]:
        """``model_fields`` without ``uncertainty`` (the fields a model reads)."""
        return {k: v for k, v in cls.model_fields.items() if k != "uncertainty"}

    @model_validator(mode="after")
    def _check_uncertainty(self):
        for key, sd in self.uncertainty.items():
            if not (math.isfinite(sd) and sd > 0):
                raise ValueError(f"uncertainty[{key!r}]: the standard deviation must be a finite number > 0, got {sd!r}")
            owner: Any = self
            parts = key.split(".")
            for part in parts[:-1]:
                owner = getattr(owner, part, None)
                if not isinstance(owner, ParameterSet):
                    raise ValueError(f"uncertainty[{key!r}]: {part!r} is not a nested parameter set")
            leaf = parts[-1]
            value = getattr(owner, leaf, None) if leaf in type(owner).model_fields else None
            if leaf == "uncertainty" or isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"uncertainty[{key!r}]: no numeric parameter of that name{renamed_hint(key)}")
        return self


def _deep_merge(base: dict, changes: dict) -> None:
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            _deep_merge(base[key], value)
        else:
            base[key] = value


def check_inertia_tensor(name: str, Ixx: float, Iyy: float, Izz: float, Ixz: float = 0.0) -> None:
    """Reject a central inertia tensor that no rigid body can have.

    The tensor ``[[Ixx, 0, Ixz], [0, Iyy, 0], [Ixz, 0, Izz]]`` (a body symmetric
    about its xz plane) must be positive definite and its principal moments
    must satisfy the triangle inequality (each <= sum of the other two).

    Raises
    ------
    ValueError naming ``name`` and the violated condition.
    """
    tensor = np.array([[Ixx, 0.0, Ixz], [0.0, Iyy, 0.0], [Ixz, 0.0, Izz]])
    principal = np.linalg.eigvalsh(tensor)
    if principal[0] <= 0.0:
        raise ValueError(f"{name}: inertia tensor is not positive definite (principal moments {principal.round(6).tolist()})")
    tol = 1e-9 * principal.sum()
    for i in range(3):
        others = principal.sum() - principal[i]
        if principal[i] > others + tol:
            raise ValueError(
                f"{name}: principal moments {principal.round(6).tolist()} violate the triangle inequality "
                f"({principal[i]:.6g} > {others:.6g})")
