"""The validation loop over HTTP: comparisons, diagnoses (jobs), accepting a candidate as a
new vehicle version, manual versions, the error history, shipped studies.

No physics here: everything is :mod:`ttw_core.validation`. Each request is one
transaction; an accept writes the version, its comparison and the diagnosis' acceptance
together or not at all.
"""

from __future__ import annotations

import copy
import hashlib
from pathlib import Path
from typing import Any, Sequence

from pydantic import ValidationError
from sqlalchemy import select
from sqlalchemy.orm import Session

from ttw_core.models import get_model_class

from ..db.base import utcnow
from ..db.models import Comparison as ComparisonRow
from ..db.models import Diagnosis as DiagnosisRow
from ..db.models import TrackLog as TrackLogRow
from ..db.models import Vehicle, VehicleVersion
from ..schemas.validation import (AcceptOut, AcceptRequest, ComparisonOut, ComparisonRequest, DiagnosisOut,
                                  DiagnosisRequest, HistoryEntry, HistoryOut, StudyInfo, StudyLoadOut,
                                  StudyLoadRequest, VersionIn, VersionOut)
from .container import Outcome, Services
from .errors import Conflict, InvalidRequest, NotFound, pydantic_errors
from .logs import _reparse, summarize
from .parameters import build_with_effects, validate_effects
from .results import Task, TaskContext, computation, package_version

#: Parameter aliases of the core (one name sets several fields).
from ttw_core.validation.parameters import ALIASES  # noqa: E402


# -- lookups ---------------------------------------------------------------------------------

def _vehicle(session: Session, vehicle_id: int) -> Vehicle:
    v = session.get(Vehicle, vehicle_id)
    if v is None:
        raise NotFound("vehicle", vehicle_id)
    return v


def _version(session: Session, vehicle: Vehicle, number: int | None) -> VehicleVersion:
    n = vehicle.version if number is None else number
    row = session.execute(select(VehicleVersion).where(VehicleVersion.vehicle_id == vehicle.id,
                                                       VehicleVersion.number == n)).scalar_one_or_none()
    if row is None:
        raise NotFound(f"version of vehicle {vehicle.id}", n)
    return row


def _log_rows(session: Session, vehicle: Vehicle, log_ids: Sequence[int] | None) -> list[TrackLogRow]:
    if log_ids is None:
        rows = list(session.execute(select(TrackLogRow).where(TrackLogRow.vehicle_id == vehicle.id)
                                    .order_by(TrackLogRow.id)).scalars())
        if not rows:
            raise InvalidRequest.at(["body", "log_ids"], f"vehicle {vehicle.id} has no track logs; upload some "
                                                         "(POST /api/v1/logs with vehicle_id) or give log_ids")
        return rows
    rows = []
    for i, lid in enumerate(sorted(set(log_ids))):
        row = session.get(TrackLogRow, lid)
        if row is None:
            raise InvalidRequest.at(["body", "log_ids", i], f"log {lid} not found")
        rows.append(row)
    return rows


def _core_logs(rows: Sequence[TrackLogRow]):
    return [_reparse(r, r.size_bytes) for r in rows]


def _model(version: VehicleVersion):
    cls = get_model_class(version.model)
    params = cls.parameter_class.model_validate(version.parameters)
    return build_with_effects(version.model, params, version.effects or ())


def _version_out(v: VehicleVersion) -> VersionOut:
    return VersionOut(vehicle_id=v.vehicle_id, number=v.number, model=v.model, parameters=v.parameters,
                      effects=list(v.effects or []), note=v.note or "", created_at=v.created_at)


def _comparison_out(row: ComparisonRow) -> ComparisonOut:
    return ComparisonOut(id=row.id, vehicle_id=row.vehicle_id, version=row.version, log_ids=list(row.log_ids),
                         calibrate=list(row.calibrate or []), total_error=row.total_error, result=row.result,
                         created_at=row.created_at)


def _core_error(exc: Exception, loc: Sequence[str | int]) -> InvalidRequest:
    msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
    return InvalidRequest.at(list(loc), str(msg), "validation_error")


# -- comparisons ------------------------------------------------------------------------------

def _compare(version: VehicleVersion, rows: Sequence[TrackLogRow], calibrate: Sequence[str], channels: Sequence[str]):
    from ttw_core.validation import compare

    model = _model(version)
    try:
        return compare(model, _core_logs(rows), calibrate=list(calibrate), channels=list(channels))
    except KeyError as exc:
        raise _core_error(exc, ["body", "calibrate"]) from None
    except ValueError as exc:
        raise _core_error(exc, ["body", "log_ids"]) from None


