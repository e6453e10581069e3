"""Parameter grid studies: any named parameters of a vehicle x forward speed.

For every point of the grid (the Cartesian product of the axes, C order: the last axis
varies fastest) the vehicle's parameter set is rebuilt with the point's values (and
re-validated), and a tracked sweep (:func:`ttw_core.stability.eigen_sweep`) gives, for
each selected mode: its largest real part over the speed band and where it occurs,
the critical speeds, and the speed bands where every selected mode is stable
(Amati 2011 Sect. 5 and conclusion 4: the castor trail's effect on weave and wobble).

Work is split into chunks of points (:func:`evaluate_grid_chunk`, a plain picklable
function of plain arguments), so an engine can spread them; ``map_chunks`` is that
engine's map (serial by default).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from ..models.base import Model
from .modal import Crossing, ModeCurves, stable_bands, tracked_curves
from .parameters import GridAxis, apply_values, check_unique_names

#: Points per chunk handed to ``map_chunks``.
GRID_CHUNK_POINTS = 16

MapChunks = Callable[[Callable[..., Any], Sequence[tuple]], Sequence[Any]]


def serial_map(fn: Callable[..., Any], args: Sequence[tuple]) -> list[Any]:
    """The default chunk engine: run the chunks one after another here."""
    return [fn(*a) for a in args]


@dataclass(frozen=True)
class PointSummary:
    """Stability summary of one parameter set over the speed band.

    ``max_real_part_per_s`` (L,) [1/s] and ``speed_of_max_mps`` (L,) [m/s] per selected
    label (NaN where the mode is absent); ``crossings``: critical speeds of the selected
    modes; ``stable_bands_mps``: intervals where every selected mode is stable;
    ``error``: why the point could not be evaluated (invalid parameter combination,
    speeds below the model's limit), else None.
    """

    max_real_part_per_s: np.ndarray
    speed_of_max_mps: np.ndarray
    crossings: tuple[Crossing, ...]
    stable_bands_mps: tuple[tuple[float, float], ...]
    error: str | None = None


def summarise(curves: ModeCurves, k: int) -> PointSummary:
    """The summary of point ``k`` of a :class:`ModeCurves`."""
    sig = curves.real_part_per_s[k]
    L = sig.shape[0]
    mx = np.full(L, np.nan)
    at = np.full(L, np.nan)
    for i in range(L):
        if np.all(np.isfinite(sig[i])):
            j = int(np.argmax(sig[i]))
            mx[i], at[i] = sig[i, j], curves.speeds_mps[j]
    bands = stable_bands(curves.speeds_mps, sig, curves.crossings[k], curves.labels)
    return PointSummary(mx, at, curves.crossings[k], bands)


def build_point_model(model: Model, names: Sequence[str], values: Sequence[float],
                      speeds_mps: np.ndarray) -> tuple[Model | None, str | None]:
    """The model with ``names = values`` (re-validated) or (None, the reason it is invalid)."""
    try:
        params = apply_values(model.params, names, values)
        m = model.with_params(params)
        m.check_speeds(speeds_mps)
    except ValueError as exc:
        return None, error_text(exc)
    return m, None


def error_text(exc: ValueError) -> str:
    """One line naming the field: a pydantic error's ``loc: msg`` items, else the message."""
    errors = getattr(exc, "errors", None)
    if callable(errors):
        items = [(".".join(str(p) for p in e.get("loc", ())) or "parameters") + ": " + str(e.get("msg", ""))
                 for e in errors(include_url=False)]
        return "; ".join(items)[:400]
    return str(exc).strip()[:400]


def evaluate_grid_chunk(model: Model, names: Sequence[str], points: Sequence[Sequence[float]],
                        speeds_mps: np.ndarray, labels: Sequence[str]) -> list[PointSummary]:
    """Summaries of some grid points (one tracked sweep each). Picklable: a unit of work."""
    v = np.asarray(speeds_mps, float)
    out: list[PointSummary] = []
    for values in points:
        m, err = build_point_model(model, names, values, v)
        if m is None:
            L = len(labels)
            out.append(PointSummary(np.full(L, np.nan), np.full(L, np.nan), (), (), err))
            continue
        curves = tracked_curves([m], v, labels)
        out.append(summarise(curves, 0))
    return out


@dataclass(frozen=True)
class GridStudy:
    """Result of :func:`grid_study`.

    Attributes
    ----------
    model_name : registry name.
    axes : the grid axes (SI values).
    speeds_mps : (s,) speed band [m/s].
    labels : (L,) selected modes.
    max_real_part_per_s : (n1, ..., nk, L) largest real part of each mode over the band [1/s].
    speed_of_max_mps : (n1, ..., nk, L) where it occurs [m/s].
    all_stable : (n1, ..., nk) bool, every selected mode stable over the whole band.
    points : the per-point summaries, flattened in C order.
    """

    model_name: str
    axes: tuple[GridAxis, ...]
    speeds_mps: np.ndarray
    labels: tuple[str, ...]
    max_real_part_per_s: np.ndarray
    speed_of_max_mps: np.ndarray
    all_stable: np.ndarray
    points: tuple[PointSummary, ...]

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a.values) for a in self.axes)

    def point_values(self, flat_index: int) -> tuple[float, ...]:
        idx = np.unravel_index(flat_index, self.shape)
        return tuple(a.values[i] for a, i in zip(self.axes, idx))


