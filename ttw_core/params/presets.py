"""Named parameter sets (presets), each tied to the model it parameterises.

Every preset declares which of its parameters are uncertain, and by how much
(``params.uncertainty``: name -> standard deviation in the parameter's unit).
The validation loop recalibrates exactly these, each with its Gaussian prior
(:mod:`ttw_core.validation.diagnose`). The values and the reason for each are in
``TTW_UNCERTAINTY`` and ``MEIJAARD2007_UNCERTAINTY`` below; they are engineering
judgements of how well such a quantity is measured, not values from the papers.

>>> from ttw_core.params.presets import get_preset, presets_of
>>> sorted(presets_of("ttw_multibody"))
['ttw16_ct15', 'ttw16_ct29', 'ttw16_ct46']
>>> round(get_preset("ttw_ct29").params.e1_m, 4)   # Table 4: e1 = 0.0287 m
0.0287
"""

from __future__ import annotations

from dataclasses import dataclass

from .base import ParameterSet
from .ttw import EquivalentMotorcycleParameters
from .ttw16 import TTW16Parameters


@dataclass(frozen=True)
class Uncertainty:
    """A declared standard deviation with the reason for it."""

    sd: float
    reason: str


#: Equivalent motorcycle (Table 4): standard deviations [the parameter's unit] and why.
TTW_UNCERTAINTY: dict[str, Uncertainty] = {
    "Jx_kgm2": Uncertainty(12.9, "10 %: roll inertia (about the ground line) of vehicle plus driver; a swing "
                                 "test measures the vehicle to a few %, the driver's posture adds the rest"),
    "Jxz_kgm2": Uncertainty(5.0, "25 %: a product of inertia comes from the difference of tilted-axis swing "
                                 "tests, the least accurate inertia measurement"),
    "h_m": Uncertainty(0.02, "2 cm: centre-of-mass height from axle loads on a tilted platform, driver seated"),
    "Jp1_kgm2": Uncertainty(0.095, "10 %: front wheels' spin inertia (the paper tuned the wheel inertias)"),
    "Jp2_kgm2": Uncertainty(0.0475, "10 %: rear wheel's spin inertia (the paper tuned the wheel inertias)"),
    "C1alpha_per_load": Uncertainty(1.0, "13 %: front cornering stiffness per load; generic tyre data, varies "
                                         "with pressure, wear and temperature"),
    "C2alpha_per_load": Uncertainty(1.0, "13 %: rear cornering stiffness per load, as the front"),
    "C1gamma_per_load": Uncertainty(0.15, "15 %: front camber stiffness per load; generic tyre data"),
    "C1Mz_per_load_m": Uncertainty(0.04, "20 %: front aligning coefficient; the least certain tyre coefficient"),
    "steer_damping_Nms_per_rad": Uncertainty(5.0, "30 %: identified on track (Sect. 4) with a purely viscous "
                                                  "law that cannot represent all of the dissipation"),
    "front_relaxation_length_m": Uncertainty(0.01, "40 %: Table 4's small value; relaxation lengths depend on "
                                                   "load and speed"),
    "castor_trail_m": Uncertainty(0.003, "3 mm: measured on the steering geometry; the contact patch centre "
                                         "is uncertain by a few mm"),
}

#: Whipple benchmark (Meijaard 2007 Table 1): standard deviations and why.
MEIJAARD2007_UNCERTAINTY: dict[str, Uncertainty] = {
    "trail_m": Uncertainty(0.005, "5 mm: the trail of a real bicycle, measured on its geometry"),
    "rear_body_Ixx_kgm2": Uncertainty(1.0, "10 %: roll inertia of rear frame plus rider (rider posture)"),
    "front_wheel_Iyy_kgm2": Uncertainty(0.028, "10 %: front wheel spin inertia (pendulum test)"),
    "rear_wheel_Iyy_kgm2": Uncertainty(0.012, "10 %: rear wheel spin inertia (pendulum test; Meijaard 2007 Table 1: 0.12 kg m²)"),
}