def _store_comparison(session: Session, vehicle: Vehicle, number: int, rows: Sequence[TrackLogRow],
                      calibrate: Sequence[str], cmp_: Any) -> ComparisonRow:
    row = ComparisonRow(vehicle_id=vehicle.id, version=number, log_ids=sorted(r.id for r in rows),
                        calibrate=list(calibrate), total_error=float(cmp_.total_error), result=_jsonable(cmp_.to_dict()))
    session.add(row)
    return row


def run_comparison(session: Session, request: ComparisonRequest) -> ComparisonOut:
    vehicle = _vehicle(session, request.vehicle_id)
    version = _version(session, vehicle, request.version)
    rows = _log_rows(session, vehicle, request.log_ids)
    cmp_ = _compare(version, rows, request.calibrate, request.channels)
    row = _store_comparison(session, vehicle, version.number, rows, request.calibrate, cmp_)
    session.commit()
    return _comparison_out(row)


def list_comparisons(session: Session, vehicle_id: int) -> list[ComparisonOut]:
    _vehicle(session, vehicle_id)
    rows = session.execute(select(ComparisonRow).where(ComparisonRow.vehicle_id == vehicle_id)
                           .order_by(ComparisonRow.id)).scalars()
    return [_comparison_out(r) for r in rows]


def get_comparison(session: Session, comparison_id: int) -> ComparisonOut:
    row = session.get(ComparisonRow, comparison_id)
    if row is None:
        raise NotFound("comparison", comparison_id)
    return _comparison_out(row)


# -- diagnoses (jobs) -------------------------------------------------------------------------

def submit_diagnosis(session: Session, services: Services, request: DiagnosisRequest) -> Outcome:
    """Always a job (202) unless the identical diagnosis is stored (200, cached)."""
    from ttw_core.effects import EFFECTS

    vehicle = _vehicle(session, request.vehicle_id)
    version = _version(session, vehicle, request.version)
    rows = _log_rows(session, vehicle, request.log_ids)
    if request.effects is not None:
        for i, name in enumerate(request.effects):
            if name not in EFFECTS:
                raise InvalidRequest.at(["body", "effects", i], f"unknown effect {name!r}; known: {sorted(EFFECTS)}")
    inputs = {"vehicle_id": vehicle.id, "version": version.number, "log_ids": [r.id for r in rows],
              "log_sha256": [r.sha256 for r in rows], "effects_enabled": list(version.effects or []),
              "try_effects": request.effects, "recalibrate": request.recalibrate, "channels": list(request.channels)}
    task = Task("diagnosis", version.model, version.parameters, inputs)
    return services.execute(session, task, background=True)


@computation("diagnosis")
def compute_diagnosis(task: Task, ctx: TaskContext) -> DiagnosisOut:
    from ttw_core.validation import diagnose

    inp = task.inputs
    if ctx.db is None:
        raise RuntimeError("a diagnosis needs the database")
    did = task.key(package_version())
    with ctx.db.session() as session:
        vehicle = _vehicle(session, inp["vehicle_id"])
        version = _version(session, vehicle, inp["version"])
        rows = _log_rows(session, vehicle, inp["log_ids"])
        logs = _core_logs(rows)
        model = _model(version)
    try:
        diag = diagnose(model, logs, effects=inp["try_effects"], recalibrate=inp["recalibrate"],
                        channels=inp["channels"], progress=lambda f, msg: ctx.progress(f))
    except KeyError as exc:
        raise _core_error(exc, ["body", "recalibrate"]) from None
    except ValueError as exc:
        raise _core_error(exc, ["body", "log_ids"]) from None
    d = _jsonable(diag.to_dict())
    candidates = d.pop("candidates")
    out = DiagnosisOut(id=did, vehicle_id=inp["vehicle_id"], version=inp["version"], log_ids=inp["log_ids"],
                       candidates=candidates, **{k: v for k, v in d.items() if k != "id"})
    with ctx.db.session() as session:
        vehicle = _vehicle(session, inp["vehicle_id"])
        rows = _log_rows(session, vehicle, inp["log_ids"])
        if session.get(DiagnosisRow, did) is None:
            session.add(DiagnosisRow(id=did, vehicle_id=vehicle.id, version=inp["version"], log_ids=inp["log_ids"],
                                     result=out.model_dump(mode="json", exclude={"cached"})))
        # The baseline is this version's comparison against these logs: keep it for the history.
        if not _has_comparison(session, vehicle.id, inp["version"], inp["log_ids"]):
            _store_comparison(session, vehicle, inp["version"], rows, [], diag.baseline)
        session.commit()
    return out


def _has_comparison(session: Session, vehicle_id: int, version: int, log_ids: Sequence[int]) -> bool:
    rows = session.execute(select(ComparisonRow).where(ComparisonRow.vehicle_id == vehicle_id,
                                                       ComparisonRow.version == version)).scalars()
    return any(sorted(r.log_ids) == sorted(log_ids) and not r.calibrate for r in rows)


