"""Eigen-analyses: root locus, decay rate, mode shapes. km/h at the edge, m/s in the core."""

from __future__ import annotations

import math
from contextlib import contextmanager
from typing import Any, Iterator, Sequence

import numpy as np
from sqlalchemy.orm import Session
from starlette.concurrency import run_in_threadpool

from ttw_core import stability
from ttw_core.models import SpeedError, build_model, get_model_class
from ttw_core.models.base import Model
from ttw_core.units import kmh_to_mps, mps_to_kmh

from ..schemas.analyses import (CriticalSpeedOut, DecayRateResult, ModeShapeOut, ModeShapesRequest, ModeShapesResult,
                                RootLocusResult, ShapeComponent, SpeedRange, SweepRequest)
from ..schemas.common import Complex
from .container import Outcome, Services
from .errors import InvalidRequest, ServiceError
from .parameters import resolve_parameters, resolve_spec
from .results import Task, TaskContext, computation

SPEEDS_LOC = ("body", "speeds_kmh")
#: Run-time estimate of a sweep per speed [s] (measured: 100 speeds of ttw_ct29 in about 10 ms; x2 margin).
SWEEP_S_PER_SPEED = 2e-4


# -- inputs ---------------------------------------------------------------------------

def range_count(speeds: SpeedRange) -> int | float:
    """Number of speeds in a range (``inf`` when the step is too small to count them)."""
    ratio = (speeds.stop - speeds.start) / speeds.step
    return math.floor(ratio + 1e-9) + 1 if math.isfinite(ratio) and ratio < 1e15 else math.inf


def expand_speeds(speeds: Sequence[float] | SpeedRange, max_speeds: int) -> list[float]:
    """The speed grid [km/h] of a request: a strictly increasing list, at most ``max_speeds`` long."""
    if isinstance(speeds, SpeedRange):
        n = range_count(speeds)
        if n > max_speeds:
            raise InvalidRequest.at(SPEEDS_LOC, f"the range gives {n:.4g} speeds, more than the limit of {max_speeds} "
                                                 "per sweep (TTW_MAX_SPEEDS_PER_SWEEP)")
        grid = np.minimum(np.round(speeds.start + speeds.step * np.arange(n), 9), speeds.stop)
        values = grid.tolist()
        if any(b <= a for a, b in zip(values, values[1:])):
            raise InvalidRequest.at([*SPEEDS_LOC, "step"], "step is too small to give distinct speeds")
        return values
    values = [float(v) for v in speeds]
    if len(values) > max_speeds:
        raise InvalidRequest.at(SPEEDS_LOC, f"{len(values)} speeds, more than the limit of {max_speeds} per sweep "
                                             "(TTW_MAX_SPEEDS_PER_SWEEP)")
    for k in range(1, len(values)):
        if values[k] <= values[k - 1]:
            raise InvalidRequest.at([*SPEEDS_LOC, k], f"speeds must be strictly increasing "
                                                      f"({values[k]} km/h follows {values[k - 1]} km/h)")
    return values


def build(task: Task) -> Model:
    """The model of a task (its parameters were validated when the task was made)."""
    from pydantic import ValidationError

    cls = get_model_class(task.model)
    try:
        params = cls.parameter_class.model_validate(task.parameters)
        from .parameters import build_with_effects

        return build_with_effects(task.model, params, task.inputs.get("effects") or ())
    except ValidationError as exc:
        from .errors import pydantic_errors

        raise InvalidRequest(pydantic_errors(exc, ["body", "parameters"])) from None
    except (ValueError, TypeError, ArithmeticError) as exc:
        raise InvalidRequest.at(["body", "parameters"], str(exc)) from None


def check_speeds(model: Model, speeds_kmh: Sequence[float], loc: Sequence[str | int] = SPEEDS_LOC,
                 *, single: bool = False) -> np.ndarray:
    """Speeds in m/s, or 422 naming the first speed the model cannot take."""
    v = np.atleast_1d(np.asarray(kmh_to_mps(np.asarray(speeds_kmh, dtype=float)), dtype=float))
    with core_errors(loc):
        vmin = model.min_speed_mps()
    bad = np.flatnonzero(v <= vmin) if vmin > 0 else np.flatnonzero(v < 0)
    if bad.size:
        i = int(bad[0])
        where = list(loc) if single else [*loc, i]
        raise InvalidRequest.at(where, f"{float(speeds_kmh[i]):.6g} km/h is outside the range of {model.name} with "
                                       f"these parameters (speed must be above {float(mps_to_kmh(vmin)):.6g} km/h)",
                                "speed_out_of_range")
    return v


