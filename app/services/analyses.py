"""Eigen-analyses: root locus, decay rate, mode shapes. km/h at the edge, m/s in the core."""

from __future__ import annotations

import math
import re
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any, Iterator, Sequence

import numpy as np
from sqlalchemy.orm import Session
from starlette.concurrency import run_in_threadpool

from ttw_core import stability
from ttw_core.models import SpeedError
from ttw_core.models.base import Model
from ttw_core.units import kmh_to_mps, mps_to_kmh

from ..schemas.analyses import (CriticalSpeedOut, DecayRateResult, ModeShapeOut, ModeShapesRequest, ModeShapesResult,
                                RootLocusResult, ShapeComponent, SpeedRange, SweepRequest)
from ..schemas.common import Complex
from .errors import InvalidRequest, ServiceError
from .parameters import resolve_spec, task_model
from .tasks import Task, TaskContext

if TYPE_CHECKING:  # the container runs these handlers' tasks; it imports this module's computations
    from .container import Outcome, Services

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


def speed_error(exc: SpeedError, model: Model, speeds_kmh: Sequence[float], loc: Sequence[str | int] = SPEEDS_LOC,
                *, single: bool = False) -> InvalidRequest:
    """The core's speed check (:meth:`Model.check_speeds`), as a 422 in the client's terms: the
    index of the speed in the request and km/h."""
    found = re.search(r"\[(\d+)\]", str(exc))
    i = int(found.group(1)) if found else None
    if i is None or i >= len(speeds_kmh):
        return InvalidRequest.at(list(loc), str(exc), "speed_out_of_range")
    try:
        vmin_kmh = float(mps_to_kmh(model.min_speed_mps()))
    except (ValueError, ArithmeticError):
        return InvalidRequest.at(list(loc), str(exc), "speed_out_of_range")
    return InvalidRequest.at(list(loc) if single else [*loc, i],
                             f"{float(speeds_kmh[i]):.6g} km/h is outside the range of {model.name} with these "
                             f"parameters (speed must be above {vmin_kmh:.6g} km/h)", "speed_out_of_range")


def check_speeds(model: Model, speeds_kmh: Sequence[float], loc: Sequence[str | int] = SPEEDS_LOC,
                 *, single: bool = False) -> np.ndarray:
    """Speeds in m/s after the core's check (before a job is accepted); 422 naming the first
    speed the model cannot take."""
    with core_errors(loc, model=model, speeds_kmh=speeds_kmh, single=single):
        return model.check_speeds(np.asarray(kmh_to_mps(np.asarray(speeds_kmh, dtype=float)), dtype=float))


@contextmanager
def core_errors(speed_loc: Sequence[str | int] = SPEEDS_LOC, *, model: Model | None = None,
                speeds_kmh: Sequence[float] | None = None, single: bool = False) -> Iterator[None]:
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
        if model is not None and speeds_kmh is not None:
            raise speed_error(exc, model, speeds_kmh, speed_loc, single=single) from None
        raise InvalidRequest.at(list(speed_loc), str(exc), "speed_out_of_range") from None
    except np.linalg.LinAlgError as exc:
        raise InvalidRequest.at(["body", "parameters"], f"the model is singular with these parameters ({exc})",
                                "model_error") from None
    except (ValueError, ArithmeticError) as exc:
        if "speed" in str(exc):
            raise InvalidRequest.at(list(speed_loc), str(exc)) from None
        raise InvalidRequest.at(["body", "parameters"], f"the model cannot be evaluated with these parameters: {exc}",
                                "model_error") from None


def _sweep(model: Model, speeds_kmh: Sequence[float]) -> stability.EigenSweep:
    with core_errors(model=model, speeds_kmh=speeds_kmh):
        sweep = stability.eigen_sweep(model, np.asarray(kmh_to_mps(np.asarray(speeds_kmh, dtype=float)), dtype=float))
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

def compute_root_locus(task: Task, ctx: TaskContext) -> RootLocusResult:
    model = task_model(task)
    speeds = task.inputs["speeds_kmh"]
    sweep = _sweep(model, speeds)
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