def get_diagnosis(session: Session, diagnosis_id: str) -> DiagnosisOut:
    row = session.get(DiagnosisRow, diagnosis_id)
    if row is None:
        raise NotFound("diagnosis", diagnosis_id)
    data = {k: v for k, v in row.result.items() if k not in ("accepted_candidate", "accepted_version", "cached")}
    return DiagnosisOut(**data, accepted_candidate=row.accepted_candidate, accepted_version=row.accepted_version)


def accept(session: Session, diagnosis_id: str, request: AcceptRequest) -> AcceptOut:
    row = session.get(DiagnosisRow, diagnosis_id)
    if row is None:
        raise NotFound("diagnosis", diagnosis_id)
    cand = next((c for c in row.result["candidates"] if c["name"] == request.candidate), None)
    if cand is None:
        names = [c["name"] for c in row.result["candidates"]]
        raise InvalidRequest.at(["body", "candidate"], f"no candidate {request.candidate!r} in diagnosis "
                                                       f"{diagnosis_id}; candidates: {names}")
    if row.accepted_candidate is not None:
        raise Conflict(f"diagnosis {diagnosis_id} was already accepted ({row.accepted_candidate!r} -> version "
                       f"{row.accepted_version})")
    vehicle = _vehicle(session, row.vehicle_id)
    if vehicle.version != row.version:
        raise Conflict(f"the diagnosis was made on version {row.version}, but vehicle {vehicle.id} is now at "
                       f"version {vehicle.version}; diagnose the current version again")
    base = _version(session, vehicle, row.version)
    params = copy.deepcopy(base.parameters)
    effects = [dict(e) for e in (base.effects or [])]
    values = {k: v for k, v in cand["values"].items() if v is not None}
    if cand["kind"] == "effect":
        eff_params = {k.split(".", 1)[1]: v for k, v in values.items() if k.startswith(cand["name"] + ".")}
        effects.append({"name": cand["name"], "parameters": eff_params})
        note = f"accepted effect {cand['name']} from diagnosis {diagnosis_id[:12]}"
    else:
        for name, v in values.items():
            for field in ALIASES.get(name, (name,)):
                params[field] = v
        note = f"recalibrated {', '.join(values)} from diagnosis {diagnosis_id[:12]}"
    if request.note:
        note += f": {request.note}"
    number = _new_version(session, vehicle, params, effects, note, loc=["body", "candidate"])
    new = _version(session, vehicle, number)
    rows = _log_rows(session, vehicle, row.log_ids)
    cmp_ = _compare(new, rows, [], ["steer_angle", "tilt_lever_angle"])
    crow = _store_comparison(session, vehicle, number, rows, [], cmp_)
    row.accepted_candidate, row.accepted_version = request.candidate, number
    session.commit()
    return AcceptOut(diagnosis_id=diagnosis_id, candidate=request.candidate, version=_version_out(new),
                     comparison=_comparison_out(crow))


# -- versions and history -----------------------------------------------------------------------

def _new_version(session: Session, vehicle: Vehicle, params: dict[str, Any], effects: Sequence[dict[str, Any]],
                 note: str, *, loc: Sequence[str | int]) -> int:
    """Validate and add version n+1, making it the vehicle's current one (not committed)."""
    cls = get_model_class(vehicle.model)
    try:
        validated = cls.parameter_class.model_validate(params)
    except ValidationError as exc:
        raise InvalidRequest(pydantic_errors(exc, [*loc, "parameters"])) from None
    effs = validate_effects(vehicle.model, effects, [*loc, "effects"])
    number = vehicle.version + 1
    pj = validated.model_dump(mode="json")
    session.add(VehicleVersion(vehicle_id=vehicle.id, number=number, model=vehicle.model, parameters=pj,
                               effects=list(effs), note=note))
    vehicle.parameters, vehicle.effects, vehicle.version = pj, list(effs), number
    vehicle.updated_at = utcnow()
    session.flush()
    return number


def create_version(session: Session, vehicle_id: int, data: VersionIn) -> VersionOut:
    vehicle = _vehicle(session, vehicle_id)
    params = copy.deepcopy(vehicle.parameters)
    from ttw_core.params.base import _deep_merge

    _deep_merge(params, dict(data.parameters))
    effects = vehicle.effects if data.effects is None else [e.model_dump() for e in data.effects]
    number = _new_version(session, vehicle, params, effects, data.note or "new version", loc=["body"])
    # Keep the error history complete: compare the new version with the latest log set compared.
    latest = session.execute(select(ComparisonRow).where(ComparisonRow.vehicle_id == vehicle.id)
                             .order_by(ComparisonRow.id.desc()).limit(1)).scalar_one_or_none()
    new = _version(session, vehicle, number)
    if latest is not None:
        rows = [session.get(TrackLogRow, i) for i in latest.log_ids]
        rows = [r for r in rows if r is not None]
        if rows:
            cmp_ = _compare(new, rows, [], ["steer_angle", "tilt_lever_angle"])
            _store_comparison(session, vehicle, number, rows, [], cmp_)
    session.commit()
    return _version_out(new)


