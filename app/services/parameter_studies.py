"""Parameter studies as jobs: a grid over named parameters x speed, or an uncertainty study
(:mod:`ttw_core.studies`). km/h at this edge, m/s in the core.

A request is resolved once (vehicle, speeds, axes or distributions, modes) and checked in full
before a job is accepted, so a bad field is a 422 naming it, never a failed job. The study's id
is its task's content hash (identical requests share one job and one stored result). Inside the
job the core's chunks (grid points, samples) are spread by :func:`app.services.parallel.parallel_map`
(over the Dask workers when the job runs there, a plain loop elsewhere).
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from functools import partial
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from ttw_core.models.base import Model
from ttw_core.studies import Distribution, GridAxis, declared_distributions, grid_study, uncertainty_study
from ttw_core.studies.grid import check_labels
from ttw_core.studies.parameters import resolve_field
from ttw_core.units import kmh_to_mps, mps_to_kmh

from ..db.models import Job
from ..schemas.parameter_studies import (DistributionIn, ParameterStudyItem, ParameterStudyOut,
                                         ParameterStudyRequest)
from .analyses import check_speeds, expand_speeds
from .errors import InvalidRequest, NotFound
from .outcomes import Outcome
from .parallel import parallel_map
from .parameters import resolve_spec, task_model
from .tasks import Task, TaskContext

if TYPE_CHECKING:  # the container runs this module's tasks; it imports its computations
    from .container import Services

KIND = "parameter-study"
#: Run-time estimate per eigen-analysis (one state matrix decomposed) [s], for the job queue:
#: measured 0.1 ms (tracked sweep, 100 speeds of ttw_ct29 in 10 ms) and 5 us (batched path); x2.
TRACKED_S_PER_ANALYSIS = 2e-4
BATCHED_S_PER_ANALYSIS = 1e-5


# -- the engine's map over the core's chunks -----------------------------------------------------

def _star(fn: Callable[..., Any], args: tuple) -> Any:
    return fn(*args)


def engine_map(ctx: TaskContext) -> Callable[[Callable[..., Any], Sequence[tuple]], list[Any]]:
    """The ``map_chunks`` of :mod:`ttw_core.studies`: the job engine's parallel map, reporting progress."""

    def run(fn: Callable[..., Any], chunks: Sequence[tuple]) -> list[Any]:
        return parallel_map(partial(_star, fn), list(chunks), progress=lambda f: ctx.progress(0.95 * f))
    return run


# -- request -> task -------------------------------------------------------------------------------

def _core_loc(exc: ValueError, default: Sequence[str | int]) -> InvalidRequest:
    return InvalidRequest.at(list(default), str(exc))


def _grid_inputs(model: Model, request: ParameterStudyRequest) -> list[dict[str, Any]]:
    axes = []
    names = []
    for i, ax in enumerate(request.grid or ()):
        loc = ["body", "grid", i]
        values = ax.values if ax.values is not None else np.linspace(ax.start, ax.stop, ax.num).tolist()
        try:
            GridAxis(ax.parameter, tuple(float(x) for x in values)).check(type(model.params))
        except ValueError as exc:
            where = "parameter" if "no parameter" in str(exc) or "not a" in str(exc) else "values"
            raise _core_loc(exc, [*loc, where]) from None
        if ax.parameter in names:
            raise InvalidRequest.at([*loc, "parameter"], f"{ax.parameter!r} appears twice in the grid")
        names.append(ax.parameter)
        axes.append({"parameter": ax.parameter, "values": [float(x) for x in values]})
    return axes


def _distribution_inputs(model: Model, request: ParameterStudyRequest, declared: Any) -> list[dict[str, Any]]:
    unc = request.uncertainty
    assert unc is not None
    loc = ["body", "uncertainty", "distributions"]
    if unc.distributions is None:
        if not getattr(declared, "uncertainty", None):
            raise InvalidRequest.at(loc, "this vehicle declares no uncertain parameters; give distributions")
        dists = declared_distributions(declared)
    else:
        dists = tuple(Distribution(d.parameter, d.kind, d.mean, d.sd, d.low, d.high) for d in unc.distributions)
    names = []
    for i, d in enumerate(dists):
        try:
            d.check(type(model.params))
        except ValueError as exc:
            raise _core_loc(exc, [*loc, i]) from None
        if d.name in names:
            raise InvalidRequest.at([*loc, i, "parameter"], f"{d.name!r} appears twice")
        names.append(d.name)
    return [{"parameter": d.name, "kind": d.kind, "mean": d.mean, "sd": d.sd, "low": d.low, "high": d.high}
            for d in dists]


