"""Design advice as a job (:func:`ttw_core.studies.advise`). km/h at this edge, m/s in the core.

The request is checked in full before the job is accepted (variables against the parameter
class and its bounds, modes against the model's labels, the speed band), so a bad field is a
422 naming it. The advice's id is its task's content hash.
"""

from __future__ import annotations

import math
import re
from typing import TYPE_CHECKING, Any

import numpy as np
from sqlalchemy.orm import Session

from ttw_core.studies import DesignVariable, Target, advise
from ttw_core.studies.grid import check_labels
from ttw_core.studies.parameters import resolve_field
from ttw_core.units import kmh_to_mps, mps_to_kmh

from ..schemas.design_advice import DesignAdviceItem, DesignAdviceOut, DesignAdviceRequest
from .analyses import check_speeds, expand_speeds
from .errors import InvalidRequest
from .outcomes import Outcome
from .parameter_studies import newest_jobs, stored_or_job
from .parameters import resolve_spec, task_model
from .tasks import Task, TaskContext, package_version

if TYPE_CHECKING:  # the container runs this module's tasks; it imports its computations
    from .container import Services

KIND = "design-advice"
#: Most speeds of the band (each SLSQP evaluation is one tracked sweep on it).
MAX_ADVICE_SPEEDS = 500
#: Run-time estimate per start and variable [s] (measured: 2 variables, 6 starts, 51 speeds in 12 s; x2).
S_PER_START_VARIABLE = 2.0


def advice_task(session: Session, services: Services, request: DesignAdviceRequest) -> Task:
    resolved = resolve_spec(session, request)
    model = resolved.build()
    speeds = expand_speeds(request.speeds_kmh, MAX_ADVICE_SPEEDS)
    if len(speeds) < 2:
        raise InvalidRequest.at(["body", "speeds_kmh"], "the band needs at least 2 speeds")
    v = check_speeds(model, speeds)
    names = []
    for i, var in enumerate(request.variables):
        loc = ["body", "variables", i]
        try:
            bounds = resolve_field(type(model.params), var.parameter)
        except ValueError as exc:
            raise InvalidRequest.at([*loc, "parameter"], str(exc)) from None
        if var.parameter in names:
            raise InvalidRequest.at([*loc, "parameter"], f"{var.parameter!r} appears twice")
        names.append(var.parameter)
        if not var.high > var.low:
            raise InvalidRequest.at([*loc, "high"], f"high ({var.high}) must be greater than low ({var.low})")
        for key in ("low", "high"):
            try:
                bounds.check(getattr(var, key), key)
            except ValueError as exc:
                raise InvalidRequest.at([*loc, key], str(exc)) from None
    try:
        check_labels(model, v, request.target.modes)
    except ValueError as exc:
        found = re.match(r"modes\[(\d+)\]", str(exc))
        i = int(found.group(1)) if found else 0
        raise InvalidRequest.at(["body", "target", "modes", i], str(exc)) from None
    inputs = {"speeds_kmh": speeds, "target": request.target.model_dump(), "n_starts": request.n_starts,
              "variables": [x.model_dump() for x in request.variables], "vehicle_id": resolved.vehicle_id}
    return resolved.task(KIND, inputs)


def submit(session: Session, services: Services, request: DesignAdviceRequest) -> Outcome:
    """Always a job (202) unless the identical advice is stored (200, cached)."""
    task = advice_task(session, services, request)
    cost = S_PER_START_VARIABLE * request.n_starts * len(request.variables)
    return services.execute(session, task, background=True, cost_s=cost)


def _f(x: float) -> float | None:
    return float(x) if x is not None and math.isfinite(float(x)) else None


def _margins(ms) -> list[dict[str, Any]]:
    return [{"mode": m.label, "max_real_part_per_s": _f(m.max_real_part_per_s),
             "at_speed_kmh": _f(mps_to_kmh(m.at_speed_mps)), "min_damping_ratio": _f(m.min_damping_ratio),
             "min_damping_at_speed_kmh": _f(mps_to_kmh(m.min_damping_at_speed_mps)), "margin": float(m.margin)}
            for m in ms]


def compute_design_advice(task: Task, ctx: TaskContext) -> DesignAdviceOut:
    model = task_model(task)
    inp = task.inputs
    t = inp["target"]
    v = np.asarray(kmh_to_mps(np.asarray(inp["speeds_kmh"], float)), float)
    target = Target(tuple(t["modes"]), tuple(v.tolist()), t.get("min_decay_rate_per_s"), t.get("min_damping_ratio"))
    variables = [DesignVariable(x["parameter"], x["low"], x["high"], x["cost_per_unit"]) for x in inp["variables"]]
    a = advise(model, variables, target, n_starts=inp["n_starts"], progress=ctx.progress)
    return DesignAdviceOut.model_validate({
        "id": task.key(package_version()), "model": task.model, "vehicle_id": inp.get("vehicle_id"),
        "speeds_kmh": inp["speeds_kmh"], "target": t, "feasible": a.feasible,
        "values": [{"parameter": n, "nominal": a.nominal[n], "advised": a.values[n], "change": a.changes[n]}
                   for n in a.values],
        "cost": a.cost, "worst_margin": a.worst_margin, "margins": _margins(a.margins),
        "nominal_margins": _margins(a.nominal_margins), "method": a.method, "n_evaluations": a.n_evaluations,
        "message": a.message, "cached": False})


def get(session: Session, services: Services, advice_id: str) -> Outcome:
    """The stored advice (200), its job while unfinished (202), or 404."""
    return stored_or_job(session, services, kind=KIND, what="design advice", key=advice_id,
                         is_result=lambda data: "feasible" in data)


def list_advice(session: Session, *, limit: int, offset: int) -> tuple[list[DesignAdviceItem], int]:
    rows, total = newest_jobs(session, KIND, limit=limit, offset=offset)
    return [DesignAdviceItem(id=j.result_key, job_id=j.id, state=j.state, progress=j.progress,
                             model=(j.request or {}).get("model", "?"),
                             vehicle_id=(j.request or {}).get("inputs", {}).get("vehicle_id"),
                             created_at=j.created_at, finished_at=j.finished_at) for j in rows], total
