"""Named parameter sets (presets), each tied to the model it parameterises.

>>> from ttw_core.params.presets import get_preset
>>> round(get_preset("ttw_ct29").params.e1_m, 4)   # Table 4: e1 = 0.0287 m
0.0287
"""

from __future__ import annotations

from dataclasses import dataclass

from .base import ParameterSet
from .ttw import EquivalentMotorcycleParameters


@dataclass(frozen=True)
class Preset:
    """A parameter set with its model, a description and its source."""

    name: str
    model: str
    description: str
    source: str
    params: ParameterSet


def _ttw(trail_mm: int) -> Preset:
    params = EquivalentMotorcycleParameters(castor_trail_m=trail_mm / 1000.0)
    return Preset(
        name=f"ttw_ct{trail_mm}",
        model="sharp71_equivalent",
        description=(f"TTW tilting tricycle, equivalent motorcycle, castor trail {trail_mm} mm "
                     "(other values as in Tables 1, 3, 4)"),
        source="Amati et al. 2011, VSD 49(6), Tables 1, 3, 4" + (" (Table 4 is this set)" if trail_mm == 29 else ""),
        params=params,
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
        params=Meijaard2007Parameters(),
    )
    return presets


PRESETS: dict[str, Preset] = _build()


def get_preset(name: str) -> Preset:
    """Preset by name; KeyError listing the known names otherwise."""
    try:
        return PRESETS[name]
    except KeyError:
        raise KeyError(f"unknown preset {name!r}; known presets: {sorted(PRESETS)}") from None
