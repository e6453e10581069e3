"""``tyre_carcass_compliance``: lateral carcass compliance -> relaxation length (stretched string)."""

from __future__ import annotations

from typing import Any, ClassVar

from .base import register
from .base import Effect, Parameter
from .contributions import TyreLag

#: Eq. A11 (after Sharp, Evangelou & Limebeer [23]): compliance 9.694e-6 + 1.333e-8 V + 1.898e-9 V^2 [m/N];
#: its speed growth relative to the zero-speed value.
A11_K1 = 1.333e-8 / 9.694e-6
A11_K2 = 1.898e-9 / 9.694e-6


@register
class TyreCarcassCompliance(Effect):
    """Tyre lag from the lateral carcass compliance: ``sigma = C_alpha * compliance(V)``."""

    name: ClassVar[str] = "tyre_carcass_compliance"
    description: ClassVar[str] = (
        "Lateral compliance of the tyre carcass: the contact patch deflects sideways under the side force, so "
        "the force lags the slip (stretched-string model, Pacejka 2002 Ch. 5): sigma_i = C_ialpha / k_lat,i = "
        "C_ialpha * compliance_i, with the compliance growing with speed as in Eq. A11 (after Sharp, Evangelou "
        "& Limebeer [23]): compliance(V) = compliance0 * (1 + k1 V + k2 V^2). Implemented with the same exact "
        "lag states as tyre_relaxation_lag (front_slip_lagged, rear_slip_lagged), so the relaxation length "
        "follows the cornering stiffness when a fit varies it, and changes with speed. compliance0 defaults "
        "to the parameter set's relaxation length divided by C_ialpha (Table 4: 0.0259 m / 13219 N/rad = "
        "1.96e-6 m/N front); k1, k2 default to the speed shape of Eq. A11 (1.375e-3 per m/s, 1.958e-4 per "
        "(m/s)^2; the extraction of Eq. A11 is garbled, read as c0 + c1 V + c2 V^2). Cannot be combined with "
        "tyre_relaxation_lag. Zero strength (rigid carcass, compliance 0) is the lag-free model, i.e. the "
        "base model with zero relaxation lengths.")
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("front_compliance_m_per_N", "m/N", None, 0.0, 1e-3,
                  "Front lateral carcass compliance at zero speed 1/k_lat (None: relaxation length / C_alpha of "
                  "the parameter set)", source="Amati 2011 Table 4 via sigma = C_alpha / k_lat"),
        Parameter("rear_compliance_m_per_N", "m/N", None, 0.0, 1e-3,
                  "Rear lateral carcass compliance at zero speed (None: from the parameter set)",
                  source="Amati 2011 Table 4 via sigma = C_alpha / k_lat"),
        Parameter("speed_coefficient_per_mps", "s/m", A11_K1, 0.0, 1.0,
                  "Relative growth of the compliance per unit speed k1", source="Amati 2011 Eq. A11 (ratio c1/c0)"),
        Parameter("speed2_coefficient_per_mps2", "s^2/m^2", A11_K2, 0.0, 1.0,
                  "Relative growth of the compliance per unit speed squared k2",
                  source="Amati 2011 Eq. A11 (ratio c2/c0)"),
    )
    zero_strength_values: ClassVar[dict[str, float]] = {"front_compliance_m_per_N": 0.0,
                                                         "rear_compliance_m_per_N": 0.0}
    extra_state_names: ClassVar[tuple[str, ...]] = ("front_slip_lagged", "rear_slip_lagged")
    extra_state_units: ClassVar[tuple[str, ...]] = ("rad", "rad")

    def _defaults_from(self, params: Any) -> dict[str, float]:
        c1 = params.C1alpha_per_load * params.Fz1_N
        c2 = params.C2alpha_per_load * params.Fz2_N
        return {"front_compliance_m_per_N": float(params.front_relaxation_length_m / c1),
                "rear_compliance_m_per_N": float(params.rear_relaxation_length_m / c2)}

    def contributions(self) -> tuple[TyreLag, ...]:
        return (TyreLag(compliance_m_per_N=(self.front_compliance_m_per_N, self.rear_compliance_m_per_N),
                        speed_coefficients=(self.speed_coefficient_per_mps, self.speed2_coefficient_per_mps2)),)