def compute_decay_rate(task: Task, ctx: TaskContext) -> DecayRateResult:
    model = task_model(task)
    speeds = task.inputs["speeds_kmh"]
    sweep = _sweep(model, speeds)
    return DecayRateResult.model_validate({
        "model": task.model, "speeds_kmh": speeds,
        "modes": [{"label": m.label, "real_part_per_s": np.asarray(m.real_part_per_s, dtype=float).tolist()}
                  for m in sweep.modes],
        "critical_speeds": _critical(sweep), "quasi_static_trusted": np.asarray(sweep.quasi_static_trusted, bool).tolist(),
        "cached": False})


def compute_mode_shapes(task: Task, ctx: TaskContext) -> ModeShapesResult:
    model = task_model(task)
    speed_kmh = float(task.inputs["speed_kmh"])
    with core_errors(["body", "speed_kmh"], model=model, speeds_kmh=[speed_kmh], single=True):
        shapes = stability.mode_shapes(model, float(kmh_to_mps(speed_kmh)))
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
# A request is resolved once into one task carrying its built model: on the event loop when it
# is inline and small (a stored answer in the in-process cache never leaves the loop), else in a
# worker thread with a short session; then the container answers it in a worker thread.

#: Most parameter overrides resolved on the event loop (bigger requests resolve in a worker thread).
LOOP_PARAMETER_KEYS = 64


def _on_loop(request: Any) -> bool:
    return (request.vehicle_id is None and len(request.parameters or {}) <= LOOP_PARAMETER_KEYS
            and len(getattr(request, "effects", None) or ()) <= 8)


def _sweep_task(session: Session | None, services: Services, kind: str, request: SweepRequest) -> Task:
    speeds = expand_speeds(request.speeds_kmh, services.settings.max_speeds_per_sweep)
    return resolve_spec(session, request).task(kind, {"speeds_kmh": speeds})


def _run_sweep(services: Services, task: Task, background: bool) -> Outcome:
    speeds = task.inputs["speeds_kmh"]
    return services.execute(None, task, background=background, size=len(speeds),
                            precheck=lambda: check_speeds(task.built, speeds), cost_s=SWEEP_S_PER_SPEED * len(speeds))


def _sweep_of_stored_vehicle(services: Services, kind: str, request: SweepRequest, background: bool) -> Outcome:
    with services.db.session() as session:
        task = _sweep_task(session, services, kind, request)
    return _run_sweep(services, task, background)


async def sweep(services: Services, kind: str, request: SweepRequest, *, background: bool) -> Outcome:
    """Root locus / decay rate."""
    speeds = request.speeds_kmh
    count = range_count(speeds) if isinstance(speeds, SpeedRange) else len(speeds)
    if not (_on_loop(request) and count <= services.settings.sync_speeds_limit):
        return await run_in_threadpool(_sweep_of_stored_vehicle, services, kind, request, background)
    task = _sweep_task(None, services, kind, request)
    return services.peek(task) or await run_in_threadpool(_run_sweep, services, task, background)


def _mode_shapes_task(session: Session | None, request: ModeShapesRequest) -> Task:
    return resolve_spec(session, request).task("mode-shapes", {"speed_kmh": float(request.speed_kmh)})


def _run_mode_shapes(services: Services, task: Task, background: bool) -> Outcome:
    speed = task.inputs["speed_kmh"]
    return services.execute(None, task, background=background,
                            precheck=lambda: check_speeds(task.built, [speed], ("body", "speed_kmh"), single=True),
                            cost_s=0.05)


def _mode_shapes_of_stored_vehicle(services: Services, request: ModeShapesRequest, background: bool) -> Outcome:
    with services.db.session() as session:
        task = _mode_shapes_task(session, request)
    return _run_mode_shapes(services, task, background)


async def mode_shapes(services: Services, request: ModeShapesRequest, *, background: bool) -> Outcome:
    if not _on_loop(request):
        return await run_in_threadpool(_mode_shapes_of_stored_vehicle, services, request, background)
    task = _mode_shapes_task(None, request)
    return services.peek(task) or await run_in_threadpool(_run_mode_shapes, services, task, background)