def grid_study(model: Model, axes: Sequence[GridAxis], speeds_mps: Any, labels: Sequence[str], *,
               chunk_points: int = GRID_CHUNK_POINTS, map_chunks: MapChunks | None = None,
               progress: Callable[[float], None] | None = None) -> GridStudy:
    """Stability of ``model`` over a grid of its parameters and a speed band.

    Parameters
    ----------
    model : the vehicle (its parameter set is the base; the axes replace some fields).
    axes : one :class:`GridAxis` per varied parameter (field names of the model's
        parameter class, SI values inside the field's bounds).
    speeds_mps : (s,) increasing speeds [m/s], at least 2.
    labels : the modes to summarise (e.g. ``("weave", "wobble")``); each must be a label
        of the nominal model's sweep.
    map_chunks : ``map_chunks(fn, [args, ...]) -> [result, ...]``, the engine spreading the
        chunks (serial by default).
    progress : called with the fraction done (0-1) after each chunk when serial.

    Raises
    ------
    ValueError naming the parameter, speed or label that is wrong.
    """
    axes = check_unique_names(axes, "axes", "at least one parameter axis is needed")
    names = [a.name for a in axes]
    for a in axes:
        a.check(type(model.params))
    v = model.check_speeds(speeds_mps)
    if v.size < 2 or np.any(np.diff(v) <= 0):
        raise ValueError("speeds_mps: at least 2 strictly increasing speeds are needed")
    labels = tuple(labels)
    check_labels(model, v, labels)
    points = list(itertools.product(*(a.values for a in axes)))
    chunks = [(model, names, points[i:i + chunk_points], v, labels) for i in range(0, len(points), chunk_points)]
    if map_chunks is None:
        results = []
        for i, c in enumerate(chunks):
            results.append(evaluate_grid_chunk(*c))
            if progress is not None:
                progress((i + 1) / len(chunks))
    else:
        results = list(map_chunks(evaluate_grid_chunk, chunks))
    flat = [p for chunk in results for p in chunk]
    shape = tuple(len(a.values) for a in axes)
    mx = np.array([p.max_real_part_per_s for p in flat]).reshape(shape + (len(labels),))
    at = np.array([p.speed_of_max_mps for p in flat]).reshape(shape + (len(labels),))
    stable = np.all(np.where(np.isfinite(mx), mx, np.inf) < 0, axis=-1)
    return GridStudy(model.name, axes, v, labels, mx, at, stable, tuple(flat))


def check_labels(model: Model, speeds_mps: np.ndarray, labels: Sequence[str]) -> None:
    """ValueError naming a selected label that the nominal model's sweep does not have."""
    from ..stability import eigen_sweep

    if not labels:
        raise ValueError("modes: select at least one mode")
    # labels do not depend on the grid asked for (ttw_core.stability labels on the model's own
    # reference speeds), so a few speeds of the band decide them
    v = np.asarray(speeds_mps, float)
    known = eigen_sweep(model, np.linspace(v[0], v[-1], min(v.size, 8)), critical_speeds=False).labels
    for i, lab in enumerate(labels):
        if lab not in known:
            raise ValueError(f"modes[{i}]: no mode {lab!r} in this model; its modes are {list(known)}")