@contextmanager
def core_errors(speed_loc: Sequence[str | int] = SPEEDS_LOC) -> Iterator[None]:
    """Errors the core raises for a client's input, as 422s.

    Parameters pass their own bounds one by one, yet some combinations (e.g. a length of
    1e300 m) still break the numerics (overflow, non-finite matrices, a singular mass matrix):
    those are the client's parameters too, never a 500.
    """
    try:
        yield
    except ServiceError:
        raise
    except SpeedError as exc:
        raise InvalidRequest.at(list(speed_loc), str(exc), "speed_out_of_range") from None
    except np.linalg.LinAlgError as exc:
        raise InvalidRequest.at(["body", "parameters"], f"the model is singular with these parameters ({exc})",
                                "model_error") from None
    except (ValueError, ArithmeticError) as exc:
        if "speed" in str(exc):
            raise InvalidRequest.at(list(speed_loc), str(exc)) from None
        raise InvalidRequest.at(["body", "parameters"], f"the model cannot be evaluated with these parameters: {exc}",
                                "model_error") from None


def _sweep(model: Model, v_mps: np.ndarray) -> stability.EigenSweep:
    with core_errors():
        sweep = stability.eigen_sweep(model, v_mps)
    for mode in sweep.modes:
        if not np.all(np.isfinite(mode.eigenvalues)):
            raise InvalidRequest.at(["body", "parameters"], "the model gives non-finite eigenvalues with these parameters")
    return sweep


def _complex_list(z: np.ndarray) -> list[dict[str, float]]:
    """[{re, im}] as plain dicts: the result is validated once, in pydantic-core, not object by object."""
    z = np.asarray(z)
    return [{"re": re, "im": im} for re, im in zip(z.real.tolist(), z.imag.tolist())]


def _optional(values: np.ndarray) -> list[float | None]:
    return [x if math.isfinite(x) else None for x in np.asarray(values, dtype=float).tolist()]


def _critical(sweep: stability.EigenSweep) -> list[CriticalSpeedOut]:
    return [CriticalSpeedOut(label=c.label, speed_kmh=float(mps_to_kmh(c.speed_mps)), frequency_hz=float(c.frequency_hz),
                             direction=c.direction)
            for c in sweep.critical_speeds if math.isfinite(c.speed_mps) and math.isfinite(c.frequency_hz)]


# -- computations (cached) --------------------------------------------------------------

@computation("root-locus")
def compute_root_locus(task: Task, ctx: TaskContext) -> RootLocusResult:
    model = build(task)
    speeds = task.inputs["speeds_kmh"]
    sweep = _sweep(model, check_speeds(model, speeds))
    ctx.progress(0.9)
    return RootLocusResult.model_validate({
        "model": task.model, "speeds_kmh": speeds, "state_names": list(sweep.state_names),
        "modes": [{"label": m.label, "eigenvalues": _complex_list(m.eigenvalues),
                   "partner": None if m.partner is None else _complex_list(m.partner),
                   "frequency_hz": np.asarray(m.frequency_hz, dtype=float).tolist(),
                   "damping_ratio": _optional(m.damping_ratio)}
                  for m in sweep.modes],
        "critical_speeds": _critical(sweep), "quasi_static_trusted": np.asarray(sweep.quasi_static_trusted, bool).tolist(),
        "cached": False})


@computation("decay-rate")
def compute_decay_rate(task: Task, ctx: TaskContext) -> DecayRateResult:
    model = build(task)
    speeds = task.inputs["speeds_kmh"]
    sweep = _sweep(model, check_speeds(model, speeds))
    return DecayRateResult.model_validate({
        "model": task.model, "speeds_kmh": speeds,
        "modes": [{"label": m.label, "real_part_per_s": np.asarray(m.real_part_per_s, dtype=float).tolist()}
                  for m in sweep.modes],
        "critical_speeds": _critical(sweep), "quasi_static_trusted": np.asarray(sweep.quasi_static_trusted, bool).tolist(),
        "cached": False})