def _evaluations(inputs: dict[str, Any]) -> int:
    if inputs["study"] == "grid":
        return math.prod(len(a["values"]) for a in inputs["grid"])
    u = inputs["uncertainty"]
    d = len(u["distributions"])
    return u["n_samples"] * (d + 2) if u["sampling"] == "sobol" else u["n_samples"]


def _check_size(services: Services, inputs: dict[str, Any]) -> int:
    n = _evaluations(inputs)
    s = len(inputs["speeds_kmh"]) + len(inputs.get("uncertainty", {}).get("damping_speeds_kmh", ()))
    loc = ["body", "grid"] if inputs["study"] == "grid" else ["body", "uncertainty", "n_samples"]
    cfg = services.settings
    if n > cfg.max_study_points:
        raise InvalidRequest.at(loc, f"the study needs {n} parameter sets, more than the limit of "
                                     f"{cfg.max_study_points} (TTW_MAX_STUDY_POINTS)")
    if n * s > cfg.max_study_eigen_analyses:
        raise InvalidRequest.at(loc, f"the study needs {n} parameter sets x {s} speeds = {n * s} "
                                     f"eigen-analyses, more than the limit of {cfg.max_study_eigen_analyses} "
                                     "(TTW_MAX_STUDY_EIGEN_ANALYSES)")
    return n * s


def study_task(session: Session, services: Services, request: ParameterStudyRequest) -> tuple[Task, int]:
    """The study's task (checked in full) and its number of eigen-analyses."""
    resolved = resolve_spec(session, request)
    model = resolved.build()
    speeds = expand_speeds(request.speeds_kmh, services.settings.max_speeds_per_sweep)
    if len(speeds) < 2:
        raise InvalidRequest.at(["body", "speeds_kmh"], "a study needs at least 2 speeds")
    v = check_speeds(model, speeds)
    inputs: dict[str, Any] = {"study": request.kind, "modes": list(request.modes), "speeds_kmh": speeds,
                              "vehicle_id": resolved.vehicle_id}
    if request.kind == "grid":
        inputs["grid"] = _grid_inputs(model, request)
    else:
        unc = request.uncertainty
        assert unc is not None
        if unc.sampling == "sobol" and unc.n_samples & (unc.n_samples - 1):
            raise InvalidRequest.at(["body", "uncertainty", "n_samples"],
                                    f"the Sobol' design needs a power of two, got {unc.n_samples}")
        for i, s in enumerate(unc.damping_speeds_kmh):
            if not (speeds[0] <= s <= speeds[-1]):
                raise InvalidRequest.at(["body", "uncertainty", "damping_speeds_kmh", i],
                                        f"{s} km/h is outside the speed band [{speeds[0]}, {speeds[-1]}] km/h")
        inputs["uncertainty"] = {"distributions": _distribution_inputs(model, request, resolved.params),
                                 "n_samples": unc.n_samples, "sampling": unc.sampling, "method": unc.method,
                                 "damping_speeds_kmh": [float(s) for s in unc.damping_speeds_kmh], "seed": unc.seed}
    analyses = _check_size(services, inputs)
    try:
        check_labels(model, v, request.modes)
    except ValueError as exc:
        found = re.match(r"modes\[(\d+)\]", str(exc))
        i = int(found.group(1)) if found else 0
        raise InvalidRequest.at(["body", "modes", i], str(exc)) from None
    return resolved.task(KIND, inputs), analyses


def submit(session: Session, services: Services, request: ParameterStudyRequest) -> Outcome:
    """Always a job (202) unless the identical study is stored (200, cached)."""
    task, analyses = study_task(session, services, request)
    method = (request.uncertainty.method if request.uncertainty is not None else "tracked")
    cost = analyses * (BATCHED_S_PER_ANALYSIS if method == "batched" else TRACKED_S_PER_ANALYSIS)
    return services.execute(session, task, background=True, cost_s=cost)


# -- computation -------------------------------------------------------------------------------------

