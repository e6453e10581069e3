"""The :class:`Effect` base class: a frozen physical mechanism with declared parameters.

An effect is an immutable object with its own named parameters (SI suffixes),
a unique ``name`` that prefixes its fittable parameters
(``frame_torsional_compliance.stiffness_Nm_per_rad``), the extra degrees of
freedom and states it adds, and a list of *contributions*
(:mod:`ttw_core.effects.contributions`): declarations of what it adds to the
equations of motion (an optional coupled degree of freedom of the generated
multibody model, a relative steer impedance, tyre-lag states, a nonlinear
generalised force). The model assembles the contributions; an effect never
reaches into the model. Zero strength (:meth:`Effect.zero_strength`)
reproduces the base model.

Parameters are declared as a class attribute ``parameters`` of
:class:`Parameter` (unit, default, bounds, description, source). Values are
validated on construction: unknown names, non-numbers, NaN/inf and values
outside the bounds raise :class:`EffectParameterError` (a ``ValueError``) naming
the prefixed parameter. A default of ``None`` means "take the value from the
model's parameter set" (e.g. the relaxation lengths of
``tyre_relaxation_lag``); :meth:`Effect.resolved` substitutes it.

Example
-------
>>> from ttw_core.effects import get_effect
>>> eff = get_effect("frame_torsional_compliance")(stiffness_Nm_per_rad=1.5e5)
>>> eff.stiffness_Nm_per_rad
150000.0
>>> eff.fittable_parameters()[:2]
('frame_torsional_compliance.stiffness_Nm_per_rad', 'frame_torsional_compliance.damping_Nms_per_rad')
>>> eff.fit_parameters()[0].unit, eff.fit_parameters()[0].upper
('N m/rad', 1000000000000.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, Mapping


class EffectParameterError(ValueError):
    """An effect parameter value that is unknown, not finite or out of its bounds."""


@dataclass(frozen=True)
class Parameter:
    """Declaration of one effect parameter.

    Attributes
    ----------
    name : field name with its SI unit suffix, e.g. ``stiffness_Nm_per_rad``.
    unit : SI unit string, e.g. ``"N m/rad"``.
    default : default value [unit], or None = "from the model's parameter set".
    lower, upper : bounds [unit] (``-inf``/``inf`` for none); a least-squares fit
        may vary the parameter within them.
    description : one sentence a user reads.
    lower_inclusive, upper_inclusive : whether the bound itself is allowed.
    source : where the default comes from (paper, table) or "assumption".
    fittable : whether a fit should vary it (False for numerical choices and switches,
        e.g. a regularisation width, or a parameter whose None means "off").
    """

    name: str
    unit: str
    default: float | None
    lower: float
    upper: float
    description: str
    lower_inclusive: bool = True
    upper_inclusive: bool = True
    source: str | None = None
    fittable: bool = True

    @property
    def optional(self) -> bool:
        """True when None is allowed (meaning: take the value from the parameter set)."""
        return self.default is None

    def check(self, value: Any, qualified: str) -> float | None:
        """Validated value (float) or None; raises :class:`EffectParameterError` naming ``qualified``."""
        if value is None:
            if self.optional:
                return None
            raise EffectParameterError(f"{qualified}: a value is required [{self.unit}]")
        if isinstance(value, bool) or not isinstance(value, (int, float)) and not hasattr(value, "__float__"):
            raise EffectParameterError(f"{qualified}: expected a number [{self.unit}], got {value!r}")
        try:
            x = float(value)
        except (TypeError, ValueError):
            raise EffectParameterError(f"{qualified}: expected a number [{self.unit}], got {value!r}") from None
        if not math.isfinite(x):
            raise EffectParameterError(f"{qualified} must be finite, got {x} [{self.unit}]")
        lo_ok = x >= self.lower if self.lower_inclusive else x > self.lower
        hi_ok = x <= self.upper if self.upper_inclusive else x < self.upper
        if not (lo_ok and hi_ok):
            raise EffectParameterError(
                f"{qualified} = {x:.6g} {self.unit} is outside its bounds {self.bounds_text()}")
        return x

    def bounds_text(self) -> str:
        lo = "[" if self.lower_inclusive else "("
        hi = "]" if self.upper_inclusive else ")"
        return f"{lo}{self.lower:.6g}, {self.upper:.6g}{hi} {self.unit}"

    def to_dict(self) -> dict[str, Any]:
        """JSON-able description (bounds +-inf become None)."""
        def fin(x: float) -> float | None:
            return x if math.isfinite(x) else None
        return {"name": self.name, "unit": self.unit, "default": self.default, "lower": fin(self.lower),
                "upper": fin(self.upper), "lower_inclusive": self.lower_inclusive,
                "upper_inclusive": self.upper_inclusive, "description": self.description,
                "source": self.source, "fittable": self.fittable}


@dataclass(frozen=True)
class FitParameter:
    """One fittable effect parameter, named with its effect's prefix.

    ``value`` is the effect's current value (None if it is "from the parameter
    set" and no parameter set was given to resolve it).
    """

    name: str
    value: float | None
    default: float | None
    lower: float
    upper: float
    unit: str
    description: str
    lower_inclusive: bool = True
    upper_inclusive: bool = True

    @property
    def effect_name(self) -> str:
        return self.name.split(".", 1)[0]

    @property
    def parameter_name(self) -> str:
        return self.name.split(".", 1)[1]


class Effect:
    """Base class of every physical effect (frozen; compare and hash by name and values).

    Subclasses set the class attributes below and implement :meth:`contributions`.

    Class attributes
    ----------------
    name : registry identifier, also the prefix of the fittable parameters.
    description : one paragraph a user reads in the API (mechanism, assumptions, references).
    parameters : tuple of :class:`Parameter`.
    linear : False when the mechanism is nonlinear (then its linear contribution is
        either absent or an explicitly stated equivalent; see the effect's description).
    applies_to : names of the models that can assemble this effect.
    zero_strength_values : parameter values at which the effect reproduces the base model.
    """

    name: ClassVar[str]
    description: ClassVar[str]
    parameters: ClassVar[tuple[Parameter, ...]] = ()
    linear: ClassVar[bool] = True
    applies_to: ClassVar[tuple[str, ...]] = ("sharp71_equivalent",)
    zero_strength_values: ClassVar[Mapping[str, float | None]] = {}
    #: Degrees of freedom this effect adds (after the base coordinates).
    extra_dof_names: ClassVar[tuple[str, ...]] = ()
    extra_dof_units: ClassVar[tuple[str, ...]] = ()
    #: First-order states this effect may add (after q and q').
    extra_state_names: ClassVar[tuple[str, ...]] = ()
    extra_state_units: ClassVar[tuple[str, ...]] = ()

    __slots__ = ("_values",)

    def __init__(self, **values: Any):
        cls = type(self)
        specs = {p.name: p for p in cls.parameters}
        unknown = sorted(set(values) - set(specs))
        if unknown:
            raise EffectParameterError(
                f"{cls.name}: unknown parameter(s) {unknown}; parameters are {sorted(specs)}")
        checked = {}
        for p in cls.parameters:
            raw = values[p.name] if p.name in values else p.default
            checked[p.name] = p.check(raw, f"{cls.name}.{p.name}")
        object.__setattr__(self, "_values", checked)
        self._validate()

    def _validate(self) -> None:
        """Cross-parameter checks of a subclass (raise EffectParameterError naming the parameter)."""

    # -- immutability and identity ------------------------------------------------------
    def __setattr__(self, key: str, value: Any) -> None:
        raise AttributeError(f"{type(self).__name__} is frozen; use with_values(...)")

    def __delattr__(self, key: str) -> None:
        raise AttributeError(f"{type(self).__name__} is frozen")

    def __getattr__(self, key: str) -> Any:
        # only called when normal lookup fails: parameter values read as attributes
        values = object.__getattribute__(self, "_values")
        try:
            return values[key]
        except KeyError:
            raise AttributeError(f"{type(self).__name__} has no attribute or parameter {key!r}") from None

    def __eq__(self, other: object) -> bool:
        return type(other) is type(self) and other._values == self._values  # type: ignore[attr-defined]

    def __hash__(self) -> int:
        return hash((type(self).name, tuple(sorted(self._values.items()))))

    def __repr__(self) -> str:
        body = ", ".join(f"{k}={v!r}" for k, v in self._values.items())
        return f"{type(self).__name__}({body})"

    def __reduce__(self):
        return (_rebuild, (type(self), dict(self._values)))

    # -- values -------------------------------------------------------------------------
    @property
    def values(self) -> dict[str, float | None]:
        """Parameter values (a copy), in declaration order."""
        return dict(self._values)

    def with_values(self, **values: Any) -> "Effect":
        """A new effect with some parameters replaced (re-validated)."""
        merged = dict(self._values)
        merged.update(values)
        return type(self)(**merged)

    @classmethod
    def zero_strength(cls) -> "Effect":
        """The effect at zero strength (or infinite stiffness): reproduces the base model.

        See each effect's description for what "base" means for it; the stiffness
        effects use a stiffness at the top of their bounds (the base model is
        recovered to ~1e-9 relative in the eigenvalues), the tyre-lag effects a
        zero relaxation length (the base model *with zero relaxation length*:
        the quasi-static lag of Appendix 2 has no exact zero-strength form).
        """
        return cls(**dict(cls.zero_strength_values))

    @classmethod
    def parameter(cls, name: str) -> Parameter:
        for p in cls.parameters:
            if p.name == name:
                return p
        raise KeyError(f"{cls.name}: unknown parameter {name!r}; parameters are {[p.name for p in cls.parameters]}")

    def resolved(self, params: Any) -> "Effect":
        """The effect with every None ("from the parameter set") replaced by its value in ``params``."""
        if all(v is not None for v in self._values.values()):
            return self
        fill = self._defaults_from(params)
        merged = dict(self._values)
        for k, v in merged.items():
            if v is None and k in fill:
                merged[k] = fill[k]
        return type(self)(**merged)

    def _defaults_from(self, params: Any) -> dict[str, float]:
        """Values of the None-default parameters taken from a parameter set (subclasses).

        Parameters whose None means "off" (not "from the parameter set") are
        left out and stay None.
        """
        return {}

    def fittable_parameters(self) -> tuple[str, ...]:
        """Prefixed names of the parameters a fit may vary, e.g. ``'rider_lean.mass_kg'``.

        Parameters declared ``fittable=False`` (numerical choices, switches) are
        left out; details in :meth:`fit_parameters`.
        """
        return tuple(f"{self.name}.{p.name}" for p in type(self).parameters if p.fittable)

    def fit_parameters(self, params: Any = None) -> tuple[FitParameter, ...]:
        """Every parameter with its prefixed name, value, default, bounds and unit.

        With ``params`` (the model's parameter set) "from the parameter set"
        values are resolved; without it they are reported as None.
        """
        eff = self.resolved(params) if params is not None else self
        return tuple(FitParameter(f"{self.name}.{p.name}", eff._values[p.name], p.default, p.lower, p.upper,
                                  p.unit, p.description, p.lower_inclusive, p.upper_inclusive)
                     for p in type(self).parameters if p.fittable)

    # -- serialisation ------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """``{"name": ..., "parameters": {...}}`` (JSON-able; None = from the parameter set)."""
        return {"name": self.name, "parameters": dict(self._values)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Effect":
        """Inverse of :meth:`to_dict` (``ttw_core.effects.effect_from_dict`` picks the class by name)."""
        if not isinstance(data, Mapping):
            raise EffectParameterError(f"effect: expected a mapping with 'name' and 'parameters', got {data!r}")
        extra = sorted(set(data) - {"name", "parameters"})
        if extra:
            raise EffectParameterError(f"effect: unknown key(s) {extra}; expected 'name' and 'parameters'")
        name = data.get("name")
        if cls is Effect:
            raise TypeError("Effect.from_dict needs an effect class; ttw_core.effects.effect_from_dict finds it by name")
        target = cls
        if name is not None and name != cls.name:
            raise EffectParameterError(f"effect name {name!r} does not match {cls.name!r}")
        params = data.get("parameters") or {}
        if not isinstance(params, Mapping):
            raise EffectParameterError(f"{target.name}.parameters: expected a mapping, got {params!r}")
        return target(**dict(params))

    @classmethod
    def schema(cls) -> dict[str, Any]:
        """JSON-able description of the effect class (for the API's effect catalogue)."""
        return {"name": cls.name, "description": cls.description, "linear": cls.linear,
                "applies_to": list(cls.applies_to), "extra_dof_names": list(cls.extra_dof_names),
                "extra_state_names": list(cls.extra_state_names),
                "parameters": [p.to_dict() for p in cls.parameters]}

    # -- physics ------------------------------------------------------------------------
    @property
    def has_linear_contribution(self) -> bool:
        """Whether the effect changes the linear model (``state_matrices``)."""
        return any(getattr(c, "path", "both") in ("both", "linear") for c in self.contributions())

    def contributions(self) -> tuple[Any, ...]:
        """What the effect adds to the equations of motion (see :mod:`.contributions`)."""
        raise NotImplementedError


def _rebuild(cls: type[Effect], values: dict[str, Any]) -> Effect:
    return cls(**values)


def register(cls: type[Effect]) -> type[Effect]:
    """Class decorator checking an effect class's declaration where it is defined: an identifier
    name, parameters declared once, ``zero_strength_values`` naming declared parameters, defaults
    and zero strength that validate. It adds the class to no table: the registry is the explicit
    table of :mod:`ttw_core.effects.registry`."""
    name = getattr(cls, "name", None)
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"effect class {cls.__name__}: name must be an identifier, got {name!r}")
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
    return cls
