"""Study parameters: names checked against a vehicle's parameter class, grid axes and
declared distributions, and the parameter sets they produce.

A study names the parameters it changes by their field names in the vehicle's
parameter class (dotted for a nested set, e.g. ``"tyre_shape.side_force_shape"``).
Each name is resolved once, to a :class:`FieldBounds` (its unit and the field's own
``gt``/``ge``/``lt``/``le`` constraints), and every range or distribution is checked
against those bounds before any computation starts, so a bad request fails with a
``ValueError`` naming the parameter rather than with a failed sample.

>>> from ttw_core.params.ttw import EquivalentMotorcycleParameters
>>> b = resolve_field(EquivalentMotorcycleParameters, "castor_trail_m")
>>> (b.unit, b.lower, b.lower_inclusive, b.upper)
('m', -0.2, False, 0.5)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal, Mapping, Sequence

import numpy as np
import scipy.stats

from ..params.base import ParameterSet, renamed_hint

DistributionKind = Literal["normal", "uniform", "truncated_normal"]
#: A normal distribution must keep its mean +- this many standard deviations inside the
#: field's bounds (otherwise declare it truncated).
NORMAL_BOUND_SIGMAS = 6.0


@dataclass(frozen=True)
class FieldBounds:
    """A numeric field of a parameter class: dotted name, unit and its declared bounds [the field's unit]."""

    name: str
    unit: str
    lower: float = -math.inf
    lower_inclusive: bool = True
    upper: float = math.inf
    upper_inclusive: bool = True

    def contains(self, value: float) -> bool:
        lo_ok = value >= self.lower if self.lower_inclusive else value > self.lower
        hi_ok = value <= self.upper if self.upper_inclusive else value < self.upper
        return bool(math.isfinite(value) and lo_ok and hi_ok)

    def describe(self) -> str:
        lo = ("[" if self.lower_inclusive else "(") + f"{self.lower:g}"
        hi = f"{self.upper:g}" + ("]" if self.upper_inclusive else ")")
        return f"{lo}, {hi} {self.unit}"

    def check(self, value: float, what: str) -> None:
        """Raise ``ValueError`` naming the parameter when ``value`` is outside the field's bounds."""
        if not self.contains(float(value)):
            raise ValueError(f"{self.name}: {what} = {value!r} is outside the parameter's allowed range "
                             f"{self.describe()}")


def resolve_field(param_class: type[ParameterSet], name: str) -> FieldBounds:
    """Resolve a (dotted) field name of ``param_class`` to its bounds.

    Raises
    ------
    ValueError naming the field when it does not exist, is not a plain number, or is
    the ``uncertainty`` declaration.
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"parameter name must be a non-empty string, got {name!r}")
    cls: Any = param_class
    parts = name.split(".")
    for i, part in enumerate(parts):
        fields = getattr(cls, "model_fields", None)
        if fields is None or part not in fields or part == "uncertainty":
            known = sorted(k for k in (fields or {}) if k != "uncertainty")
            where = ".".join(parts[:i]) or param_class.__name__
            raise ValueError(f"{name}: no parameter {part!r} in {where}{renamed_hint(part)}; known: {known}")
        info = fields[part]
        ann = info.annotation
        if i < len(parts) - 1:
            if not (isinstance(ann, type) and issubclass(ann, ParameterSet)):
                raise ValueError(f"{name}: {part!r} is not a nested parameter set")
            cls = ann
            continue
        if ann is not float and ann is not int:
            raise ValueError(f"{name}: not a numeric parameter (type {getattr(ann, '__name__', ann)}); "
                             "only plain float fields can be varied")
        lo, lo_inc, hi, hi_inc = -math.inf, True, math.inf, True
        for meta in info.metadata:
            if getattr(meta, "gt", None) is not None:
                lo, lo_inc = float(meta.gt), False
            if getattr(meta, "ge", None) is not None:
                lo, lo_inc = float(meta.ge), True
            if getattr(meta, "lt", None) is not None:
                hi, hi_inc = float(meta.lt), False
            if getattr(meta, "le", None) is not None:
                hi, hi_inc = float(meta.le), True
        extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
        return FieldBounds(name, str(extra.get("unit", "")), lo, lo_inc, hi, hi_inc)
    raise AssertionError("unreachable")  # pragma: no cover


def nominal_value(params: ParameterSet, name: str) -> float:
    """The value of a (dotted) field in a parameter set [the field's unit]."""
    obj: Any = params
    for part in name.split("."):
        obj = getattr(obj, part)
    return float(obj)


def overrides(names: Sequence[str], values: Sequence[float]) -> dict[str, Any]:
    """Nested override dict for :meth:`ParameterSet.with_overrides` from dotted names."""
    out: dict[str, Any] = {}
    for name, value in zip(names, values):
        parts = name.split(".")
        d = out
        for part in parts[:-1]:
            d = d.setdefault(part, {})
        d[parts[-1]] = float(value)
    return out


def apply_values(params: ParameterSet, names: Sequence[str], values: Sequence[float]) -> ParameterSet:
    """A new, re-validated parameter set with ``names`` set to ``values`` (SI).

    Raises ``pydantic.ValidationError`` (a ``ValueError``) when the combination breaks a
    cross-field rule of the set (e.g. axle loads against mass).
    """
    return params.with_overrides(overrides(names, values))


def check_unique_names(items: Sequence[Any], field: str, empty: str) -> tuple:
    """``items`` (each with a ``name``) as a tuple; ValueError naming ``field`` when there are
    none (``empty`` says what is missing) or a parameter name appears twice."""
    items = tuple(items)
    if not items:
        raise ValueError(f"{field}: {empty}")
    names = [x.name for x in items]
    if len(set(names)) != len(names):
        raise ValueError(f"{field}: a parameter appears twice ({names})")
    return items


@dataclass(frozen=True)
class GridAxis:
    """One axis of a parameter grid: a field name and its values [the field's SI unit]."""

    name: str
    values: tuple[float, ...]

    @classmethod
    def linspace(cls, name: str, start: float, stop: float, num: int) -> "GridAxis":
        if int(num) < 1:
            raise ValueError(f"{name}: the number of grid values must be >= 1, got {num}")
        return cls(name, tuple(float(x) for x in np.linspace(start, stop, int(num))))

    def check(self, param_class: type[ParameterSet]) -> FieldBounds:
        bounds = resolve_field(param_class, self.name)
        if len(self.values) < 1:
            raise ValueError(f"{self.name}: a grid axis needs at least one value")
        for i, v in enumerate(self.values):
            bounds.check(v, f"values[{i}]")
        if len(set(self.values)) != len(self.values):
            raise ValueError(f"{self.name}: grid values must be distinct")
        return bounds


@dataclass(frozen=True)
class Distribution:
    """A declared distribution of one parameter [the field's SI unit].

    ``normal``: ``mean``, ``sd``; ``uniform``: ``low``, ``high``; ``truncated_normal``:
    ``mean``, ``sd`` cut to [``low``, ``high``].
    """

    name: str
    kind: DistributionKind
    mean: float | None = None
    sd: float | None = None
    low: float | None = None
    high: float | None = None

    def frozen(self) -> Any:
        """The scipy.stats frozen distribution (its ``ppf`` maps unit samples to values)."""
        if self.kind == "normal":
            return scipy.stats.norm(self.mean, self.sd)
        if self.kind == "uniform":
            return scipy.stats.uniform(self.low, self.high - self.low)
        a, b = (self.low - self.mean) / self.sd, (self.high - self.mean) / self.sd
        return scipy.stats.truncnorm(a, b, loc=self.mean, scale=self.sd)

    def check(self, param_class: type[ParameterSet]) -> FieldBounds:
        """Validate the declaration against the field (ValueError naming the parameter)."""
        bounds = resolve_field(param_class, self.name)
        need = {"normal": ("mean", "sd"), "uniform": ("low", "high"),
                "truncated_normal": ("mean", "sd", "low", "high")}.get(self.kind)
        if need is None:
            raise ValueError(f"{self.name}: unknown distribution {self.kind!r}; "
                             "known: normal, uniform, truncated_normal")
        for key in need:
            v = getattr(self, key)
            if v is None or not math.isfinite(float(v)):
                raise ValueError(f"{self.name}: a {self.kind} distribution needs a finite {key}")
        if self.sd is not None and self.kind != "uniform" and not self.sd > 0:
            raise ValueError(f"{self.name}: sd must be > 0, got {self.sd}")
        if self.kind in ("uniform", "truncated_normal"):
            if not self.high > self.low:
                raise ValueError(f"{self.name}: high ({self.high}) must be greater than low ({self.low})")
            bounds.check(self.low, "low")
            bounds.check(self.high, "high")
        if self.kind == "truncated_normal" and not (self.low <= self.mean <= self.high):
            raise ValueError(f"{self.name}: mean ({self.mean}) must lie in [low, high] = [{self.low}, {self.high}]")
        if self.kind == "normal":
            for side, v in (("mean - 6 sd", self.mean - NORMAL_BOUND_SIGMAS * self.sd),
                            ("mean + 6 sd", self.mean + NORMAL_BOUND_SIGMAS * self.sd)):
                if not bounds.contains(v):
                    raise ValueError(f"{self.name}: {side} = {v:.6g} leaves the parameter's allowed range "
                                     f"{bounds.describe()}; declare a truncated_normal with low/high inside it")
        return bounds


def declared_distributions(params: Any, names: Sequence[str] | None = None, *,
                           cut_sigmas: float = 3.0) -> tuple[Distribution, ...]:
    """Truncated normals from a parameter set's declared ``uncertainty`` (name -> sd).

    Each is centred on the set's value and cut at +- ``cut_sigmas`` sd, and at the field's
    own bounds. ``names`` selects some of the declared parameters (all by default).
    """
    declared: Mapping[str, float] = getattr(params, "uncertainty", {}) or {}
    keys = list(declared) if names is None else list(names)
    out = []
    for key in keys:
        if key not in declared:
            raise ValueError(f"{key}: no declared uncertainty in this parameter set; declared: {sorted(declared)}")
        sd, mean = float(declared[key]), nominal_value(params, key)
        bounds = resolve_field(type(params), key)
        lo, hi = mean - cut_sigmas * sd, mean + cut_sigmas * sd
        eps = 1e-9 * max(abs(mean), sd)
        if not bounds.contains(lo):
            lo = bounds.lower + (0.0 if bounds.lower_inclusive else eps)
        if not bounds.contains(hi):
            hi = bounds.upper - (0.0 if bounds.upper_inclusive else eps)
        out.append(Distribution(key, "truncated_normal", mean=mean, sd=sd, low=lo, high=hi))
    return tuple(out)
