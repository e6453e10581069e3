"""Named, bounded parameters a least-squares fit can vary.

Two kinds of names:

* a field of the model's parameter set, e.g. ``steer_damping_Nms_per_rad``,
  ``castor_trail_m``, ``front_relaxation_length_m`` (``relaxation_length_m`` sets
  front and rear together);
* an effect parameter, prefixed by the effect's name, e.g.
  ``frame_torsional_compliance.stiffness_Nm_per_rad``.

Positive parameters spanning orders of magnitude (stiffnesses, dampings) are
fitted in log space so that the optimiser moves them by factors.

A parameter-set field declared uncertain by the vehicle
(``params.uncertainty[name] = sd``, in the field's own unit) carries a Gaussian
prior ``N(current value, sd^2)``: :func:`resolve` attaches it to the
:class:`FreeParameter` (``prior_mean``, ``prior_sd``), searches within
``PRIOR_SPAN`` standard deviations of the prior mean (inside the field's
bounds), on a linear scale, and :mod:`.jointfit` appends the prior's residual
to the least-squares problem (see there and :mod:`.diagnose`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from ..models.base import Model
from ..params.base import renamed_hint

#: Parameter-set aliases: one name sets several fields.
ALIASES: dict[str, tuple[str, ...]] = {
    "relaxation_length_m": ("front_relaxation_length_m", "rear_relaxation_length_m"),
}

#: Default search range for a parameter-set field: [value / SPAN, value * SPAN] (within its own bounds).
DEFAULT_SPAN = 10.0
#: Search range of a positive effect parameter around its starting value (log space).
EFFECT_SPAN = 100.0
#: Search range of a parameter with a prior: prior mean +- PRIOR_SPAN standard deviations.
PRIOR_SPAN = 8.0


@dataclass(frozen=True)
class FreeParameter:
    """A parameter varied by a fit.

    Attributes
    ----------
    name : parameter-set field, alias, or ``effect.parameter``.
    kind : ``'parameter'`` (recalibration of an existing parameter) or ``'effect'``.
    initial : starting value (SI).
    lower, upper : bounds (SI).
    log_scale : fitted as ``log(value)``.
    unit : SI unit string.
    prior_mean, prior_sd : the Gaussian prior of a declared-uncertain parameter
        (SI, the parameter's own unit), or None for no prior (a flat prior within the bounds).
    """

    name: str
    kind: str
    initial: float
    lower: float
    upper: float
    log_scale: bool
    unit: str
    prior_mean: float | None = None
    prior_sd: float | None = None

    @property
    def has_prior(self) -> bool:
        return self.prior_sd is not None

    def prior_z(self, value: float) -> float:
        """``(value - prior_mean) / prior_sd`` (0 without a prior)."""
        if self.prior_sd is None:
            return 0.0
        return (float(value) - float(self.prior_mean)) / float(self.prior_sd)

    def to_internal(self, value: float) -> float:
        return math.log(value) if self.log_scale else float(value)

    def from_internal(self, x: float) -> float:
        return math.exp(x) if self.log_scale else float(x)

    @property
    def internal_bounds(self) -> tuple[float, float]:
        return self.to_internal(self.lower), self.to_internal(self.upper)


def _field_bounds(params, field: str) -> tuple[float, float, str]:
    info = type(params).model_fields.get(field)
    if info is None:
        known = sorted(n for n, f in type(params).model_fields.items() if f.annotation in (float, int))
        raise KeyError(f"unknown parameter {field!r}{renamed_hint(field)}; parameters of this set: "
                       f"{known + sorted(ALIASES)}")
    lo, hi = -math.inf, math.inf
    for m in info.metadata:
        for attr, strict in (("gt", True), ("ge", False)):
            if getattr(m, attr, None) is not None:
                lo = float(getattr(m, attr)) + (1e-12 if strict else 0.0)
        for attr, strict in (("lt", True), ("le", False)):
            if getattr(m, attr, None) is not None:
                hi = float(getattr(m, attr)) - (1e-12 if strict else 0.0)
    extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
    return lo, hi, str(extra.get("unit", ""))


def declared_uncertainty(model: Model) -> dict[str, float]:
    """The vehicle's declared standard deviations (``params.uncertainty``; {} if it has none)."""
    return dict(getattr(model.params, "uncertainty", None) or {})


def resolve(model: Model, name: str, *, lower: float | None = None, upper: float | None = None,
            initial: float | None = None, prior_sd: float | None = None,
            use_declared_prior: bool = True) -> FreeParameter:
    """Describe a fittable parameter of ``model`` (KeyError naming it if unknown).

    A parameter-set field gets a Gaussian prior (mean: its current value) with
    standard deviation ``prior_sd``, or, when that is None and
    ``use_declared_prior``, the one the vehicle declares in ``params.uncertainty``
    (an alias takes the first of its fields that is declared).
    """
    if "." in name:
        effect_name, pname = name.split(".", 1)
        eff = next((e for e in model.effects if e.name == effect_name), None)
        if eff is None:
            raise KeyError(f"parameter {name!r}: effect {effect_name!r} is not enabled on this vehicle "
                           f"(enabled: {[e.name for e in model.effects]})")
        try:
            spec = type(eff).parameter(pname)
        except KeyError as exc:
            raise KeyError(f"parameter {name!r}: {exc.args[0]}") from None
        current = eff.resolved(model.params).values[pname]
        if current is None and initial is None:
            raise KeyError(f"parameter {name!r} is off (None) and has no value to start a fit from")
        value = float(current) if initial is None else float(initial)
        lo_b, hi_b = float(spec.lower), float(spec.upper)
        if value > 0 and lo_b >= 0:
            # a positive strength (stiffness, damping, torque, length): search two decades either
            # side of the starting value, in log space, within the declared bounds
            lo = max(lo_b, value / EFFECT_SPAN, 1e-12)
            hi = min(hi_b, value * EFFECT_SPAN)
        else:
            span = max(abs(value), 1.0)
            lo = max(lo_b, value - span)
            hi = min(hi_b, value + span)
        if not spec.lower_inclusive and lo <= lo_b:
            lo = lo_b + max(abs(lo_b) * 1e-9, 1e-12)
        lo = lo if lower is None else float(lower)
        hi = hi if upper is None else float(upper)
        log_scale = lo > 0 and hi / lo > 20
        return FreeParameter(name, "effect", _clip(value, lo, hi), lo, hi, log_scale, spec.unit)
    fields = ALIASES.get(name, (name,))
    params = model.params
    lo_f, hi_f, unit = _field_bounds(params, fields[0])
    value = float(getattr(params, fields[0])) if initial is None else float(initial)
    if prior_sd is None and use_declared_prior:
        declared = declared_uncertainty(model)
        prior_sd = next((declared[f] for f in (name,) + tuple(fields) if f in declared), None)
    if prior_sd is not None:
        sd = float(prior_sd)
        if not (math.isfinite(sd) and sd > 0):
            raise ValueError(f"prior of {name!r}: the standard deviation must be finite and > 0, got {prior_sd!r}")
        mean = float(getattr(params, fields[0]))
        lo = max(lo_f, mean - PRIOR_SPAN * sd) if lower is None else float(lower)
        hi = min(hi_f, mean + PRIOR_SPAN * sd) if upper is None else float(upper)
        return FreeParameter(name, "parameter", _clip(value, lo, hi), lo, hi, False, unit, mean, sd)
    if value > 0:
        lo = max(lo_f, value / DEFAULT_SPAN, 1e-9)
        hi = min(hi_f, value * DEFAULT_SPAN)
    else:
        width = max(abs(value), 1.0)
        lo, hi = max(lo_f, value - width), min(hi_f, value + width)
    lo = lo if lower is None else float(lower)
    hi = hi if upper is None else float(upper)
    log_scale = lo > 0 and hi / lo > 20
    return FreeParameter(name, "parameter", _clip(value, lo, hi), lo, hi, log_scale, unit)


def _clip(v: float, lo: float, hi: float) -> float:
    return min(max(v, lo), hi)


def apply_values(model: Model, values: Mapping[str, float]) -> Model:
    """A new model with parameter-set fields and effect parameters replaced."""
    field_values: dict[str, Any] = {}
    effect_values: dict[str, dict[str, float]] = {}
    for name, value in values.items():
        if "." in name:
            e, p = name.split(".", 1)
            effect_values.setdefault(e, {})[p] = float(value)
        else:
            for f in ALIASES.get(name, (name,)):
                field_values[f] = float(value)
    params = model.params.with_overrides(field_values) if field_values else model.params
    effects = tuple(e.with_values(**effect_values[e.name]) if e.name in effect_values else e
                    for e in model.effects)
    return type(model)(params, effects)