#: 16-DOF multibody TTW (Tables 1, 3 and the assumptions of ttw_core.params.ttw16): standard deviations and why.
TTW16_UNCERTAINTY: dict[str, Uncertainty] = {
    "Jx_kgm2": Uncertainty(12.9, "10 %: roll inertia (about the ground line), as for the equivalent model"),
    "Jxz_kgm2": Uncertainty(5.0, "25 %: product of inertia from tilted-axis swing tests"),
    "cg_height_m": Uncertainty(0.02, "2 cm: centre-of-mass height from axle loads on a tilted platform"),
    "front_wheel_polar_inertia_kgm2": Uncertainty(0.047, "10 %: spin inertia of each front wheel"),
    "rear_wheel_polar_inertia_kgm2": Uncertainty(0.0475, "10 %: spin inertia of the rear wheel"),
    "cornering_stiffness_per_load": Uncertainty(1.0, "13 %: cornering stiffness per load, generic tyre data"),
    "camber_stiffness_per_load": Uncertainty(0.15, "15 %: camber stiffness per load, generic tyre data"),
    "aligning_stiffness_per_load_m": Uncertainty(0.04, "20 %: aligning coefficient, the least certain"),
    "relaxation_length_m": Uncertainty(0.01, "40 %: Table 4's small value; depends on load and speed"),
    "steer_damping_Nms_per_rad": Uncertainty(5.0, "30 %: identified on track with a purely viscous law"),
    "castor_trail_m": Uncertainty(0.003, "3 mm: contact patch centre uncertain by a few mm"),
    "front_tyre_radial_stiffness_N_per_m": Uncertainty(4.0e4, "25 %: not legible in Table 1, an assumption"),
    "rear_tyre_radial_stiffness_N_per_m": Uncertainty(4.5e4, "25 %: not legible in Table 1, an assumption"),
}


def _sd(table: dict[str, Uncertainty]) -> dict[str, float]:
    return {k: u.sd for k, u in table.items()}


@dataclass(frozen=True)
class Preset:
    """A parameter set with its model, a description and its source."""

    name: str
    model: str
    description: str
    source: str
    params: ParameterSet


def _ttw(trail_mm: int) -> Preset:
    params = EquivalentMotorcycleParameters(castor_trail_m=trail_mm / 1000.0, uncertainty=_sd(TTW_UNCERTAINTY))
    return Preset(
        name=f"ttw_ct{trail_mm}",
        model="sharp71_equivalent",
        description=(f"TTW tilting tricycle, equivalent motorcycle, castor trail {trail_mm} mm "
                     "(other values as in Tables 1, 3, 4)"),
        source="Amati et al. 2011, VSD 49(6), Tables 1, 3, 4" + (" (Table 4 is this set)" if trail_mm == 29 else ""),
        params=params,
    )


def _ttw16(trail_mm: int) -> Preset:
    return Preset(
        name=f"ttw16_ct{trail_mm}",
        model="ttw_multibody",
        description=f"TTW tilting tricycle, 16-DOF multibody model, castor trail {trail_mm} mm, tilting lever free",
        source="Amati et al. 2011, VSD 49(6), Sect. 2-3, Tables 1, 3 (missing values: see ttw_core.params.ttw16.ASSUMPTIONS)",
        params=TTW16Parameters(castor_trail_m=trail_mm / 1000.0, uncertainty=_sd(TTW16_UNCERTAINTY)),
    )


def _build() -> dict[str, Preset]:
    presets = {p.name: p for p in (_ttw(15), _ttw(29), _ttw(46))}
    try:
        from .whipple import Meijaard2007Parameters
    except ImportError:  # pragma: no cover - module written alongside
        return presets
    presets["meijaard2007_benchmark"] = Preset(
        name="meijaard2007_benchmark",
        model="whipple_benchmark",
        description="Whipple bicycle benchmark (Meijaard, Papadopoulos, Ruina & Schwab 2007)",
        source="Meijaard et al. 2007, Proc. R. Soc. A 463, Table 1",
        params=Meijaard2007Parameters(uncertainty=_sd(MEIJAARD2007_UNCERTAINTY)),
    )
    presets.update({p.name: p for p in (_ttw16(15), _ttw16(29), _ttw16(46))})
    return presets


PRESETS: dict[str, Preset] = _build()


def get_preset(name: str) -> Preset:
    """Preset by name; KeyError listing the known names otherwise."""
    try:
        return PRESETS[name]
    except KeyError:
        raise KeyError(f"unknown preset {name!r}; known presets: {sorted(PRESETS)}") from None


def presets_of(model: str) -> dict[str, Preset]:
    """The presets of one model (e.g. ``"ttw_multibody"``)."""
    return {name: p for name, p in PRESETS.items() if p.model == model}
