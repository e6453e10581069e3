"""``tyre_relaxation_lag``: tyre side-slip lag as first-order states (Amati 2011 Eq. A10)."""

from __future__ import annotations

from typing import Any, ClassVar

from .base import register
from .base import Effect, Parameter
from .contributions import TyreLag


@register
class TyreRelaxationLag(Effect):
    """Exact first-order tyre relaxation: ``sigma_i alphabar_i' = V (alpha_i - alphabar_i)``."""

    name: ClassVar[str] = "tyre_relaxation_lag"
    description: ClassVar[str] = (
        "Tyre side forces build up over a rolling distance (the relaxation length sigma): the lagged slip "
        "obeys sigma * d(alphabar)/dt = V * (alpha - alphabar) (Amati 2011 Eq. A10, alphabar = alpha / "
        "(1 + (sigma/V) s)). The base equivalent model writes this lag quasi-statically (alphabar ~ alpha - "
        "(sigma/V) alpha', Appendix 2), which is valid only while |lambda| sigma / V << 1 and makes the mass "
        "matrix singular below a few m/s. This effect replaces that expansion by two exact lag states, "
        "front_slip_lagged and rear_slip_lagged [rad], appended after (q, q'), so the model is valid down to "
        "walking speed (min_speed_mps() = 0; V must still be > 0) and its linear matrices equal the "
        "linearisation of the nonlinear path. Side force and aligning moment both follow the lagged slip; "
        "camber thrust is instantaneous. Relaxation lengths default to the parameter set's "
        "(front/rear_relaxation_length_m, Table 4: 0.0259 m); a tyre with sigma = 0 has no lag and adds no "
        "state. Zero strength (sigma = 0) is the lag-free model, i.e. the base model with zero relaxation "
        "lengths - the quasi-static base has no exact zero-strength form.")
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("front_relaxation_length_m", "m", None, 0.0, 2.0,
                  "Front tyre relaxation length (None: the parameter set's front_relaxation_length_m)",
                  source="Amati 2011 Table 4 (sigma = 0.0259 m)"),
        Parameter("rear_relaxation_length_m", "m", None, 0.0, 2.0,
                  "Rear tyre relaxation length (None: the parameter set's rear_relaxation_length_m)",
                  source="Amati 2011 Table 4 (sigma = 0.0259 m)"),
    )
    zero_strength_values: ClassVar[dict[str, float]] = {"front_relaxation_length_m": 0.0,
                                                         "rear_relaxation_length_m": 0.0}
    extra_state_names: ClassVar[tuple[str, ...]] = ("front_slip_lagged", "rear_slip_lagged")
    extra_state_units: ClassVar[tuple[str, ...]] = ("rad", "rad")

    def _defaults_from(self, params: Any) -> dict[str, float]:
        return {"front_relaxation_length_m": float(params.front_relaxation_length_m),
                "rear_relaxation_length_m": float(params.rear_relaxation_length_m)}

    def contributions(self) -> tuple[TyreLag, ...]:
        return (TyreLag(relaxation_length_m=(self.front_relaxation_length_m, self.rear_relaxation_length_m)),)