def list_versions(session: Session, vehicle_id: int) -> list[VersionOut]:
    vehicle = _vehicle(session, vehicle_id)
    return [_version_out(v) for v in vehicle.versions]


def history(session: Session, vehicle_id: int) -> HistoryOut:
    """Versions in order, each with its latest comparison against the most recent log set."""
    vehicle = _vehicle(session, vehicle_id)
    comps = list(session.execute(select(ComparisonRow).where(ComparisonRow.vehicle_id == vehicle_id)
                                 .order_by(ComparisonRow.id)).scalars())
    comps = [c for c in comps if not c.calibrate]
    log_set = sorted(comps[-1].log_ids) if comps else []
    entries = []
    for v in vehicle.versions:
        mine = [c for c in comps if c.version == v.number and sorted(c.log_ids) == log_set]
        c = mine[-1] if mine else None
        per_log = {}
        if c is not None:
            per_log = {lg["name"]: lg["nrmse"] for lg in c.result.get("logs", []) if lg.get("nrmse") is not None}
        entries.append(HistoryEntry(version=v.number, model=v.model, effects=list(v.effects or []),
                                    parameters=v.parameters, note=v.note or "", created_at=v.created_at,
                                    comparison_id=None if c is None else c.id, log_ids=log_set if c else [],
                                    per_log_errors=per_log, total_error=None if c is None else c.total_error))
    return HistoryOut(vehicle_id=vehicle_id, current_version=vehicle.version, log_ids=log_set, versions=entries)


# -- studies ---------------------------------------------------------------------------------------

def list_studies() -> list[StudyInfo]:
    from ttw_core.validation.studies import available_studies, load_study_meta

    out = []
    for name in available_studies():
        m = load_study_meta(name)
        out.append(StudyInfo(name=name, description=m["description"], preset=m["preset"],
                             expected_verdict=m["expected_verdict"], expected_candidate=m.get("expected_candidate"),
                             n_logs=len(m["logs"]), speeds_kmh=[float(f["speed_kmh"]) for f in m["logs"]]))
    return out


def load_study(session: Session, name: str, request: StudyLoadRequest) -> StudyLoadOut:
    """Create a vehicle for a shipped study and attach its logs (one transaction)."""
    from ttw_core.params.presets import get_preset
    from ttw_core.validation.studies import DATA_DIR, available_studies, load_study_meta

    if name not in available_studies():
        raise NotFound("study", name)
    meta = load_study_meta(name)
    vname = request.vehicle_name or f"study {name}"
    if session.execute(select(Vehicle.id).where(Vehicle.name == vname)).first() is not None:
        raise Conflict(f"a vehicle named {vname!r} already exists")
    preset = get_preset(meta["preset"])
    pj = preset.params.model_dump(mode="json")
    vehicle = Vehicle(name=vname, model=preset.model, preset=preset.name, overrides={}, parameters=pj, effects=[],
                      version=1)
    session.add(vehicle)
    session.flush()
    session.add(VehicleVersion(vehicle_id=vehicle.id, number=1, model=preset.model, parameters=pj, effects=[],
                               note=f"created for study {name}"))
    from .logs import parse_log

    ids = []
    for f in meta["logs"]:
        data = (DATA_DIR / name / Path(f["file"]).name).read_bytes()
        log = parse_log(data, fmt="csv", speed_kmh=float(f["speed_kmh"]), castor_trail_mm=None,
                        name=Path(f["file"]).stem, max_bytes=len(data) + 1)
        summary = summarize(log)
        row = TrackLogRow(name=Path(f["file"]).stem, vehicle_id=vehicle.id, speed_kmh=float(log.speed_kmh),
                          castor_trail_mm=None if log.castor_trail_mm is None else float(log.castor_trail_mm),
                          original_filename=Path(f["file"]).name, format="csv", size_bytes=len(data),
                          sha256=hashlib.sha256(data).hexdigest(), content=data,
                          summary=summary.model_dump(mode="json"))
        session.add(row)
        session.flush()
        ids.append(row.id)
    session.commit()
    return StudyLoadOut(study=name, vehicle_id=vehicle.id, log_ids=ids)


def _jsonable(obj: Any) -> Any:
    """Plain JSON (no numpy scalars, NaN/inf -> None)."""
    import math

    import numpy as np

    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj
