"""Model moves: candidates of the validation loop that replace the vehicle's model by a richer one.

The equivalent motorcycle (``sharp71_equivalent``, Amati et al. 2011 Sect. 3.4, Appendix 2) lumps the
two front wheels into one and has no frame compliance, suspension, tilting lever or steering linkage.
The paper's own model (``ttw_multibody``, Sect. 3.1-3.2, Table 2) has all of them. A diagnosis of an
equivalent-model vehicle can therefore try the move to the multibody model, built from the vehicle's
own values where the two parameter sets share a physical quantity (:data:`SHARED_FIELDS`), and from
the multibody set's documented defaults (Tables 1, 3 and :data:`ttw_core.params.ttw16.ASSUMPTIONS`)
for everything the equivalent model does not have.

Besides the whole multibody model, one freedom group at a time can be left out to see which of them
the logs need (:data:`MOVES`): ``ttw_multibody.rigid_frame`` is the multibody model with the
compliant front-rear joint of Table 3 made :data:`RIGID_FACTOR` times stiffer. Every move is one
explicit row here; :func:`applicable_moves` lists those of a model.

>>> from ttw_core.models import build_model
>>> from ttw_core.params.presets import get_preset
>>> p = get_preset("ttw_ct29")
>>> [m.name for m in applicable_moves(build_model(p.model, p.params))]
['ttw_multibody', 'ttw_multibody.rigid_frame']
>>> mb = applicable_moves(build_model(p.model, p.params))[0].build(build_model(p.model, p.params))
>>> mb.name, mb.params.castor_trail_m, mb.params.steer_damping_Nms_per_rad
('ttw_multibody', 0.029, 17.0)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

from ..models import build_model
from ..models.base import Model

#: Fields of the equivalent model's set carried over to the multibody set: equivalent name ->
#: multibody name. The same physical quantity in both (Table 4 and Sect. 4 values); the
#: multibody set has one tyre for all three wheels, so the front tyre's values are carried.
SHARED_FIELDS: dict[str, str] = {
    "castor_trail_m": "castor_trail_m",
    "castor_angle_rad": "castor_angle_rad",
    "steer_damping_Nms_per_rad": "steer_damping_Nms_per_rad",
    "total_mass_kg": "total_mass_kg",
    "gravity_mps2": "gravity_mps2",
    "C1alpha_per_load": "cornering_stiffness_per_load",
    "C1gamma_per_load": "camber_stiffness_per_load",
    "C1Mz_per_load_m": "aligning_stiffness_per_load_m",
    "front_relaxation_length_m": "relaxation_length_m",
    "tilt_lever_ratio": "tilt_lever_ratio",
    "tyre_shape": "tyre_shape",
    "chassis": "chassis",
}
#: Stiffening of the front-rear joint (Table 3) in the rigid-frame move.
RIGID_FACTOR = 100.0
#: Parameters fitted with a move: the steering damping, which Sect. 4 identifies from these
#: same logs with the multibody model (a different model needs its own value).
FIT_PARAMETERS: tuple[str, ...] = ("steer_damping_Nms_per_rad",)


def multibody_counterpart(model: Model, *, rigid_frame: bool = False) -> Model:
    """The ``ttw_multibody`` model of an equivalent-model vehicle (no effects carried).

    Shared quantities (:data:`SHARED_FIELDS`) come from ``model.params``; the rest from the
    multibody preset's documented defaults, with its declared uncertainties (the
    ``ttw16_ct29`` preset's: they do not depend on the trail).
    """
    from ..params.presets import get_preset
    from ..params.ttw16 import TTW16Parameters

    if model.name != "sharp71_equivalent":
        raise ValueError(f"model: no multibody counterpart of {model.name!r} (only of 'sharp71_equivalent')")
    src = model.params
    values = {dst: getattr(src, name) for name, dst in SHARED_FIELDS.items() if hasattr(src, name)}
    if rigid_frame:
        ch = values.get("chassis") or TTW16Parameters().chassis
        values["chassis"] = ch.with_overrides({
            "torsional_stiffness_Nm_per_rad": ch.torsional_stiffness_Nm_per_rad * RIGID_FACTOR,
            "lateral_stiffness_N_per_m": ch.lateral_stiffness_N_per_m * RIGID_FACTOR})
    values["uncertainty"] = dict(get_preset("ttw16_ct29").params.uncertainty)
    params = TTW16Parameters(**values)
    return build_model("ttw_multibody", params)


@dataclass(frozen=True)
class ModelMove:
    """One candidate model: its name in a diagnosis, what it is, and how it is built from the vehicle's."""

    name: str
    description: str
    applies_to: tuple[str, ...]
    build: Callable[[Model], Model]
    fit_parameters: tuple[str, ...] = FIT_PARAMETERS


MOVES: dict[str, ModelMove] = {m.name: m for m in (
    ModelMove("ttw_multibody", "Move to the 16-DOF multibody model (Sect. 3.1-3.2): frame compliance, suspension, "
              "tilting lever, steering linkage and three tyres", ("sharp71_equivalent",), multibody_counterpart),
    ModelMove("ttw_multibody.rigid_frame", "The multibody model with a rigid front-rear joint (Table 3 stiffnesses "
              f"x {RIGID_FACTOR:g}): suspension, lever, linkage and three tyres, no frame compliance",
              ("sharp71_equivalent",), lambda m: multibody_counterpart(m, rigid_frame=True)),
)}


def applicable_moves(model: Model, names: Sequence[str] | None = None) -> list[ModelMove]:
    """The moves of ``model`` (all, or those named; an unknown or inapplicable name is a ValueError)."""
    if names is None:
        return [m for m in MOVES.values() if model.name in m.applies_to]
    out = []
    for i, n in enumerate(names):
        if n not in MOVES:
            raise ValueError(f"models[{i}]: unknown model move {n!r}; known: {sorted(MOVES)}")
        if model.name not in MOVES[n].applies_to:
            raise ValueError(f"models[{i}]: the move {n!r} does not apply to {model.name!r}")
        out.append(MOVES[n])
    return out