def _f(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _kmh(x: float) -> float | None:
    return _f(mps_to_kmh(x)) if x is not None and math.isfinite(float(x)) else None


def compute_parameter_study(task: Task, ctx: TaskContext) -> ParameterStudyOut:
    model = task_model(task)
    inp = task.inputs
    modes = tuple(inp["modes"])
    v = np.asarray(kmh_to_mps(np.asarray(inp["speeds_kmh"], float)), float)
    out: dict[str, Any] = {"id": task.key(_version()), "kind": inp["study"], "model": task.model,
                           "vehicle_id": inp.get("vehicle_id"), "modes": list(modes),
                           "speeds_kmh": list(inp["speeds_kmh"]), "cached": False}
    if inp["study"] == "grid":
        axes = [GridAxis(a["parameter"], tuple(a["values"])) for a in inp["grid"]]
        g = grid_study(model, axes, v, modes, map_chunks=engine_map(ctx))
        out["grid"] = _grid_out(model, g)
    else:
        u = inp["uncertainty"]
        dists = [Distribution(d["parameter"], d["kind"], d["mean"], d["sd"], d["low"], d["high"])
                 for d in u["distributions"]]
        st = uncertainty_study(model, dists, u["n_samples"], v, modes,
                               damping_speeds_mps=np.asarray(kmh_to_mps(np.asarray(u["damping_speeds_kmh"], float))),
                               sampling=u["sampling"], method=u["method"], seed=u["seed"],
                               map_chunks=engine_map(ctx))
        out["uncertainty"] = _uncertainty_out(st, u)
        out["speeds_kmh"] = [float(x) for x in np.round(mps_to_kmh(st.speeds_mps), 9)]
    ctx.progress(1.0)
    return ParameterStudyOut.model_validate(out)


def _version() -> str:
    from .tasks import package_version

    return package_version()


def _grid_out(model: Model, g) -> dict[str, Any]:
    points = []
    for p, values in zip(g.points, (g.point_values(k) for k in range(len(g.points)))):
        points.append({
            "values": list(values),
            "max_real_part_per_s": [{"mode": m, "value": _f(x)} for m, x in zip(g.labels, p.max_real_part_per_s)],
            "speed_of_max_kmh": [{"mode": m, "value": _kmh(x)} for m, x in zip(g.labels, p.speed_of_max_mps)],
            "critical_speeds": [{"mode": c.label, "speed_kmh": float(mps_to_kmh(c.speed_mps)), "direction": c.direction}
                                for c in p.crossings if math.isfinite(c.speed_mps)],
            "stable_bands_kmh": [[float(mps_to_kmh(lo)), float(mps_to_kmh(hi))] for lo, hi in p.stable_bands_mps],
            "error": p.error})
    axes = [{"parameter": a.name, "unit": resolve_field(type(model.params), a.name).unit, "values": list(a.values)}
            for a in g.axes]
    return {"axes": axes, "shape": list(g.shape), "points": points}


def _edge_value(spec, x: float) -> float | None:
    """A sample output at the HTTP edge: critical speeds in km/h."""
    if x is None or not math.isfinite(float(x)):
        return None
    return float(mps_to_kmh(x)) if spec.kind == "critical_speed" else float(x)


def _output_key(spec) -> str:
    if spec.speed_mps is not None:
        return f"{spec.kind}:{spec.label}@{float(mps_to_kmh(spec.speed_mps)):g}"
    return spec.key


def _uncertainty_out(st, u: dict[str, Any]) -> dict[str, Any]:
    names = [d.name for d in st.distributions]
    outputs = []
    for o in st.summaries:
        spec = o.spec
        conv = (lambda x: _edge_value(spec, x))
        edges = [conv(e) for e in o.histogram_edges]
        sens = [{"parameter": n, "first_order": _f(o.first_order[i]),
                 "total_order": None if o.total_order is None else _f(o.total_order[i])} for i, n in enumerate(names)]
        scale = 3.6 if spec.kind == "critical_speed" else 1.0
        outputs.append({
            "key": _output_key(spec), "kind": spec.kind, "mode": spec.label,
            "unit": "km/h" if spec.kind == "critical_speed" else spec.unit,
            "speed_kmh": None if spec.speed_mps is None else float(mps_to_kmh(spec.speed_mps)),
            "direction": spec.direction, "n_defined": o.n_defined, "fraction_defined": float(o.fraction_defined),
            "mean": conv(o.mean), "sd": None if not math.isfinite(o.sd) else float(o.sd) * scale,
            "nominal": conv(o.nominal),
            "quantiles": [{"q": q, "value": conv(x)} for q, x in o.quantiles],
            "histogram": {"edges": [e for e in edges if e is not None], "counts": [int(c) for c in o.histogram_counts]},
            "sensitivity": sens})
    keys = [_output_key(s) for s in st.specs]
    values = [[_edge_value(s, x) for s, x in zip(st.specs, row)] for row in st.outputs]
    return {
        "distributions": [DistributionIn(parameter=d.name, kind=d.kind, mean=d.mean, sd=d.sd, low=d.low, high=d.high)
                          for d in st.distributions],
        "sampling": st.sampling, "method": st.method, "n_samples": st.n_samples, "n_evaluations": st.n_evaluations,
        "eigen_analyses": st.eigen_analyses, "n_invalid": st.n_invalid,
        "errors": [{"row": int(r), "message": m} for r, m in st.errors],
        "sensitivity_estimator": st.sensitivity_estimator, "outputs": outputs,
        "samples": {"parameters": names, "outputs": keys, "inputs": st.inputs.tolist(), "values": values}}


# -- reading -----------------------------------------------------------------------------------------

def stored_or_job(session: Session, services: Services, *, kind: str, what: str, key: str,
                  is_result: Callable[[dict], bool] = lambda data: True) -> Outcome:
    """The stored result ``key`` of a job ``kind`` (200), its newest job while unfinished (202), or 404.

    A stored body counts when its ``id`` is ``key`` and ``is_result`` accepts it; ``what`` names
    the resource in the 404 (which points at the failed or cancelled job when there is one)."""
    body = services.store.lookup(key)
    if body is not None:
        data = json.loads(body)
        if data.get("id") == key and is_result(data):
            return Outcome(body=body)
    job = session.execute(select(Job).where(Job.kind == kind, Job.result_key == key)
                          .order_by(Job.created_at.desc()).limit(1)).scalar_one_or_none()
    if job is None:
        raise NotFound(what, key)
    if job.state in ("queued", "running"):
        return Outcome(job=job)
    raise NotFound(what, f"{key} ({job.state}; see /api/v1/jobs/{job.id})")


def newest_jobs(session: Session, kind: str, *, limit: int, offset: int) -> tuple[Sequence[Job], int]:
    """The newest job of each result key of ``kind``, newest first (one page), and how many keys."""
    newest = (select(Job.result_key, func.max(Job.created_at).label("at")).where(Job.kind == kind)
              .group_by(Job.result_key).subquery())
    total = int(session.execute(select(func.count()).select_from(newest)).scalar_one())
    rows = session.execute(
        select(Job).join(newest, (Job.result_key == newest.c.result_key) & (Job.created_at == newest.c.at))
        .where(Job.kind == kind).order_by(Job.created_at.desc()).limit(limit).offset(offset)).scalars().all()
    return rows, total


def get(session: Session, services: Services, study_id: str) -> Outcome:
    """The stored study (200), its job while unfinished (202), or 404."""
    return stored_or_job(session, services, kind=KIND, what="parameter study", key=study_id)


def list_studies(session: Session, *, limit: int, offset: int) -> tuple[list[ParameterStudyItem], int]:
    """Studies, newest first: the newest job of each study id."""
    rows, total = newest_jobs(session, KIND, limit=limit, offset=offset)
    items = []
    for j in rows:
        req = j.request or {}
        inputs = req.get("inputs", {})
        items.append(ParameterStudyItem(id=j.result_key, job_id=j.id, kind=inputs.get("study", "?"), state=j.state,
                                        progress=j.progress, model=req.get("model", "?"),
                                        vehicle_id=inputs.get("vehicle_id"), created_at=j.created_at,
                                        finished_at=j.finished_at))
    return items, total


def to_csv(body: str) -> str:
    """A stored study as CSV: one row per grid point, or one row per sample (uncertainty)."""
    data = json.loads(body)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    if data["kind"] == "grid":
        g = data["grid"]
        modes = data["modes"]
        w.writerow([f"{a['parameter']} [{a['unit']}]" for a in g["axes"]]
                   + [f"max_real_part_per_s:{m}" for m in modes] + [f"speed_of_max_kmh:{m}" for m in modes]
                   + ["stable_bands_kmh", "critical_speeds_kmh", "error"])
        for p in g["points"]:
            w.writerow(p["values"] + [_cell(x["value"]) for x in p["max_real_part_per_s"]]
                       + [_cell(x["value"]) for x in p["speed_of_max_kmh"]]
                       + [";".join(f"{lo:.6g}-{hi:.6g}" for lo, hi in p["stable_bands_kmh"]),
                          ";".join(f"{c['mode']} {c['direction']} {c['speed_kmh']:.6g}" for c in p["critical_speeds"]),
                          p["error"] or ""])
    else:
        s = data["uncertainty"]["samples"]
        w.writerow(s["parameters"] + s["outputs"])
        for xs, ys in zip(s["inputs"], s["values"]):
            w.writerow([_cell(x) for x in xs] + [_cell(y) for y in ys])
    return buf.getvalue()


def _cell(x: Any) -> str:
    return "" if x is None else repr(float(x))