@computation("mode-shapes")
def compute_mode_shapes(task: Task, ctx: TaskContext) -> ModeShapesResult:
    model = build(task)
    speed_kmh = float(task.inputs["speed_kmh"])
    v = check_speeds(model, [speed_kmh], ("body", "speed_kmh"), single=True)
    with core_errors(["body", "speed_kmh"]):
        shapes = stability.mode_shapes(model, float(v[0]))
    modes = []
    for s in shapes:
        comps = []
        for name, z in s.shape.items():
            z = complex(z)
            if not (math.isfinite(z.real) and math.isfinite(z.imag)):
                raise InvalidRequest.at(["body", "parameters"], "the model gives non-finite mode shapes with these parameters")
            comps.append(ShapeComponent(state=name, re=z.real, im=z.imag, magnitude=abs(z),
                                        phase_deg=math.degrees(math.atan2(z.imag, z.real)) if abs(z) > 0 else 0.0))
        lam = complex(s.eigenvalue)
        if not (math.isfinite(lam.real) and math.isfinite(lam.imag)):
            raise InvalidRequest.at(["body", "parameters"], "the model gives non-finite eigenvalues with these parameters")
        modes.append(ModeShapeOut(label=s.label, eigenvalue=Complex(re=lam.real, im=lam.imag),
                                  frequency_hz=float(s.frequency_hz),
                                  damping_ratio=float(s.damping_ratio) if math.isfinite(s.damping_ratio) else None,
                                  shape=comps))
    return ModeShapesResult(model=task.model, speed_kmh=speed_kmh, state_names=list(model.state_names), modes=modes,
                            cached=False)


# -- request handlers ------------------------------------------------------------------

def sweep_task(kind: str, resolved: Any, speeds_kmh: list[float]) -> Task:
    return Task(kind, resolved.model, resolved.model_parameters_json, resolved.task_inputs({"speeds_kmh": speeds_kmh}),
                resolved.model_parameters_canonical)


def run_sweep(session: Session, services: Services, kind: str, request: SweepRequest, *, background: bool) -> Outcome:
    """Root locus or decay rate: cached, synchronous, or a job when long or asked for."""
    settings = services.settings
    resolved = resolve_spec(session, request)
    speeds = expand_speeds(request.speeds_kmh, settings.max_speeds_per_sweep)
    task = sweep_task(kind, resolved, speeds)

    def precheck() -> None:
        check_speeds(build(task), speeds)

    return services.execute(session, task, background=background or len(speeds) > settings.sync_speeds_limit,
                            precheck=precheck, cost_s=SWEEP_S_PER_SPEED * len(speeds))


def run_mode_shapes(session: Session, services: Services, request: ModeShapesRequest, *, background: bool) -> Outcome:
    resolved = resolve_spec(session, request)
    task = Task("mode-shapes", resolved.model, resolved.model_parameters_json,
                resolved.task_inputs({"speed_kmh": float(request.speed_kmh)}), resolved.model_parameters_canonical)

    def precheck() -> None:
        check_speeds(build(task), [request.speed_kmh], ("body", "speed_kmh"), single=True)

    return services.execute(session, task, background=background, precheck=precheck, cost_s=0.05)


# -- async entry points: a cached answer straight from the event loop -------------------

def _speed_count(speeds: Sequence[float] | SpeedRange) -> int | float:
    if isinstance(speeds, SpeedRange):
        return range_count(speeds)
    return len(speeds)


#: Most parameter overrides resolved on the event loop (bigger requests resolve in a worker thread).
LOOP_PARAMETER_KEYS = 64


def _small(request: Any) -> bool:
    return len(request.parameters or {}) <= LOOP_PARAMETER_KEYS and len(getattr(request, "effects", None) or ()) <= 8


def _in_memory(services: Services, task: Task) -> Outcome | None:
    body = services.store.peek(services.store.key(task))
    return None if body is None else Outcome(body=body, cached=True)


async def sweep(services: Services, kind: str, request: SweepRequest, *, background: bool) -> Outcome:
    """Root locus / decay rate. An inline request whose result is in the in-process cache is
    answered on the event loop (CPU only, no I/O); anything else runs in the thread pool."""
    if (request.vehicle_id is None and _speed_count(request.speeds_kmh) <= services.settings.sync_speeds_limit
            and _small(request)):
        resolved = resolve_spec(None, request)   # inline: no session needed
        task = sweep_task(kind, resolved, expand_speeds(request.speeds_kmh, services.settings.max_speeds_per_sweep))
        hit = _in_memory(services, task)
        if hit is not None:
            return hit

    def run() -> Outcome:
        with services.db.session() as session:
            return run_sweep(session, services, kind, request, background=background)
    return await run_in_threadpool(run)


async def mode_shapes(services: Services, request: ModeShapesRequest, *, background: bool) -> Outcome:
    if request.vehicle_id is None and _small(request):
        resolved = resolve_spec(None, request)   # inline: no session needed
        hit = _in_memory(services, Task("mode-shapes", resolved.model, resolved.model_parameters_json,
                                        resolved.task_inputs({"speed_kmh": float(request.speed_kmh)}),
                                        resolved.model_parameters_canonical))
        if hit is not None:
            return hit

    def run() -> Outcome:
        with services.db.session() as session:
            return run_mode_shapes(session, services, request, background=background)
    return await run_in_threadpool(run)
